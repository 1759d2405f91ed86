"""Identification on synthetic data made by the twin from a known "true rig".

The true rig is the rig set with several parameters moved by 15-40 %; the data carry
2048-count encoder angles plus 0.1 deg noise and no rotor speeds, as on the real rig. The
pulses log one axis each (as the real pulse experiments do): the front drag kQ_fwd then acts
on the data only through the rotor speed it loads, at one voltage level, where the thrust
kT w^2 hides it: confounded with kT_fwd.
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

import twin.analysis.identify as identify_module
from twin.analysis.identify import candidates, identify
from twin.analysis.replay_measured import simulate
from twin.analysis.segments import Diverged
from twin.config.scenario import load_scenario
from twin.io.measured import Measurement, read_measurement
from twin.plant.params import get_params, params_to_yaml, resolve_params
from twin.pipeline.run import run_scenario

ROOT = Path(__file__).resolve().parent.parent
BASE = get_params("quanser_aero_rig")
TRUTH = BASE.replace(Ksp=BASE.Ksp * 1.15, Cy=BASE.Cy * 0.7, Dy=BASE.Dy * 1.4, kT_fwd=BASE.kT_fwd * 1.25)
ENV = {"PYTHONPATH": str(ROOT), "PATH": ""}


def quantized(angle: np.ndarray, counts: int = 2048) -> np.ndarray:
    q = 2 * math.pi / counts
    return np.round(angle / q) * q


def simulate_pitch(m: Measurement, params) -> np.ndarray:
    return quantized(simulate(m, params, "rig").channels["pitch"])


def synthetic(scenario: str, out: Path, truth_file: Path, keep: tuple[str, ...], *, duration: float,
              noise_deg: float = 0.1) -> Measurement:
    """Run a shipped experiment on the true rig (2048-count encoders plus noise); keep the
    channels ``keep`` only (no rotor speeds, as on the rig)."""
    sc = load_scenario(ROOT / "scenarios" / f"{scenario}.yaml",
                       sets=[f"plant.params={truth_file}", f"plant.sensors.noise_std_deg={noise_deg}",
                             f"duration={duration}"])
    run_scenario(sc, out / scenario)
    m = read_measurement(out / scenario)
    return dataclasses.replace(m, channels={k: v for k, v in m.channels.items() if k in keep})


@pytest.fixture(scope="module")
def pulses(tmp_path_factory):
    work = tmp_path_factory.mktemp("identify")
    truth_file = work / "truth.yaml"
    truth_file.write_text(params_to_yaml(TRUTH, rotor="rig", name="truth"))
    data = [synthetic("rig_pitch_pulse", work / "data", truth_file, ("pitch",), duration=12.0),
            synthetic("rig_yaw_pulse", work / "data", truth_file, ("yaw",), duration=12.0)]
    held = synthetic("rig_two_step", work / "data", truth_file, ("pitch", "yaw"), duration=25.0)
    result = identify(data, work / "fit", validate=[held], starts=1)
    return result, work


def test_pulses_pin_what_they_excite_within_5_percent(pulses):
    result, _ = pulses
    p = result.summary["parameters"]
    for name in ("Ksp", "kT_fwd", "Cy", "Dy"):
        assert p[name]["identified"], (name, p[name]["reason"])
        assert p[name]["fitted"] == pytest.approx(getattr(TRUTH, name), rel=0.05), name
        lo, hi = p[name]["interval_95"]
        assert lo < p[name]["fitted"] < hi and hi > lo


def test_the_true_model_explains_the_data_at_the_noise_floor(pulses):
    result, _ = pulses
    assert result.summary["model_explains_data"], result.summary["cost_over_noise_floor"]
    assert result.summary["cost_over_noise_floor"] < 2.0


def test_what_the_pulses_never_reach_is_not_free_with_the_reason(pulses):
    result, _ = pulses
    p = result.summary["parameters"]
    assert p["I_max"]["identified"] is False and "current limit" in p["I_max"]["reason"]
    assert p["kT_rev"]["identified"] is False and "negative" in p["kT_rev"]["reason"]
    assert p["I_max"]["fitted"] == BASE.I_max and p["kT_rev"]["fitted"] == BASE.kT_rev


def test_every_parameter_gets_a_verdict_and_not_identified_ones_keep_their_base_value(pulses):
    result, _ = pulses
    for name, p in result.summary["parameters"].items():
        assert isinstance(p["identified"], bool)
        if not p["identified"]:
            assert p["reason"] and p["fitted"] == getattr(BASE, name), name


def test_held_out_step_test_is_replayed_and_improves_on_the_base_set(pulses):
    result, _ = pulses
    held, = result.summary["validation"]
    assert held["name"] == "rig_two_step"
    assert held["rmse_open_loop_fitted"]["pitch"] < held["rmse_open_loop_base"]["pitch"]
    assert held["rmse_windowed_fitted"]["pitch"] < 0.01


def test_outputs_are_valid_json_a_loadable_set_a_report_and_figures(pulses):
    result, work = pulses
    out = work / "fit"
    text = (out / "identify.json").read_text()
    summary = json.loads(text, parse_constant=lambda c: pytest.fail(f"bare {c} in identify.json"))
    assert {"cost_over_noise_floor", "correlation", "starts", "model_explains_data"} <= set(summary)
    assert summary["starts"][0]["cost"] is not None
    params, rotor = resolve_params(str(out / "params.yaml"))
    assert rotor == "rig" and params == result.params
    report = (out / "report.md").read_text()
    assert "| I_max | no |" in report and "Held out" in report
    assert (out / "experiment_rig_pitch_pulse.png").stat().st_size > 10_000
    assert (out / "experiment_rig_two_step.png").stat().st_size > 10_000


def test_a_parameter_the_data_cannot_tell_from_its_prior_is_not_identified_and_left_there(tmp_path):
    """The rotor's Stribeck speed shapes the speed-voltage curve below about 100 rad/s, which a
    10 V pulse crosses in a few tens of milliseconds: freed anyway, it gains nothing on its
    prior and stays at it, with the reason."""
    t = np.arange(0, 6, 0.002)
    m = Measurement("p.csv", t, np.where((t > 0.5) & (t < 3.0), 10.0, 0.0), np.zeros_like(t), {"pitch": 0 * t})
    m = dataclasses.replace(m, channels={"pitch": simulate_pitch(m, TRUTH)})
    result = identify([m], tmp_path / "fit", fit=["w_stribeck", "Ksp", "kT_fwd"], starts=1, figures=False)
    ws = result.summary["parameters"]["w_stribeck"]
    assert ws["identified"] is False and ws["fitted"] == BASE.w_stribeck and ws["reason"]
    assert result.summary["parameters"]["Ksp"]["identified"]


def test_a_truth_the_model_does_not_contain_is_flagged_not_fitted_with_confidence(tmp_path):
    """Unequal rotors in the truth (the back rotor's thrust 1.0x the front's, not 1.9x) and a fit
    that cannot change that ratio: the yaw pulse cannot be explained, and identify says so."""
    truth = TRUTH.replace(back_kT_ratio=1.0)
    t = np.arange(0, 10, 0.002)
    m = Measurement("y.csv", t, np.zeros_like(t), np.where((t > 1.0) & (t < 5.0), 10.0, 0.0), {"yaw": 0 * t})
    m = dataclasses.replace(m, channels={"yaw": quantized(simulate(m, truth, "rig").channels["yaw"])})
    result = identify([m], tmp_path / "fit", fit=["Dy", "Cy"], starts=1, figures=False)
    s = result.summary
    assert s["model_explains_data"] is False and s["cost_over_noise_floor"] > 10
    assert any("cannot explain the data" in w for w in s["warnings"])


def test_fit_set_follows_the_data_negative_volts_free_the_reverse_coefficients():
    t = np.arange(0, 4, 0.002)
    zero = np.zeros_like(t)
    forward = Measurement("f.csv", t, np.where(t > 1.0, 10.0, 0.0), zero, {"pitch": zero})
    reverse = Measurement("r.csv", t, np.where(t > 1.0, -20.0, 0.0), zero, {"pitch": zero, "yaw": zero})
    names, why = candidates([forward], [], BASE)
    assert "kT_rev" not in names and "negative" in why["kT_rev"]
    assert "Dy" not in names and "yaw" in why["Dy"]
    assert "Km" not in names and "rotor speeds" in why["Km"]
    names, _ = candidates([reverse], [], BASE)
    assert {"kT_rev", "kQ_rev", "Dy", "Cy"} <= set(names) and "kQ_fwd" not in names  # no forward front volts


def test_all_zero_voltage_record_identifies_nothing_and_never_gives_zero_width_intervals(tmp_path):
    t = np.arange(0, 3, 0.002)
    zero = np.zeros_like(t)
    m = Measurement("rest.csv", t, zero, zero, {"pitch": zero, "yaw": zero})
    result = identify([m], tmp_path / "fit", starts=1, figures=False)
    for name, p in result.summary["parameters"].items():
        assert p["identified"] is False, name
        if p["interval_95"] is not None:
            lo, hi = p["interval_95"]
            assert hi > lo * 1.2, name
    json.loads((tmp_path / "fit" / "identify.json").read_text(), parse_constant=lambda c: pytest.fail(c))


def test_a_diverging_start_is_recorded_and_the_fit_goes_on(tmp_path, monkeypatch):
    t = np.arange(0, 3, 0.002)
    volts = np.where(t > 0.5, 10.0, 0.0)
    m = Measurement("p.csv", t, volts, np.zeros_like(t), {"pitch": 0.01 * np.minimum(t, 1.0)})
    real = identify_module._least_squares
    calls = []

    def first_diverges(problem, z0, lo, hi, evals):
        calls.append(1)
        if len(calls) == 1:
            raise Diverged("p.csv", 1.25)
        return real(problem, z0, lo, hi, evals)

    monkeypatch.setattr(identify_module, "_least_squares", first_diverges)
    result = identify([m], tmp_path / "fit", fit=["Ksp"], starts=2, figures=False)
    first, second = result.summary["starts"]
    assert first["cost"] is None and "diverged at t = 1.25 s" in first["error"]
    assert second["cost"] is not None


def test_cli_identify_one_line_problems_and_nothing_written(tmp_path):
    m = tmp_path / "m.csv"
    m.write_text("t,front_V,back_V,pitch\n0,0,0,0\n0.002,1,0,0\n")
    for args, expected in ((["--fit", "Ksp,bogus"], "bogus: expected a rig parameter"),
                           (["--starts", "99999999999999999999"], "--starts: expected 1 to 50"),
                           (["--timestep", "1e-300"], "--timestep: expected a step in"),
                           (["--bounds", "Ksp=2:1"], "expected NAME=LO:HI")):
        proc = subprocess.run([sys.executable, "-m", "twin", "identify", str(m), "--out", str(tmp_path / "o"),
                               *args], capture_output=True, text=True, cwd=ROOT, env=ENV)
        assert proc.returncode == 2, (args, proc.stderr)
        assert proc.stderr.count("\n") == 1 and expected in proc.stderr, proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.csv"]  # no output folder, no staging folder


def test_cli_identify_names_the_set_after_its_folder(tmp_path):
    sc = load_scenario(ROOT / "scenarios" / "rig_pitch_pulse.yaml", sets=["duration=3.0"])
    run_scenario(sc, tmp_path / "data")
    cmd = [sys.executable, "-m", "twin", "identify", str(tmp_path / "data"), "--out", str(tmp_path / "fit"),
           "--fit", "Ksp", "--starts", "1", "--no-figures", "--window", "0"]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=ENV)
    assert proc.returncode == 0, proc.stderr
    assert yaml.safe_load((tmp_path / "fit" / "params.yaml").read_text())["name"] == "identified_fit"
    assert "Ksp" in proc.stdout and "x the noise floor" in proc.stdout
    assert not (ROOT / "MUJOCO_LOG.TXT").exists() and not (tmp_path / "MUJOCO_LOG.TXT").exists()
    assert math.isfinite(json.loads((tmp_path / "fit" / "identify.json").read_text())["cost_after"])
