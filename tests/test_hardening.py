"""Hostile input gets one line and exit 2 within seconds, and writes nothing (issue 11).

Every case goes through the CLI's ``main`` in this process: the exit status, the single
``aero2-twin: error:`` line naming the file/key/flag, no traceback, and an output folder
that is not created (or left exactly as it was)."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest
import yaml

from conftest import SCENARIOS, small_scenario
from twin.apps import cli
from twin.apps.cli import main
from twin.config.scenario import parse_scenario

BOMB = "a: &a [x,x,x,x,x,x,x,x,x,x]\n" + "".join(
    f"{c}: &{c} [{', '.join([f'*{p}'] * 10)}]\n" for p, c in zip("abcdefgh", "bcdefghi"))
TEXT_CASES = {  # file content -> what the line says
    "alias bomb": (BOMB, "expands to more than"),
    "deep nesting": ("a: " + "[" * 50_000 + "]" * 50_000, "nested deeper than"),
    "deep block nesting": ("".join("  " * i + f"k{i}:\n" for i in range(100)), "nested deeper than"),
    "recursive alias": ("a: &a [*a]\n", "recursive"),
    "undefined alias": ("name: *nowhere\n", "found undefined alias"),
    "duplicate key": ("name: a\nduration: 1\nname: b\n", "duplicate key 'name' at line 3"),
    "binary": (b"\x7fELF\x02\x01\x01\x00\x00", "binary data"),
    "an MCAP log": (b"\x89MCAP0\r\n\x01\x00", "this is an MCAP log (open it with aero2-twin view"),
    "latin-1": ("name: caf\xe9\n".encode("latin-1"), "expected UTF-8 text"),
    "huge integer": ("duration: " + "9" * 6000 + "\n", "an integer of more than"),
    "bad date": ("duration: 2001-13-45\n", "cannot read a value"),
    "two documents": ("name: a\n---\nname: b\n", "single YAML document"),
    "python tag": ("name: !!python/object/apply:os.system [ls]\n", "unsupported YAML"),
    "a 2 MB file": ("# " + "x" * (2 << 20) + "\n", "expected a YAML file of at most 1 MiB"),
}
VALUE_CASES = {  # scenario keys -> what the line says
    "amplitude 1e300": ({"reference": {"pitch": {"type": "sine", "amplitude_deg": 1e300, "frequency_hz": 1}}},
                        "reference.pitch.amplitude_deg: Input should be less than or equal to 3600"),
    "initial angle 1e10 deg": ({"plant": {"initial": {"pitch_deg": 1e10}}}, "plant.initial.pitch_deg"),
    "gain 1e300": ({"controller": {"type": "sta3", "pitch": {"k1": 1e300, "k2": 1, "k3": 1}}},
                   "controller.pitch.k1: expected a number between"),
    "torque 1e300": ({"disturbances": [{"type": "step", "axis": "yaw", "channel": "torque", "value": 1e300}]},
                     "disturbances.0.value"),
    "override 1e300": ({"plant": {"overrides": {"Dp": 1e300}}}, "plant.overrides.Dp: expected a number between"),
    "duration beyond any run": ({"duration": 1e12}, "duration: Input should be less than or equal to"),
    "too many steps": ({"duration": 1e5, "physics": {"timestep": 1e-6}, "controller": {"type": "sta3", "rate": 1e5},
                        "log": {"rate": 100.0}}, "duration: the run needs 1e+11 physics steps"),
    "timestep 0": ({"physics": {"timestep": 0.0}}, "physics.timestep: Input should be greater than or equal to"),
    "seed beyond int64": ({"seed": 2**70}, "seed: expected an integer of at most 2**63 - 1"),
}


def _one_error_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert "Traceback" not in err, err
    assert len(lines) == 1 and lines[0].startswith("aero2-twin: error: "), err
    return lines[0]


def _refused(argv: list[str], capsys, expected: str, code: int = 2) -> str:
    got = main(argv)
    line = _one_error_line(capsys.readouterr().err)
    assert got == code, line
    assert expected in line, line
    return line


@pytest.mark.parametrize("case", sorted(TEXT_CASES))
def test_hostile_files_get_one_line_and_write_nothing(case, tmp_path, capsys):
    content, expected = TEXT_CASES[case]
    path = tmp_path / "hostile.yaml"
    (path.write_bytes if isinstance(content, bytes) else path.write_text)(content)
    for command in ("run", "validate", "compare", "sweep"):
        argv = [command, str(path)] + (["--out", str(tmp_path / "out")] if command != "validate" else [])
        line = _refused(argv, capsys, expected)
        assert str(path) in line
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("special", ["fifo", "/dev/zero", "folder"])
def test_special_files_are_refused_without_reading_them(special, tmp_path, capsys):
    path = {"fifo": tmp_path / "pipe.yaml", "/dev/zero": Path("/dev/zero"), "folder": tmp_path}[special]
    if special == "fifo":
        os.mkfifo(path)  # opening it would block until a writer comes
    expected = {"fifo": "found a FIFO", "/dev/zero": "found a character device", "folder": "found a folder"}[special]
    _refused(["run", str(path), "--out", str(tmp_path / "out")], capsys, f"{path}: expected a YAML file, {expected}")


@pytest.mark.parametrize("case", sorted(VALUE_CASES))
def test_numbers_without_physical_sense_are_refused(case, tmp_path, capsys):
    keys, expected = VALUE_CASES[case]
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(small_scenario(**keys)))
    _refused(["validate", str(path)], capsys, expected)
    _refused(["run", str(path), "--out", str(tmp_path / "out")], capsys, expected)
    assert not (tmp_path / "out").exists()


def test_a_run_larger_than_the_memory_is_refused_before_it_starts(tmp_path, capsys, monkeypatch):
    from twin.config import sizing

    monkeypatch.setattr(sizing, "available_memory", lambda: 100 * 2**20)  # a 100 MiB machine
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(small_scenario(duration=1000.0)))  # 1e6 ticks: about 1 GB recorded
    _refused(["run", str(path), "--out", str(tmp_path / "out")], capsys,
             "duration: the run records 1e+06 control ticks")


@pytest.mark.parametrize("kind,command,expected", [
    ("compare_seed001.yaml", "run", "looks like a compare file (run it with: aero2-twin compare"),
    ("sweep_sta3_robustness.yaml", "run", "looks like a sweep file (run it with: aero2-twin sweep"),
    ("sta3_tracking.yaml", "compare", "looks like a scenario file (run it with: aero2-twin run"),
    ("sta3_tracking.yaml", "sweep", "looks like a scenario file (run it with: aero2-twin run"),
    ("compare_seed001.yaml", "sweep", "looks like a compare file"),
])
def test_the_wrong_kind_of_file_is_named(kind, command, expected, tmp_path, capsys):
    _refused([command, str(SCENARIOS / kind), "--out", str(tmp_path / "o")], capsys, expected)


def _sweep(tmp_path: Path, **keys) -> Path:
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump({"name": "s", "scenario": small_scenario(duration=1.0), **keys}))
    return path


def test_sweep_axes_are_checked_and_a_huge_grid_is_counted_before_it_is_expanded(tmp_path, capsys):
    neg = _sweep(tmp_path, random={"axes": {"plant.overrides.Dp": {"normal": [0.002, -0.001]}}})
    _refused(["validate", str(neg)], capsys, "random.axes.plant.overrides.Dp.normal: expected [mean, std] with std >= 0")
    low_high = _sweep(tmp_path, random={"axes": {"plant.overrides.Dp": {"uniform": [0.003, 0.001]}}})
    _refused(["sweep", str(low_high), "--out", str(tmp_path / "o")], capsys, "low <= high")
    values = [0.001 * (i + 1) for i in range(10)]
    huge = _sweep(tmp_path, grid={f"plant.overrides.{k}": values for k in ("Dp", "Dy", "Ksp", "Kpp", "Kyy", "Kpy")})
    _refused(["validate", str(huge)], capsys, "grid: the sweep has 1e+06 runs")
    assert not (tmp_path / "o").exists()


def test_an_unreachable_ray_address_is_refused_quickly_and_nothing_is_made(tmp_path, capsys):
    path = _sweep(tmp_path)
    _refused(["sweep", str(path), "--executor", "ray", "--address", "127.0.0.1:1", "--out", str(tmp_path / "o")],
             capsys, "--address: cannot reach the Ray cluster at 127.0.0.1:1")
    _refused(["sweep", str(path), "--address", "nonsense", "--out", str(tmp_path / "o")], capsys,
             "expected HOST:PORT")
    assert not (tmp_path / "o").exists() and not list(tmp_path.glob(".o.*"))


def test_render_refuses_impossible_sizes_and_absurd_frame_counts(tmp_path, capsys):
    run = tmp_path / "run"
    sc = tmp_path / "s.yaml"
    sc.write_text(yaml.safe_dump(small_scenario(duration=1.0)))
    assert main(["run", str(sc), "--out", str(run)]) == 0
    capsys.readouterr()
    out = str(tmp_path / "v.mp4")
    _refused(["render", str(run), "--out", out, "--width", "100000", "--height", "100000"], capsys,
             "--width/--height: expected even sizes of 16 to 8192 px")
    _refused(["render", str(run), "--out", out, "--speed", "1e-6"], capsys,
             "--speed 1e-06 / --fps 30: the 1 s run would take 3e+07 frames; expected at most 100000")
    _refused(["render", str(run), "--out", out, "--fps", "1e9"], capsys, "--fps: expected at most 240")
    assert not list(tmp_path.glob("v*.mp4"))


def test_a_bad_mujoco_gl_is_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "no-such-backend")
    _refused(["validate", str(SCENARIOS / "sta3_tracking.yaml")], capsys,
             "MUJOCO_GL=no-such-backend: expected one of egl, osmesa, glfw")
    _refused(["render", str(tmp_path), "--out", str(tmp_path / "v.mp4")], capsys,
             "MUJOCO_GL=no-such-backend: expected one of")  # before MuJoCo is imported


# ---- output folders ----------------------------------------------------------------------

def _run(tmp_path: Path, out: Path, capsys, **keys) -> int:
    sc = tmp_path / "s.yaml"
    sc.write_text(yaml.safe_dump(small_scenario(duration=1.0, **keys)))
    code = main(["run", str(sc), "--out", str(out)])
    capsys.readouterr()
    return code


def test_a_second_run_replaces_the_folder_whole(tmp_path, capsys):
    out = tmp_path / "out"
    assert _run(tmp_path, out, capsys, seed=1) == 0
    assert main(["plot", str(out)]) == 0  # plots/: a file of the old run only
    assert _run(tmp_path, out, capsys, seed=2) == 0
    assert sorted(p.name for p in out.iterdir()) == [".aero2-twin.json", "log.mcap", "metrics.json", "scenario.yaml"]
    assert yaml.safe_load((out / "scenario.yaml").read_text())["seed"] == 2
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out.")]  # no staging left


def test_a_folder_that_is_no_output_is_refused_and_left_alone(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("keep me")
    sc = tmp_path / "s.yaml"
    sc.write_text(yaml.safe_dump(small_scenario(duration=1.0)))
    _refused(["run", str(sc), "--out", str(out)], capsys, f"--out {out}: the folder holds files that are no output")
    assert [p.name for p in out.iterdir()] == ["thesis.tex"]
    (tmp_path / "afile").write_text("x")
    _refused(["run", str(sc), "--out", str(tmp_path / "afile")], capsys, "expected a folder, found a file")


def test_a_full_disk_is_refused_before_the_simulation(tmp_path, capsys, monkeypatch):
    from twin.core import files

    monkeypatch.setattr(files.shutil, "disk_usage", lambda _p: shutil._ntuple_diskusage(10**9, 10**9, 1000))
    sc = tmp_path / "s.yaml"
    sc.write_text(yaml.safe_dump(small_scenario(duration=1.0)))
    _refused(["run", str(sc), "--out", str(tmp_path / "out")], capsys, "the disk has 0.0 MB free")
    assert not (tmp_path / "out").exists()


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_folder_is_refused_before_the_simulation(tmp_path, capsys):
    out = tmp_path / "ro"
    out.mkdir()
    out.chmod(0o555)
    try:
        sc = tmp_path / "s.yaml"
        sc.write_text(yaml.safe_dump(small_scenario(duration=1.0)))
        _refused(["run", str(sc), "--out", str(out / "run")], capsys, "read-only")
    finally:
        out.chmod(0o755)


def test_a_failed_write_leaves_the_old_run_and_no_partial_files(tmp_path, capsys, monkeypatch):
    out = tmp_path / "out"
    assert _run(tmp_path, out, capsys, seed=1) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    from twin.io import mcap_bulk

    def broken(*_a, **_k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(mcap_bulk.McapStream, "write_block", broken)
    sc = tmp_path / "s.yaml"
    code = main(["run", str(sc), "--out", str(out)])
    line = _one_error_line(capsys.readouterr().err)
    assert code == 2 and "no space left on the device" in line
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert not [p for p in tmp_path.rglob("*") if ".partial" in p.name]


# ---- divergence and MuJoCo's warnings ------------------------------------------------------

def test_a_divergence_at_t0_is_a_failed_run_with_a_log_and_no_stray_file(tmp_path, capsys, monkeypatch):
    from twin.io.log import read

    monkeypatch.chdir(tmp_path)
    out = tmp_path / "out"
    code = _run(tmp_path, out, capsys, plant={"stiffness": "spring", "overrides": {"Ksp": 1e8},
                                              "initial": {"pitch_deg": 10.0}})
    assert code == 3
    log = read(out / "log.mcap")
    metrics = json.loads((out / "metrics.json").read_text())
    assert log.status == metrics["status"] == "failed"
    assert metrics["error"].startswith("non-finite state at t = 0.00")
    assert metrics["warnings"].startswith("MuJoCo: Nan, Inf or huge value in QACC")
    assert log.recording.n <= 1 and (log.recording.n == 0 or log.recording["t"][0] == 0.0)
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_an_error_never_runs_into_a_progress_line(capsys):
    cli._progress_write("\r  simulating    12.0 / 60.0 s")
    cli._fail("something")
    err = capsys.readouterr().err
    assert err.endswith("60.0 s\naero2-twin: error: something\n")


def test_the_scenario_page_lists_the_bounds_the_models_declare():
    from twin.config.bounds import TABLE_END, TABLE_START, bounds_table

    page = (Path(__file__).resolve().parent.parent / "docs" / "scenario-format.md").read_text()
    listed = page.split(TABLE_START)[1].split(TABLE_END)[0].strip()
    assert listed == bounds_table(), "regenerate docs/scenario-format.md's table: python -m twin.config.bounds"
    assert "| `plant.initial.pitch_deg` | >= -180 | <= 180 |" in listed


def test_absurd_worker_and_trial_counts_are_refused(tmp_path, capsys):
    compare = SCENARIOS / "compare_seed001.yaml"
    _refused(["compare", str(compare), "--workers", "1000000", "--out", str(tmp_path / "o")], capsys,
             "--workers: expected 1 to")
    _refused(["compare", str(compare), "--trials", "1000000", "--out", str(tmp_path / "o")], capsys,
             "trials x 7 controllers = 7000000 runs; expected at most 10000")
    _refused(["sweep", str(SCENARIOS / "sweep_sta3_robustness.yaml"), "--workers", "0", "--out", str(tmp_path / "o")],
             capsys, "--workers: expected 1 to")
    assert not (tmp_path / "o").exists()


def _compare_file(tmp_path: Path) -> Path:
    path = tmp_path / "cmp.yaml"
    path.write_text(yaml.safe_dump({"name": "c", "base": small_scenario(duration=1.0), "trials": 1,
                                    "controllers": {"a": small_scenario()["controller"]}}))
    return path


def test_compare_and_sweep_replace_an_earlier_output_whole(tmp_path, capsys):
    cmp, out = _compare_file(tmp_path), tmp_path / "c"
    assert main(["compare", str(cmp), "--out", str(out), "--workers", "1"]) == 0
    assert main(["compare", str(cmp), "--out", str(out), "--workers", "1"]) == 0  # its own: replaced
    (out / "stale.txt").write_text("not from the compare")
    assert main(["compare", str(cmp), "--out", str(out), "--workers", "1"]) == 2  # not its own: refused
    assert (out / "stale.txt").exists()
    assert main(["compare", str(cmp), "--out", str(out), "--workers", "1", "--force"]) == 0
    assert not (out / "stale.txt").exists() and (out / "comparison.json").exists()
    sweep, sout = _sweep(tmp_path, grid={"plant.motor_lag": [0.1, 0.2]}), tmp_path / "s"
    args = ["sweep", str(sweep), "--out", str(sout), "--executor", "local", "--workers", "1", "--no-progress"]
    assert main(args) == 0
    assert main(args) == 0
    (sout / "stale.txt").write_text("not from the sweep")
    assert main(args) == 2 and (sout / "stale.txt").exists()
    assert main([*args, "--force"]) == 0
    assert not (sout / "stale.txt").exists() and (sout / "results.csv").exists()
    assert "removed under --force: stale.txt" in capsys.readouterr().out
    assert not [p for p in tmp_path.iterdir() if ".partial-" in p.name or ".old-" in p.name]


@pytest.mark.parametrize("command", ["plot", "render", "view"])
def test_a_fifo_or_device_given_as_a_log_is_refused_without_blocking(command, tmp_path, capsys):
    fifo = tmp_path / "log.mcap"
    os.mkfifo(fifo)
    extra = {"render": ["--out", str(tmp_path / "v.mp4")], "view": ["--port", "8765"], "plot": []}[command]
    _refused([command, str(fifo), *extra], capsys, f"{fifo}: expected an MCAP log file, found a FIFO")
    _refused([command, "/dev/zero", *extra], capsys, "/dev/zero: expected an MCAP log file, found a character device")


def test_a_batch_reports_each_runs_divergence_and_warnings_as_it_would_alone():
    """Runs stepped together on mujoco.batch share MuJoCo's one warning handler: the run that
    diverges gets its own line, error and cut (as CompiledSimulation alone), the others none."""
    from twin.sim.batch import run_batch
    from twin.sim.compiled import CompiledSimulation

    def scenario(ksp: float, pitch_deg: float):
        raw = small_scenario(duration=1.0)
        raw["controller"]["backend"] = "compiled"
        raw["plant"] = {"stiffness": "spring", "overrides": {"Ksp": ksp}, "initial": {"pitch_deg": pitch_deg}}
        return parse_scenario(raw, "batch")

    runs = [scenario(0.0074, 0.0), scenario(1.0e6, 10.0), scenario(0.0074, 5.0)]
    together = run_batch(runs, nthread=1)
    for sc, res in zip(runs, together):
        alone = CompiledSimulation(sc).run()
        assert (res.status, res.error, res.warnings, res.recording.n) == \
            (alone.status, alone.error, alone.warnings, alone.recording.n)
    assert together[1].status == "failed" and together[1].warnings.startswith("MuJoCo: Nan, Inf or huge value in QACC")
    assert "non-finite state at t = " in together[1].error
    assert together[0].warnings is None and together[2].warnings is None and together[0].status == "ok"


def test_a_hostile_parameter_file_is_one_line(tmp_path, capsys):
    """plant.params may name a parameter file (twin/plant/params.py): it goes through the same
    safe loader as scenarios (a FIFO is not opened, an alias bomb is refused)."""
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text("a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1]\n" + "".join(
        f"{n}: &{n} [{', '.join([f'*{p}'] * 9)}]\n" for p, n in zip("abcdef", "bcdefg")))
    for path, expected in ((fifo, "plant.params"), (bomb, "expands to more than")):
        _refused(["validate", str(SCENARIOS / "sta3_tracking.yaml"), "--set", f"plant.params={path}"], capsys,
                 expected)
