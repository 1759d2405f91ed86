"""Validation that works on any data: k-step windows, the rig's voltage range, divergence,
steady tables, the rotor-speed estimate, and hostile files (one line, the right exit status)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from twin.analysis.fit_problem import steady_prediction
from twin.analysis.identify import identify
from twin.analysis.replay_measured import simulate
from twin.analysis.segments import segments
from twin.core.errors import ScenarioError
from twin.io.measured import Measurement, read_measurement
from twin.io.steady import SteadyTable, read_steady_table
from twin.plant import rotor
from twin.plant.model import build_model
from twin.plant.params import get_params, params_to_yaml

ROOT = Path(__file__).resolve().parent.parent
RIG = get_params("quanser_aero_rig")
ENV = {"PYTHONPATH": str(ROOT), "PATH": ""}


def _cli(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "twin", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, env=ENV)


def _csv(path: Path, t, front, back, **channels) -> Path:
    cols = {"t": t, "front_V": front, "back_V": back, **channels}
    lines = [",".join(cols)] + [",".join(f"{c[i]:.9g}" for c in cols.values()) for i in range(len(t))]
    path.write_text("\n".join(lines) + "\n")
    return path


def _measured(params=RIG, seconds: float = 6.0, front=None, back=None) -> Measurement:
    """A record made by the twin itself (both angles, no rotor speeds)."""
    t = np.arange(0, seconds, 0.002)
    front = np.where((t > 0.5) & (t < 2.5), 10.0, 0.0) if front is None else front(t)
    back = np.where(t > 3.0, 8.0, 0.0) if back is None else back(t)
    blank = Measurement("x.csv", t, front, back, {"pitch": np.zeros_like(t), "yaw": np.zeros_like(t)})
    pred = simulate(blank, params, "rig")
    return Measurement("x.csv", t, front, back, {"pitch": pred.channels["pitch"], "yaw": pred.channels["yaw"]})


def test_rotor_speed_from_the_voltage_history_follows_the_model_within_1_rad_s():
    model = build_model(RIG, rotor="rig", scene=False)
    volts = np.concatenate([np.zeros(200), np.full(1500, 10.0), np.full(1000, -20.0), np.full(1500, 1.0),
                            np.zeros(800)])
    d = mujoco.MjData(model)
    spin = rotor.rotor_dofs(model)[0]
    speeds = []
    for v in volts:
        d.ctrl[model.actuator("front_motor").id] = v
        speeds.append(d.qvel[spin])
        mujoco.mj_step(model, d)
    estimate = rotor.speed_history(volts, model.opt.timestep, rotor.rotor_constants(RIG, "front"))
    assert np.max(np.abs(estimate - np.array(speeds))) < 1.0


def test_windows_cover_every_sample_once_and_start_at_the_measured_state():
    m = _measured()
    segs = segments(m, 0.001, 2.0)
    assert len(segs) == 3
    assert np.array_equal(np.concatenate([s.samples for s in segs]), np.arange(len(m.t)))
    windowed = simulate(m, RIG, "rig", window_s=2.0)
    for s in segs:
        assert windowed.channels["pitch"][s.first] == pytest.approx(m.channels["pitch"][s.first], abs=2e-3)


def test_k_step_prediction_of_the_true_model_is_near_perfect_and_a_wrong_one_is_not():
    m = _measured()
    right = simulate(m, RIG, "rig", window_s=2.0)
    wrong = simulate(m, RIG.replace(Cy=3 * RIG.Cy, kT_fwd=1.5 * RIG.kT_fwd), "rig", window_s=2.0)
    rms = lambda p, ch: float(np.sqrt(np.mean((p.channels[ch] - m.channels[ch]) ** 2)))  # noqa: E731
    assert rms(right, "pitch") < 2e-3 and rms(right, "yaw") < 5e-3
    assert rms(wrong, "pitch") > 5 * rms(right, "pitch")


def test_replay_window_writes_the_windowed_figures_and_accepts_the_rig_range_naming_clipping(tmp_path):
    m = _measured(front=lambda t: np.where((t > 0.5) & (t < 1.5), -20.0, 0.0) + np.where(t > 4.0, 26.0, 0.0))
    data = _csv(tmp_path / "pulse.csv", m.t, m.front_V, m.back_V, pitch=m.channels["pitch"], yaw=m.channels["yaw"])
    proc = _cli("replay", data, "--out", tmp_path / "rep", "--window", "2")
    assert proc.returncode == 0, proc.stderr
    n = int(np.count_nonzero(m.front_V > 24.0))
    assert f"front_V: {n} samples beyond +-24 V are clipped" in proc.stderr
    summary = json.loads((tmp_path / "rep" / "replay.json").read_text())
    w = summary["windowed"]
    assert w["window_s"] == 2.0 and w["n_windows"] == 3 and set(w["rmse_rad"]) == {"pitch", "yaw"}
    assert summary["clipped_samples"] == {"front_V": n}


def test_replay_of_a_diverging_parameter_file_exits_3_in_one_line_naming_the_time(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(params_to_yaml(RIG.replace(Jr=1e-12, rotor_mass=1e-6, Km=5.0, Rm=0.01, I_max=0.0), rotor="rig",
                                  name="bad"))
    t = np.arange(0, 2, 0.002)
    data = _csv(tmp_path / "d.csv", t, np.where(t > 0.5, 20.0, 0.0), 0 * t, pitch=0 * t)
    proc = _cli("replay", data, "--params", bad, "--out", tmp_path / "rep", cwd=tmp_path)
    assert proc.returncode == 3, proc.stderr
    assert proc.stderr.count("\n") == 1 and "diverged at t = " in proc.stderr
    assert not (tmp_path / "rep").exists() and not (tmp_path / "MUJOCO_LOG.TXT").exists()


@pytest.mark.parametrize("scale, channel", [(180 / np.pi, "yaw"), (180 / np.pi, "pitch_rate")])
def test_angles_in_degrees_are_detected_on_every_channel(tmp_path, scale, channel):
    t = np.arange(0, 4, 0.002)
    values = {"pitch": 0.1 * np.sin(t), "yaw": 2.0 * np.sin(1.5 * t), "pitch_rate": 0.1 * np.cos(t)}
    values[channel] = values[channel] * scale
    path = _csv(tmp_path / "deg.csv", t, 0 * t, 0 * t, **values)
    with pytest.raises(ScenarioError, match=rf"{channel}: expected rad.*--angle-unit deg"):
        read_measurement(path)


def test_hostile_files_give_one_line_and_exit_2(tmp_path):
    latin = tmp_path / "latin.csv"
    latin.write_bytes("t,front_V,back_V,pitch,note\xb0\n0,0,0,0,1\n0.002,1,0,0.001,1\n0.004,1,0,0.002,1\n"
                      .encode("latin-1"))
    assert read_measurement(latin).channels["pitch"][-1] == pytest.approx(0.002)
    huge = tmp_path / "huge.csv"
    huge.write_text("t,front_V,back_V,pitch\n0,0,0," + "1" * 140_000 + "\n")
    two = _csv(tmp_path / "two.csv", np.array([0.0, 0.002]), np.zeros(2), np.zeros(2), pitch=np.zeros(2))
    for args, expected in (((huge,), "expected comma-separated numbers"),
                           ((two, "--timestep", "1e-8"), "--timestep: expected a step in"),
                           ((two, "--columns", "pitch=\u00b2"), "--columns names a column the file lacks")):
        proc = _cli("replay", *args, "--out", tmp_path / "o")
        assert proc.returncode == 2, (args, proc.stderr)
        assert proc.stderr.count("\n") == 1 and expected in proc.stderr, proc.stderr
    proc = _cli("replay", two, "--out", tmp_path / "two_out")  # a two-row record replays
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "two_out" / "replay.json").read_text())["fit_percent"]["pitch"] is None


def test_steady_tables_are_read_and_fitted(tmp_path):
    truth = RIG.replace(Cr=1.4 * RIG.Cr, kQ_fwd=0.85 * RIG.kQ_fwd)
    volts = np.array([1.0, 2.0, 5.0, 10.0, 15.0])
    table = SteadyTable("t.csv", volts, ("front",) * 5, {})
    pred = steady_prediction(truth, table)
    path = tmp_path / "steady.csv"
    path.write_text("volts,speed_rad_s,pitch_rad\n" + "".join(
        f"{v},{w:.4f},{p:.5f}\n" for v, w, p in zip(volts, pred["speed_rad_s"], pred["pitch_rad"])))
    read = read_steady_table(path)
    assert set(read.values) == {"speed_rad_s", "pitch_rad"}
    result = identify([], tmp_path / "fit", tables=[read], fit=["Cr", "kQ_fwd"], starts=1, figures=False)
    for name in ("Cr", "kQ_fwd"):
        p = result.summary["parameters"][name]
        assert p["identified"] and p["fitted"] == pytest.approx(getattr(truth, name), rel=0.05), name


def test_a_scenarios_parameter_file_is_found_beside_the_scenario_not_in_the_working_folder(tmp_path, monkeypatch):
    from twin.config.scenario import load_scenario

    folder = tmp_path / "project"
    folder.mkdir()
    (folder / "mine.yaml").write_text(params_to_yaml(RIG.replace(Ksp=0.05), rotor="rig", name="mine"))
    text = (ROOT / "scenarios" / "rig_pitch_pulse.yaml").read_text().replace("params: quanser_aero_rig",
                                                                            "params: mine.yaml")
    (folder / "s.yaml").write_text(text)
    monkeypatch.chdir(tmp_path)
    assert load_scenario(folder / "s.yaml").plant.resolved_params().Ksp == 0.05
