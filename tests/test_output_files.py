"""Single output files (``plot`` figures, ``excite`` CSVs): an existing file is replaced only
when aero2-twin wrote it (its signature, or a run's marker lists it) or under ``--force``;
a refusal is one line, exit status 2, and leaves every file as it was."""

from __future__ import annotations

from pathlib import Path

import pytest

from conftest import small_scenario
from twin.apps.cli import main
from twin.config.scenario import parse_scenario
from twin.core.files import SIGNATURE, check_output_file, written_by_twin
from twin.core.errors import OutputError
from twin.pipeline.run import run_scenario

ROOT = Path(__file__).resolve().parent.parent
PROGRAM = str(ROOT / "scenarios" / "rig_excitation_rich.yaml")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("outputs") / "run"
    run_scenario(parse_scenario(small_scenario(duration=1.0)), out)
    return out


def _one_error_line(capsys, out: Path) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"aero2-twin: error: --out {out}: ")
    return err[0]


@pytest.mark.parametrize("fmt", ["png", "pdf"])
def test_plot_replaces_its_own_figures_and_refuses_a_foreign_one(run_dir, tmp_path, capsys, fmt):
    out = tmp_path / "figs"
    assert main(["plot", str(run_dir), "--out", str(out), "--format", fmt]) == 0
    written = sorted(out.iterdir())
    assert written and all(written_by_twin(p) for p in written)
    assert main(["plot", str(run_dir), "--out", str(out), "--format", fmt]) == 0
    foreign = tmp_path / "other"
    foreign.mkdir()
    (foreign / f"fig5_yaw.{fmt}").write_bytes(b"my own figure")
    capsys.readouterr()
    assert main(["plot", str(run_dir), "--out", str(foreign), "--format", fmt]) == 2
    assert "no output of aero2-twin" in _one_error_line(capsys, foreign / f"fig5_yaw.{fmt}")
    assert [p.name for p in foreign.iterdir()] == [f"fig5_yaw.{fmt}"]  # nothing written, nothing replaced
    assert (foreign / f"fig5_yaw.{fmt}").read_bytes() == b"my own figure"
    assert main(["plot", str(run_dir), "--out", str(foreign), "--format", fmt, "--force"]) == 0
    assert written_by_twin(foreign / f"fig5_yaw.{fmt}")


def test_excite_refuses_a_csv_it_cannot_tell_it_wrote_unless_forced(tmp_path, capsys):
    out = tmp_path / "program.csv"
    out.write_text("t,front_V,back_V\n0,1,2\n")
    assert main(["excite", PROGRAM, "--out", str(out)]) == 2
    assert "--force replaces it" in _one_error_line(capsys, out)
    assert out.read_text() == "t,front_V,back_V\n0,1,2\n"
    assert main(["excite", PROGRAM, "--out", str(out), "--force"]) == 0
    assert len(out.read_text().splitlines()) > 1000


def test_excite_replaces_its_program_inside_a_run_folder(run_dir, capsys):
    out = run_dir / "program.csv"
    assert main(["excite", PROGRAM, "--out", str(out)]) == 0
    assert main(["excite", PROGRAM, "--out", str(out)]) == 0  # the run's marker lists it
    assert written_by_twin(out)


def test_links_folders_and_fifos_are_refused_even_with_force(tmp_path):
    import os

    (tmp_path / "target.mp4").write_bytes(SIGNATURE.encode())
    (tmp_path / "link.mp4").symlink_to(tmp_path / "target.mp4")
    (tmp_path / "dir.mp4").mkdir()
    os.mkfifo(tmp_path / "fifo.mp4")
    assert written_by_twin(tmp_path / "target.mp4")
    check_output_file(tmp_path / "target.mp4", force=False)
    for name, why in (("link.mp4", "symbolic link"), ("dir.mp4", "a folder"), ("fifo.mp4", "FIFO")):
        with pytest.raises(OutputError, match=why):
            check_output_file(tmp_path / name, force=True)
