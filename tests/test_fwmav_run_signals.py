"""A signal during ``aero2-twin run`` of a four-wing MAV scenario keeps what flew, as the Aero 2's run does.

The signal is sent from inside the flight (the test's own process runs the command): at a
chosen controller tick, at the start of a trial, or while the outputs are written. Each
test checks the exit status 128 + N, the one error line, and the outputs: a readable log of
the ticks flown and metrics.json with status ``interrupted``, or nothing at all.
"""

from __future__ import annotations

import json
import os
import signal

import numpy as np
import pytest

import twin.pipeline.fwmav_flights as flights
from twin.apps.cli import main
from twin.apps.cli_fwmav import load_with_sets
from twin.io.fwmav_replay import load_fwmav_replay
from twin.sim.fwmav_run import Flight

HOVER = "scenarios/fwmav_hover.yaml"
SIGNALS = [signal.SIGINT, signal.SIGTERM]


def _signal_at_tick(monkeypatch, signum: int, tick: int, trial: int = 0) -> None:
    """The flight of ``trial`` sends ``signum`` to this process when it reaches controller tick ``tick``."""
    real = Flight._tick

    def ticking(self, commands):
        if self.trial == trial and self.n_ticks == tick:
            os.kill(os.getpid(), signum)
        return real(self, commands)

    monkeypatch.setattr(Flight, "_tick", ticking)


def _error_line(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("aero2-twin: error: "), err
    return lines[0]


@pytest.mark.parametrize("signum", SIGNALS, ids=lambda s: s.name)
def test_a_signal_during_the_flight_keeps_a_readable_log_and_metrics_of_what_flew(tmp_path, monkeypatch, capsys,
                                                                                   signum):
    out = tmp_path / "out"
    _signal_at_tick(monkeypatch, signum, 300)   # t = 0.6 s at 500 Hz
    assert main(["run", HOVER, "--set", "duration=4", "--out", str(out)]) == 128 + signum
    line = _error_line(capsys)
    assert line == f"aero2-twin: error: interrupted by {signum.name} at t = 0.600 s of 4 s (log so far in {out})"
    assert sorted(p.name for p in out.iterdir()) == [".aero2-twin.json", "log.mcap", "metrics.json", "scenario.yaml"]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "interrupted" and metrics["error"] in line
    (trial,) = metrics["trials"]
    assert trial["status"] == "interrupted" and trial["simulated_s"] == pytest.approx(0.6)
    assert trial["rmse_pitch_deg"] >= 0.0     # over the ticks flown
    log = load_fwmav_replay(out)
    assert log.data.shape[0] == 300 and np.all(np.isfinite(log.data))
    assert not list(tmp_path.glob(".out.partial-*"))


def test_a_signal_in_the_second_trial_keeps_the_first_whole_and_flies_no_third(tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    _signal_at_tick(monkeypatch, signal.SIGINT, 100, trial=1)
    assert main(["run", HOVER, "--set", "duration=1", "--set", "trials=3", "--out", str(out)]) == 130
    assert _error_line(capsys).endswith(f"at t = 0.200 s of 1 s of trial 1 (log so far in {out})")
    metrics = json.loads((out / "metrics.json").read_text())
    assert [t["status"] for t in metrics["trials"]] == ["ok", "interrupted"]
    assert load_fwmav_replay(out / "log.mcap").data.shape[0] == 500
    assert load_fwmav_replay(out / "log_1.mcap").data.shape[0] == 100
    assert not (out / "log_2.mcap").exists()


def test_a_signal_before_the_first_tick_writes_nothing_and_leaves_the_earlier_run(tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    assert main(["run", HOVER, "--set", "duration=0.5", "--out", str(out)]) == 0
    earlier = (out / "metrics.json").read_bytes()
    capsys.readouterr()
    real = Flight.__init__

    def signalled(self, *args, **kwargs):
        os.kill(os.getpid(), signal.SIGTERM)
        real(self, *args, **kwargs)

    monkeypatch.setattr(Flight, "__init__", signalled)
    assert main(["run", HOVER, "--set", "duration=0.5", "--out", str(out)]) == 143
    assert _error_line(capsys) == "aero2-twin: error: interrupted by SIGTERM"
    assert (out / "metrics.json").read_bytes() == earlier
    assert not list(tmp_path.glob(".out.partial-*"))


def test_a_signal_while_the_outputs_are_written_completes_them_with_status_interrupted(tmp_path, monkeypatch,
                                                                                        capsys):
    out = tmp_path / "out"
    real = flights.FwmavLogWriter.finish

    def signalling_finish(self):
        os.kill(os.getpid(), signal.SIGINT)
        return real(self)

    monkeypatch.setattr(flights.FwmavLogWriter, "finish", signalling_finish)
    assert main(["run", HOVER, "--set", "duration=0.5", "--out", str(out)]) == 130
    assert "SIGINT while the outputs were written (the flights had finished)" in _error_line(capsys)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "interrupted" and metrics["trials"][0]["status"] == "ok"
    assert load_fwmav_replay(out).data.shape[0] == 250


def test_a_flight_that_becomes_non_finite_keeps_its_log_and_exits_3(tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    real = Flight._tick

    def diverging(self, commands):
        real(self, commands)
        if self.n_ticks == 50:
            raise FloatingPointError(f"{self.sc.name}: the state became non-finite at t = {self.t:.3f} s")

    monkeypatch.setattr(Flight, "_tick", diverging)
    assert main(["run", HOVER, "--set", "duration=0.5", "--out", str(out)]) == 3
    assert "run failed: trial 0: fwmav_hover: the state became non-finite at t = 0.100 s" in _error_line(capsys)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "failed" and metrics["trials"][0]["simulated_s"] == pytest.approx(0.1)
    assert load_fwmav_replay(out).data.shape[0] == 50


def test_a_signal_during_a_compiled_flight_keeps_the_ticks_of_the_chunks_done(tmp_path, monkeypatch, capsys):
    import twin.sim.fwmav_compiled as fc

    out = tmp_path / "out"
    real, calls = fc.intact, []

    def signalling_intact(data):   # checked after each second of flight: the signal comes after the first
        calls.append(1)
        if len(calls) == 1:
            os.kill(os.getpid(), signal.SIGINT)
        return real(data)

    monkeypatch.setattr(fc, "intact", signalling_intact)
    assert main(["run", HOVER, "--set", "duration=3", "--backend", "compiled", "--out", str(out)]) == 130
    assert "interrupted by SIGINT at t = 1.000 s of 3 s" in _error_line(capsys)
    monkeypatch.setattr(fc, "intact", real)
    python = Flight(load_with_sets(HOVER, ["duration=3"], None)).run()
    np.testing.assert_array_equal(load_fwmav_replay(out).data, python.data[:500])


def test_a_signal_as_the_second_trial_is_built_keeps_the_first(tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    real = Flight.__init__

    def signalled(self, sc, *, trial=0, **kwargs):
        if trial == 1:
            os.kill(os.getpid(), signal.SIGINT)
        real(self, sc, trial=trial, **kwargs)

    monkeypatch.setattr(Flight, "__init__", signalled)
    assert main(["run", HOVER, "--set", "duration=0.5", "--set", "trials=3", "--out", str(out)]) == 130
    assert _error_line(capsys) == ("aero2-twin: error: interrupted by SIGINT after trial 0 of 3 (the trials after it "
                                   f"were not flown) (log so far in {out})")
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "interrupted" and [t["status"] for t in metrics["trials"]] == ["ok"]
    assert sorted(p.name for p in out.glob("log*.mcap")) == ["log.mcap"]
