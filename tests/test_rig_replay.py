"""Open-loop programs, `aero2-twin excite`, and `aero2-twin replay` of measured data."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from controllers import open_loop as ol
from twin.analysis.replay_measured import fit_stats, log_every, replay
from twin.core.errors import ScenarioError
from twin.config.scenario import load_scenario, parse_scenario
from twin.io.log import read
from twin.io.measured import read_measurement
from twin.io.replay import load_replays
from twin.pipeline.run import run_scenario

ROOT = Path(__file__).resolve().parent.parent
ENV = {"PYTHONPATH": str(ROOT), "PATH": "", "MUJOCO_GL": "egl"}


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "twin", *map(str, args)], capture_output=True, text=True,
                          cwd=ROOT, env=ENV)


def test_programs_are_what_their_docstring_says():
    assert ol.Step(1.0, 5.0)(0.99) == 0.0 and ol.Step(1.0, 5.0)(1.0) == 5.0
    assert ol.Pulse(1.0, 2.0, 3.0)(2.9) == 3.0 and ol.Pulse(1.0, 2.0, 3.0)(3.0) == 0.0
    chirp = ol.Chirp(2.0, 0.1, 1.1, 0.0, 10.0)
    assert chirp(0.25) == pytest.approx(2.0 * math.sin(2 * math.pi * (0.1 * 0.25 + 1.0 * 0.0625 / 20.0)))
    prbs = ol.Prbs(4.0, 0.5, 0.0, 10.0, seed=3)
    values = prbs_values = [prbs(0.5 * k + 0.1) for k in range(20)]
    assert set(values) == {-4.0, 4.0} and prbs_values == [ol.Prbs(4.0, 0.5, 0.0, 10.0, seed=3)(0.5 * k + 0.1)
                                                           for k in range(20)]
    ms = ol.Multisine(6.0, (0.1, 0.3), 0.0, 20.0)
    assert max(abs(ms(t)) for t in np.arange(0, 20, 0.01)) <= 6.0
    held = ol.Samples((0.0, 0.5, 1.0), (1.0, 2.0, 3.0))
    assert [held(0.49), held(0.5), held(7.0), held(-1.0)] == [1.0, 2.0, 3.0, 0.0]


def test_open_loop_programs_beyond_18_volts_are_refused_with_one_line():
    raw = {"name": "x", "duration": 10.0, "metrics": {"settle_window": 0.0},
           "controller": {"type": "open_loop", "front": [{"type": "pulse", "start": 1.0, "width_s": 2.0,
                                                           "value_V": 10.0},
                                                          {"type": "step", "time": 2.0, "value_V": 10.0}]}}
    with pytest.raises(ScenarioError, match=r"controller: front: the program reaches 20.00 V; expected \|V\| <= 18 V"):
        parse_scenario(raw)
    raw["controller"]["front"][1]["time"] = 3.0  # the step starts when the pulse ends: 10 V at most
    parse_scenario(raw)


def test_excite_exports_the_program_that_the_twin_plays(tmp_path):
    proc = _cli("excite", ROOT / "scenarios" / "rig_excitation_rich.yaml", "--out", tmp_path / "e.csv")
    assert proc.returncode == 0, proc.stderr
    table = np.loadtxt(tmp_path / "e.csv", delimiter=",", skiprows=1)
    sc = load_scenario(ROOT / "scenarios" / "rig_excitation_rich.yaml", sets=["duration=6.0"])
    rec = run_scenario(sc).result.recording
    np.testing.assert_allclose(rec["u_applied.front"], table[:len(rec["t"]), 1], atol=1e-6)
    assert np.abs(table[:, 1:]).max() <= 18.0 and table[1, 0] == pytest.approx(0.002)
    assert "expected open_loop" in _cli("excite", ROOT / "scenarios" / "sta3_tracking.yaml", "--out",
                                        tmp_path / "x.csv").stderr


@pytest.mark.parametrize("name", ["rig_two_step", "rig_excitation_rich"])
def test_replaying_a_twin_log_reproduces_it_exactly(tmp_path, name):
    sc = load_scenario(ROOT / "scenarios" / f"{name}.yaml", sets=["duration=12.0"])
    rec = run_scenario(sc, tmp_path / "run", whole_recording=True).result.recording
    result = replay(read_measurement(tmp_path / "run"), "quanser_aero_rig", tmp_path / "replay", figure=False)
    pred = result.prediction.channels
    for axis in ("pitch", "yaw"):
        np.testing.assert_array_equal(pred[axis], rec[f"state.{axis}"])
        np.testing.assert_array_equal(pred[f"{axis}_rate"], rec[f"state.{axis}_rate"])
    np.testing.assert_array_equal(pred["front_speed"], rec["rotor.front_speed"])
    np.testing.assert_array_equal(pred["back_speed"], rec["rotor.back_speed"])


def test_replay_command_writes_json_png_and_a_log_with_the_measurement_as_a_ghost(tmp_path):
    sc = load_scenario(ROOT / "scenarios" / "rig_pitch_pulse.yaml", sets=["duration=6.0"])
    run_scenario(sc, tmp_path / "run")
    proc = _cli("replay", tmp_path / "run", "--params", "fellag2024", "--out", tmp_path / "rep")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "rep" / "replay.json").read_text())
    assert set(summary["rmse_rad"]) == {"pitch", "yaw"} and summary["rmse_rad"]["pitch"] > 0.01
    assert summary["not_predicted"] == ["front_speed", "back_speed"]  # Table 1 has no rotor speed
    assert (tmp_path / "rep" / "replay.png").stat().st_size > 10_000
    log = read(tmp_path / "rep" / "log.mcap")
    assert "measured.pitch" in log.recording
    from mcap.reader import make_reader

    with open(tmp_path / "rep" / "log.mcap", "rb") as f:
        topics = {c.topic for c in make_reader(f).get_summary().channels.values()}
    assert "/aero2/measured" in topics
    twin, ghost = load_replays([tmp_path / "rep"])
    assert ghost.label == "measured (rep)"
    measured = read_measurement(tmp_path / "run")
    every = log_every(500.0)  # the replay log is written near 100 Hz, like a run's
    np.testing.assert_array_equal(ghost.t, measured.t[::every])
    np.testing.assert_array_equal(ghost.log["state.pitch"], measured.channels["pitch"][::every])
    assert not np.array_equal(twin.log["state.pitch"], ghost.log["state.pitch"])
    assert _cli("plot", tmp_path / "rep", "--out", tmp_path / "plots").returncode == 0
    # a second replay into the folder replaces it whole (as run, compare and sweep do) ...
    (tmp_path / "rep" / "stale_from_before.png").write_bytes(b"old")  # not the twin's: replaced under --force
    again = _cli("replay", tmp_path / "run", "--params", "quanser_aero_rig", "--out", tmp_path / "rep", "--force")
    assert again.returncode == 0, again.stderr
    assert not (tmp_path / "rep" / "stale_from_before.png").exists()
    assert json.loads((tmp_path / "rep" / "replay.json").read_text())["rmse_rad"] != summary["rmse_rad"]
    # ... and a folder of other files is refused in one line, untouched
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep")
    refused = _cli("replay", tmp_path / "run", "--out", tmp_path / "mine")
    assert refused.returncode == 2 and "no output of aero2-twin" in refused.stderr
    assert len(refused.stderr.strip().splitlines()) == 1 and (tmp_path / "mine" / "notes.txt").read_text() == "keep"
    assert not list(tmp_path.glob(".*partial*"))


def test_fit_percent_is_matlab_compare_nrmse():
    y = np.array([0.0, 1.0, 2.0, 3.0])
    assert fit_stats(y, y)["fit_percent"] == 100.0
    assert fit_stats(y, np.full(4, y.mean()))["fit_percent"] == pytest.approx(0.0)
    assert fit_stats(y, y + 0.5)["rmse"] == pytest.approx(0.5)
