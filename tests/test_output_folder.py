"""An output folder is the twin's own, or it is not touched.

The twin replaces a folder only when its marker (``.aero2-twin.json``: program, command,
run id, the files) says the twin made it and it holds nothing else; everything else is one
line, exit 2, before the simulation, and the folder is left byte for byte as it was.
``--force`` may replace an unmarked folder, never the working directory, a folder above it,
home, root or a folder holding an input of the command."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from conftest import ROOT, small_scenario
from twin.apps.cli import main
from twin.core import files


def _scenario(tmp_path: Path, name: str = "s.yaml", **keys) -> Path:
    path = tmp_path / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(small_scenario(duration=1.0, **keys)))
    return path


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): (p.read_bytes() if p.is_file() else b"/")
            for p in sorted(folder.rglob("*"))}


def _one_line(capsys) -> str:
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip() and "simulating" not in ln]
    assert "Traceback" not in err and len(lines) == 1 and lines[0].startswith("aero2-twin: error: "), err
    return lines[0]


def test_a_run_marks_its_folder_and_a_second_run_says_it_replaced_it(tmp_path, capsys):
    sc, out = _scenario(tmp_path), tmp_path / "out"
    assert main(["run", str(sc), "--out", str(out)]) == 0
    marker = json.loads((out / files.MARKER).read_text())
    assert marker["program"] == "aero2-twin" and marker["command"] == "run"
    assert marker["files"] == ["log.mcap", "metrics.json", "scenario.yaml"] and len(marker["run_id"]) == 32
    assert marker["argv"][-4:] == ["run", str(sc), "--out", str(out)]
    capsys.readouterr()
    assert main(["run", str(sc), "--out", str(out)]) == 0
    stdout = capsys.readouterr().out
    assert f"replaced the earlier output of `run` in {out} (run {marker['run_id'][:8]}" in stdout
    assert json.loads((out / files.MARKER).read_text())["run_id"] != marker["run_id"]


def test_plots_become_part_of_the_run_and_are_named_when_it_is_replaced(tmp_path, capsys):
    sc, out = _scenario(tmp_path), tmp_path / "out"
    assert main(["run", str(sc), "--out", str(out), "--plot"]) == 0
    assert json.loads((out / files.MARKER).read_text())["derived"] == ["plots"]
    capsys.readouterr()
    assert main(["run", str(sc), "--out", str(out)]) == 0
    assert "; removed with it: plots" in capsys.readouterr().out
    assert not (out / "plots").exists()


@pytest.mark.parametrize("layout", ["thesis beside results.csv", "a data/ folder", "no marker, only twin names",
                                     "an extra file in a marked run", "a marker of another program"])
def test_a_folder_the_twin_did_not_make_is_refused_and_left_as_it_was(layout, tmp_path, capsys):
    sc, out = _scenario(tmp_path), tmp_path / "myproject"
    if layout in ("an extra file in a marked run", "a marker of another program"):
        assert main(["run", str(sc), "--out", str(out)]) == 0
        capsys.readouterr()
    out.mkdir(exist_ok=True)
    if layout == "thesis beside results.csv":
        (out / "results.csv").write_text("a,b\n1,2\n")
        (out / "thesis.tex").write_text("keep me")
    elif layout == "a data/ folder":
        (out / "metrics.json").write_text("{}")
        (out / "data").mkdir()
        (out / "data" / "raw.bin").write_bytes(b"\0\1")
    elif layout == "no marker, only twin names":
        for name in ("log.mcap", "metrics.json", "scenario.yaml"):
            (out / name).write_text("mine")
    elif layout == "an extra file in a marked run":
        (out / "notes.txt").write_text("my notes")
    else:
        (out / files.MARKER).write_text(json.dumps({"program": "other", "files": []}))
    before = _snapshot(out)
    assert main(["run", str(sc), "--out", str(out)]) == 2
    line = _one_line(capsys)
    assert f"--out {out}: " in line and "no output of aero2-twin" in line and "--force replaces it" in line
    assert _snapshot(out) == before
    assert not [p for p in tmp_path.iterdir() if ".partial-" in p.name]


def test_force_replaces_an_unmarked_folder_and_names_what_it_removed(tmp_path, capsys):
    sc, out = _scenario(tmp_path), tmp_path / "out"
    assert main(["run", str(sc), "--out", str(out)]) == 0
    (out / "notes.txt").write_text("my notes")
    capsys.readouterr()
    assert main(["run", str(sc), "--out", str(out), "--force"]) == 0
    assert "removed under --force: notes.txt" in capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == [files.MARKER, "log.mcap", "metrics.json", "scenario.yaml"]
    bare = tmp_path / "bare"
    bare.mkdir()
    (bare / "thesis.tex").write_text("x")
    assert main(["run", str(sc), "--out", str(bare), "--force"]) == 0
    assert f"replaced {bare} (no aero2-twin marker; --force)" in capsys.readouterr().out


@pytest.mark.parametrize("where", [".", "$PWD", "..", "home", "/", "holds the scenario", "holds a compare base",
                                   "a symbolic link"])
@pytest.mark.parametrize("force", [False, True])
def test_folders_no_output_may_replace_even_with_force(where, force, tmp_path, capsys, monkeypatch):
    proj = tmp_path / "proj"
    sc = _scenario(proj, "mine.yaml")
    (proj / "src").mkdir()
    (proj / "src" / "code.py").write_text("print('precious')")
    home = tmp_path / "home"
    home.mkdir()
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.chdir(proj)
    command = ["run", str(sc)]
    if where == "holds a compare base":
        base = _scenario(tmp_path / "cmpout", "base.yaml")
        cmp = tmp_path / "c.yaml"
        cmp.write_text(yaml.safe_dump({"name": "c", "base": str(base), "trials": 1,
                                       "controllers": {"a": small_scenario()["controller"]}}))
        command = ["compare", str(cmp), "--workers", "1"]
    if where == "a symbolic link":
        (tmp_path / "link").symlink_to(tmp_path / "cmpout", target_is_directory=True)
    out = {".": ".", "$PWD": str(proj), "..": "..", "home": str(home), "/": "/", "holds the scenario": str(proj),
           "holds a compare base": str(tmp_path / "cmpout"), "a symbolic link": str(tmp_path / "link")}[where]
    before = _snapshot(tmp_path)
    assert main([*command, "--out", out, *(["--force"] if force else [])]) == 2
    line = _one_line(capsys)
    expected = {".": "is the working directory or a folder above it", "$PWD": "is the working directory",
                "..": "is the working directory or a folder above it", "home": "is a home or root folder",
                "/": "is the working directory or a folder above it",  # / is above every working directory
                "holds the scenario": "is the working directory",
                "holds a compare base": f"holds {tmp_path / 'cmpout' / 'base.yaml'}, an input of this command",
                "a symbolic link": "is a symbolic link"}[where]
    assert expected in line, line
    assert _snapshot(tmp_path) == before


def test_an_input_inside_the_output_folder_is_refused_away_from_the_working_directory(tmp_path, capsys,
                                                                                      monkeypatch):
    monkeypatch.chdir(tmp_path)
    rig = tmp_path / "rigdata"
    sc = _scenario(rig, "x.yaml")
    before = _snapshot(rig)
    assert main(["run", str(sc), "--out", str(rig), "--force"]) == 2
    assert f"holds {sc}, an input of this command" in _one_line(capsys)
    assert _snapshot(rig) == before


def test_an_empty_folder_keeps_its_place_and_is_filled(tmp_path, capsys):
    sc, out = _scenario(tmp_path), tmp_path / "mnt"
    out.mkdir()
    inode = out.stat().st_ino
    assert main(["run", str(sc), "--out", str(out)]) == 0
    assert out.stat().st_ino == inode  # filled in place: a mount point is never renamed across devices
    assert sorted(p.name for p in out.iterdir()) == [files.MARKER, "log.mcap", "metrics.json", "scenario.yaml"]


def test_sweep_resume_adds_to_its_own_folder_only(tmp_path, capsys):
    sweep = tmp_path / "sw.yaml"
    sweep.write_text(yaml.safe_dump({"name": "sw", "scenario": small_scenario(duration=1.0),
                                     "grid": {"plant.motor_lag": [0.1, 0.2]}}))
    out = tmp_path / "swout"
    args = ["sweep", str(sweep), "--out", str(out), "--executor", "local", "--workers", "1", "--no-progress"]
    assert main(args) == 0
    run_id = json.loads((out / files.MARKER).read_text())["run_id"]
    assert main([*args, "--resume"]) == 0
    assert json.loads((out / files.MARKER).read_text())["run_id"] == run_id
    (out / "mine.txt").write_text("x")
    capsys.readouterr()
    assert main([*args, "--resume"]) == 2
    assert "mine.txt, which is no output of aero2-twin" in _one_line(capsys)


def test_the_cli_refuses_the_working_directory_before_simulating(tmp_path):
    """The real command: ``--out .`` and ``--out $PWD`` are one line, exit 2, nothing made."""
    sc = _scenario(tmp_path, "mine.yaml")
    (tmp_path / "src").mkdir()
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    for out in (".", str(tmp_path)):
        res = subprocess.run([sys.executable, "-m", "twin", "run", "mine.yaml", "--out", out, "--force"],
                             cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
        assert res.returncode == 2 and "simulating" not in res.stderr, res.stderr
        assert res.stderr.strip().splitlines()[-1].startswith(f"aero2-twin: error: --out {out}: is the working")
        assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.yaml", "src"]


def test_replay_never_writes_over_the_log_it_reads(tmp_path, capsys, monkeypatch):
    """``replay DATA --out DATA``: the data (a run folder here) is an input, not even --force replaces it."""
    monkeypatch.chdir(tmp_path)
    sc, out = _scenario(tmp_path), tmp_path / "rig"
    assert main(["run", str(sc), "--out", str(out)]) == 0
    before = _snapshot(out)
    capsys.readouterr()
    assert main(["replay", str(out), "--out", str(out), "--force"]) == 2
    assert f"--out {out}: holds {out}, an input of this command" in _one_line(capsys)
    assert _snapshot(out) == before
