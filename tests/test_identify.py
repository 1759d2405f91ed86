"""Identification on synthetic data: a known "true rig", encoder quantization and noise."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from twin.analysis.identify import DEFAULT_FIT, data_warnings, identify
from twin.config.scenario import load_scenario
from twin.io.measured import Measurement, read_measurement
from twin.plant.params import load_params_file, resolve_params
from twin.pipeline.run import run_scenario

ROOT = Path(__file__).resolve().parent.parent
TRUE_RIG = ROOT / "tests" / "data" / "true_rig.yaml"
EXPERIMENTS = ("rig_pitch_pulse", "rig_yaw_pulse", "rig_two_step")


def synthetic(name: str, out: Path, *, noise_deg: float = 0.1):
    """Run a shipped experiment on the true rig: 2048-count encoders plus Gaussian noise;
    the measurement keeps the encoder angles only (no rotor speeds, as on the rig)."""
    sc = load_scenario(ROOT / "scenarios" / f"{name}.yaml",
                       sets=[f"plant.params={TRUE_RIG}", f"plant.sensors.noise_std_deg={noise_deg}"])
    run_scenario(sc, out / name)
    m = read_measurement(out / name)
    return dataclasses.replace(m, channels={k: v for k, v in m.channels.items() if k in ("pitch", "yaw")})


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    work = tmp_path_factory.mktemp("identify")
    data = [synthetic(n, work / "data") for n in EXPERIMENTS]
    result = identify(data, work / "fit", report=True)
    return result, data, work


def test_every_fitted_parameter_is_within_2_percent_of_the_truth_and_inside_its_interval(fitted):
    result, _, _ = fitted
    truth, _ = load_params_file(TRUE_RIG)
    assert set(result.summary["parameters"]) == set(DEFAULT_FIT)
    for name, p in result.summary["parameters"].items():
        true = getattr(truth, name)
        assert p["fitted"] == pytest.approx(true, rel=0.02), name
        lo, hi = p["interval_95"]
        assert lo <= true <= hi, (name, lo, true, hi)
    assert not result.summary["warnings"]


def test_the_fit_leaves_only_noise_and_improves_every_experiment(fitted):
    result, _, _ = fitted
    for exp in result.summary["experiments"]:
        for axis in ("pitch", "yaw"):
            assert exp["rmse_after"][axis] < 0.0025  # encoder noise 0.1 deg + 2048-count quantization
            assert exp["rmse_after"][axis] < 0.2 * exp["rmse_before"][axis]


def test_outputs_params_yaml_loads_by_name_and_in_a_scenario_and_the_report_exists(fitted, tmp_path):
    result, data, work = fitted
    out = work / "fit"
    params, rotor = resolve_params(str(out / "params.yaml"))
    assert rotor == "rig" and params == result.params
    summary = json.loads((out / "identify.json").read_text())
    assert {"initial", "fitted", "interval_95"} <= set(summary["parameters"]["Ksp"])
    assert {"rmse_before", "rmse_after"} <= set(summary["experiments"][0])
    assert all((out / f"overlay_{m.name}.png").stat().st_size > 10_000 for m in data)
    assert (out / "report" / "report.html").stat().st_size > 10_000
    sc = load_scenario(ROOT / "scenarios" / "rig_two_step.yaml", sets=[f"plant.params={out / 'params.yaml'}",
                                                                       "duration=2.0"])
    assert sc.plant.resolved_params() == result.params
    proc = subprocess.run([sys.executable, "-m", "twin", "replay", str(work / "data" / "rig_two_step"),
                           "--params", str(out / "params.yaml"), "--out", str(tmp_path / "rep")],
                          capture_output=True, text=True, cwd=ROOT, env={"PYTHONPATH": str(ROOT), "PATH": ""})
    assert proc.returncode == 0, proc.stderr
    rep = json.loads((tmp_path / "rep" / "replay.json").read_text())
    assert rep["rmse_rad"]["pitch"] < 0.0025 and rep["rmse_rad"]["yaw"] < 0.0025


def test_data_that_cannot_pin_a_parameter_is_named():
    t = np.arange(0, 4, 0.002)
    m = Measurement("pitch_only.csv", t, np.where(t > 1.0, 10.0, 0.0), np.zeros_like(t), {"pitch": np.zeros_like(t)})
    why = data_warnings(["Dy", "kQ_fwd", "kT_rev", "Km", "Cr", "Jp", "Ksp"], [m])
    assert set(why) == {"Dy", "kQ_fwd", "kT_rev", "Km", "Cr", "Jp"}  # pitch + one 10 V level pins Ksp only
    assert "no experiment measures yaw" in why["Dy"]
    assert "front volts with yaw measured" in why["kQ_fwd"]
    assert "negative volts" in why["kT_rev"]
    assert "only ratios to the inertias" in why["Jp"]


def test_cli_identify_names_the_set_after_its_folder_and_replaces_the_folder_whole(tmp_path):
    sc = load_scenario(ROOT / "scenarios" / "rig_pitch_pulse.yaml", sets=["duration=3.0"])
    run_scenario(sc, tmp_path / "data")
    env = {"PYTHONPATH": str(ROOT), "PATH": ""}
    cmd = [sys.executable, "-m", "twin", "identify", str(tmp_path / "data"), "--out", str(tmp_path / "fit"),
           "--fit", "Ksp", "--starts", "1", "--no-report"]
    first = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=env)
    assert first.returncode == 0, first.stderr
    assert yaml.safe_load((tmp_path / "fit" / "params.yaml").read_text())["name"] == "identified_fit"
    (tmp_path / "fit" / "stale_from_before.png").write_bytes(b"old")  # not the twin's: replaced under --force
    assert subprocess.run([*cmd, "--force"], capture_output=True, text=True, cwd=ROOT, env=env).returncode == 0
    assert sorted(p.name for p in (tmp_path / "fit").iterdir()) == [".aero2-twin.json", "identify.json",
                                                                   "overlay_data.png", "params.yaml"]


def test_cli_identify_bad_parameter_name_is_one_line(tmp_path):
    m = tmp_path / "m.csv"
    m.write_text("t,front_V,back_V,pitch\n0,0,0,0\n0.002,1,0,0\n")
    proc = subprocess.run([sys.executable, "-m", "twin", "identify", str(m), "--out", str(tmp_path / "o"),
                           "--fit", "Ksp,bogus"], capture_output=True, text=True, cwd=ROOT,
                          env={"PYTHONPATH": str(ROOT), "PATH": ""})
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "bogus: expected a rig parameter" in proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.csv"]  # no output folder, no staging folder
