"""SIGINT and SIGTERM at several moments of ``aero2-twin run`` keep what ran (issue 11).

Each test starts the real command in a subprocess, waits for a moment it can see from
outside (the staging folder appears before the simulation starts), sends the signal (or,
for the short moment the outputs are completed after the simulation, sends it from inside
that moment in the test's own process), and checks: exit status 128 + signal
(130 / 143), one error line and no traceback, and either complete outputs with status
``interrupted`` (a readable log of what ran, metrics.json) or, before the simulation,
nothing written at all and the previous run's folder untouched.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml

from conftest import ROOT, small_scenario
from twin.io.log import read

SIGNALS = [signal.SIGINT, signal.SIGTERM]


def _start(tmp_path: Path, out: Path, **keys) -> subprocess.Popen:
    """The command, with its stderr collected by a thread into ``proc.err_chunks``."""
    sc = tmp_path / "s.yaml"
    sc.write_text(yaml.safe_dump(small_scenario(**keys)))
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "twin", "run", str(sc), "--out", str(out)], cwd=tmp_path,
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    proc.err_chunks = []
    proc.reader = threading.Thread(target=lambda: proc.err_chunks.extend(iter(lambda: proc.stderr.read(1), "")),
                                   daemon=True)
    proc.reader.start()
    return proc


def _simulating(proc: subprocess.Popen) -> bool:
    """The progress line is on stderr: the simulation loop is running."""
    return "simulating" in "".join(proc.err_chunks)


def _staging(out: Path) -> list[Path]:
    return [p for p in out.parent.glob(f".{out.name}.partial-*")]


def _catches_sigterm(pid: int) -> bool:
    """The process has its own SIGTERM handler (Linux: the SigCgt mask in /proc/PID/status)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    caught = next((int(line.split()[1], 16) for line in status.splitlines() if line.startswith("SigCgt:")), 0)
    return bool(caught >> (signal.SIGTERM - 1) & 1)


def _wait_for(condition, proc: subprocess.Popen, what: str, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            proc.wait()
            proc.reader.join(5)
            pytest.fail(f"{what} not seen (exit {proc.returncode}): {''.join(proc.err_chunks)[-2000:]}")
        time.sleep(0.002)


def _finish(proc: subprocess.Popen, signum: int) -> str:
    try:
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    proc.reader.join(10)
    err = "".join(proc.err_chunks)
    assert proc.returncode == 128 + signum, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert err.strip().splitlines()[-1].startswith("aero2-twin: error: "), err
    return err


@pytest.mark.parametrize("signum", SIGNALS, ids=lambda s: s.name)
def test_a_signal_during_the_simulation_keeps_a_readable_log_of_what_ran(tmp_path, signum):
    out = tmp_path / "out"
    proc = _start(tmp_path, out, duration=600.0)
    _wait_for(lambda: _simulating(proc), proc, "the progress line")
    proc.send_signal(signum)  # inside the simulation (it needs far longer than this)
    err = _finish(proc, signum)
    assert f"interrupted by {signum.name} at t = " in err
    log = read(out / "log.mcap")
    metrics = json.loads((out / "metrics.json").read_text())
    assert log.status == metrics["status"] == "interrupted"
    assert 0 < log.recording.n < 60000 and 0 < metrics["simulated_s"] < 600.0
    assert sorted(p.name for p in out.iterdir()) == [".aero2-twin.json", "log.mcap", "metrics.json", "scenario.yaml"]
    assert not _staging(out)


@pytest.mark.parametrize("signum", SIGNALS, ids=lambda s: s.name)
def test_a_signal_while_the_outputs_are_written_completes_them_with_status_interrupted(tmp_path, monkeypatch,
                                                                                        signum):
    # the log is written as the run goes, so the moment after the simulation is a few
    # milliseconds: the signal is sent from inside it, while the log's end is written
    import twin.pipeline.run as run_mod
    from twin.config.scenario import parse_scenario
    from twin.io.log_stream import LogWriter

    original, sent = LogWriter.finish, []

    def signalling_finish(self, *args, **kwargs):
        if not sent:
            sent.append(os.kill(os.getpid(), signum))
        return original(self, *args, **kwargs)

    monkeypatch.setattr(LogWriter, "finish", signalling_finish)
    out = tmp_path / "out"
    output = run_mod.run_scenario(parse_scenario(small_scenario(duration=3.0)), out)
    assert output.result.status == "interrupted"
    assert f"{signum.name} while the outputs were written" in output.result.error
    log = read(out / "log.mcap")
    metrics = json.loads((out / "metrics.json").read_text())
    assert log.status == metrics["status"] == "interrupted"  # the log's end written again
    assert log.recording.n == 300  # every logged tick: the simulation had finished
    assert not _staging(out) and not list(out.glob("*.partial"))


@pytest.mark.parametrize("signum", SIGNALS, ids=lambda s: s.name)
def test_a_signal_before_the_simulation_writes_nothing_and_keeps_the_old_run(tmp_path, signum):
    out = tmp_path / "out"
    first = _start(tmp_path, out, duration=1.0)
    assert first.wait(timeout=120) == 0, "".join(first.err_chunks)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    proc = _start(tmp_path, out, duration=1.0)
    _wait_for(lambda: _catches_sigterm(proc.pid), proc, "the CLI's signal handlers")
    proc.send_signal(signum)  # the CLI has just started: it is importing MuJoCo, SciPy, the controllers
    err = _finish(proc, signum)
    named = "" if signum == signal.SIGINT else f" by {signum.name}"
    assert err.strip().splitlines()[-1] == f"aero2-twin: error: interrupted{named}"
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert not _staging(out)


@pytest.mark.parametrize("signum", SIGNALS, ids=lambda s: s.name)
def test_interrupting_a_run_shorter_than_the_settle_window_gives_metrics_not_a_traceback(tmp_path, signum):
    out = tmp_path / "out"
    proc = _start(tmp_path, out, duration=600.0, metrics={"settle_window": 500.0})
    _wait_for(lambda: _simulating(proc), proc, "the progress line")
    proc.send_signal(signum)
    _finish(proc, signum)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "interrupted" and metrics["simulated_s"] < 500.0
    assert metrics["rmse_deg"] == {"pitch": None, "yaw": None}  # nothing after the settle window yet
