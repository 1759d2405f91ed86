"""A signal during ``aero2-twin compare`` (the MAV's and the Aero 2's) keeps the finished trials;
a killed compare's staging folder is removed by the next one; one trial has no deviation.

The signal is sent from inside the command (the test's own process runs it; the workers are
forked from it): when the progress line of a chosen finished trial is written.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import pytest
import yaml

import twin.apps.cli as cli
from twin.apps.cli import main
from twin.core.files import MARKER, read_marker

MAV_BASE = {"duration": 1.0, "plant": {"vehicle": "fwmav", "perturbation": {"random": True, "spread": 0.2}}}
MAV_LAWS = {"pd": {"law": "pd"}, "proposed": {"law": "pi_observer_smc", "poles": "fast"}}
AERO2_BASE = {"name": "tiny", "duration": 1.0, "seed": 3,
              "reference": {"pitch": {"type": "step", "final_deg": 5.0, "time": 0.2},
                            "yaw": {"type": "step", "final_deg": 5.0, "time": 0.2}},
              "metrics": {"settle_window": 0.5}}
AERO2_LAWS = {"pd": {"type": "pd"}, "proposed": {"type": "pi_observer_smc", "poles": "fast"}}


def _file(tmp_path, base: dict, controllers: dict, trials: int = 2, **extra) -> str:
    path = tmp_path / "cmp.yaml"
    path.write_text(yaml.safe_dump({"name": "c", "trials": trials, "base": base, "controllers": controllers, **extra}))
    return str(path)


def _signal_after(monkeypatch, n: int, signum: int = signal.SIGINT) -> None:
    """The ``n``-th progress line (the ``n``-th finished trial) sends ``signum`` to this process."""
    real, calls = cli._progress_write, []

    def writing(text: str) -> None:
        real(text)
        calls.append(text)
        if len(calls) == n:
            os.kill(os.getpid(), signum)

    monkeypatch.setattr(cli, "_progress_write", writing)


def _trial_folders(out) -> list[str]:
    return sorted(f"{p.parent.name}/{p.name}" for p in (out / "runs").glob("*/trial_*"))


@pytest.mark.parametrize("vehicle", ["fwmav", "aero2"])
def test_a_signal_keeps_the_finished_trials_with_status_interrupted(tmp_path, monkeypatch, capsys, vehicle):
    base, laws = (MAV_BASE, MAV_LAWS) if vehicle == "fwmav" else (AERO2_BASE, AERO2_LAWS)
    out = tmp_path / "study"
    _signal_after(monkeypatch, 2, signal.SIGTERM)
    assert main(["compare", _file(tmp_path, base, laws), "--out", str(out), "--workers", "1"]) == 143
    err = capsys.readouterr().err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    # the error line starts on a line of its own, after the progress text
    assert err.endswith(f"\naero2-twin: error: interrupted by SIGTERM: 2 of 4 trials finished; kept in {out} "
                        "(comparison.json: status interrupted)\n"), err
    summary = json.loads((out / "comparison.json").read_text())
    assert summary["status"] == "interrupted" and summary["error"] == "interrupted by SIGTERM: 2 of 4 trials finished"
    finished = [f"{label}/trial_{t['trial']}" for label, c in summary["controllers"].items() for t in c["trials"]]
    assert len(finished) == 2 and sum(c["n_ok"] for c in summary["controllers"].values()) == 2
    assert _trial_folders(out) == sorted(finished)     # the unfinished trials' folders are gone
    for name in ("comparison.csv", "boxplots.png", "errors.png"):
        assert (out / name).is_file()
    assert read_marker(out)["command"] == "compare"
    assert not list(tmp_path.glob(".study.partial-*"))


def test_a_signal_before_any_trial_finished_writes_nothing_and_says_so(tmp_path, monkeypatch, capsys):
    out = tmp_path / "study"
    import twin.pipeline.fwmav_compare as fc

    def interrupted(*_args, **_kwargs):
        os.kill(os.getpid(), signal.SIGINT)

    monkeypatch.setattr(fc, "run_pool", interrupted)
    assert main(["compare", _file(tmp_path, MAV_BASE, MAV_LAWS), "--out", str(out)]) == 130
    err = capsys.readouterr().err.strip()
    assert err == "aero2-twin: error: interrupted by SIGINT before any trial finished: nothing written"
    assert not out.exists() and not list(tmp_path.glob(".study.partial-*"))


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def _stage(parent, name: str, pid: int, command: str | None):
    path = parent / f".{name}.partial-{pid}"
    (path / "runs").mkdir(parents=True)
    if command is not None:
        (path / MARKER).write_text(json.dumps({"program": "aero2-twin", "command": command, "files": []}))
    return path


def test_a_killed_compares_staging_folder_is_removed_by_the_next_and_nothing_else(tmp_path, capsys):
    dead = _dead_pid()
    stale = _stage(tmp_path, "study", dead, "compare")
    unmarked = _stage(tmp_path, "study", dead + 100000, None)                   # no marker: not the twin's
    a_run = _stage(tmp_path, "study", dead + 200000, "run")                     # another command's
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        running = _stage(tmp_path, "study", live.pid, "compare")              # a compare still running
        other = _stage(tmp_path, "other", dead, "compare")                    # another --out's
        out = tmp_path / "study"
        assert main(["compare", _file(tmp_path, MAV_BASE, MAV_LAWS, trials=1), "--out", str(out)]) == 0
    finally:
        live.kill()
        live.wait()
    assert f"removed {stale}: the staging folder of a compare that was killed outright" in capsys.readouterr().out
    assert not stale.exists()
    assert all(p.is_dir() for p in (unmarked, a_run, running, other))
    assert (out / "comparison.json").is_file()


def test_one_trial_has_no_standard_deviation(tmp_path, capsys):
    out = tmp_path / "study"
    assert main(["compare", _file(tmp_path, MAV_BASE, MAV_LAWS), "--trials", "1", "--out", str(out)]) == 0
    table = capsys.readouterr().out
    assert "+- n/a" in table and "+- 0.000" not in table
    summary = json.loads((out / "comparison.json").read_text())
    m = summary["controllers"]["pd"]["metrics"]["rmse_roll_deg"]
    assert m["mean"] > 0 and m["std"] is None
    row = (out / "comparison.csv").read_text().splitlines()[1].split(",")
    assert row[4] != "" and row[5] == ""


@pytest.mark.parametrize("flag, file_trials, key", [(["--trials", "1000"], 2, "--trials"), ([], 1000, "trials")])
def test_mav_trials_out_of_range_name_where_they_came_from(tmp_path, capsys, flag, file_trials, key):
    path = _file(tmp_path, MAV_BASE, MAV_LAWS, trials=file_trials)
    assert main(["compare", path, *flag, "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err.strip() == (f"aero2-twin: error: {path}: {key}: expected 1 to 100 trials "
                                               "(a MAV scenario's limit), got 1000")
    assert not (tmp_path / "o").exists()


def test_aero2_trials_out_of_range_name_the_flag(tmp_path, capsys):
    path = _file(tmp_path, AERO2_BASE, AERO2_LAWS)
    assert main(["compare", path, "--trials", "100000000", "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err.strip().startswith(f"aero2-twin: error: {path}: --trials: 100000000 trials x 2 "
                                                      "controllers = 200000000 runs; expected at most 10000")
