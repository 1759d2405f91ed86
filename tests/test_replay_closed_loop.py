"""`aero2-twin replay DATA --closed-loop SCENARIO`: the scenario's controller on the twin against the recorded reference."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from controllers.policy import TRUST_ENV
from twin.io.log import read
from twin.plant.params import get_params, params_to_yaml
from twin.pipeline.run import run_scenario
from twin.config.scenario import parse_scenario

ROOT = Path(__file__).resolve().parent.parent
ENV = {"PYTHONPATH": str(ROOT), "PATH": "", "MUJOCO_GL": "egl"}

SCENARIO = {
    "name": "closed_loop_record", "duration": 6.0, "seed": 0,
    "physics": {"timestep": 0.001, "integrator": "Euler"},
    "plant": {"params": "fellag2024", "stiffness": "gravity",
              "sensors": {"pitch_counts_per_rev": 2880, "yaw_counts_per_rev": 4096, "noise_std_deg": 0.0}},
    "reference": {"pitch": {"type": "square", "amplitude_deg": 15.0, "period": 4.0},
                  "yaw": {"type": "square", "amplitude_deg": 30.0, "period": 6.0}},
    "controller": {"type": "sta3", "rate": 500.0, "pitch": {"k1": 1.0, "k2": 0.5, "k3": 0.05},
                   "yaw": {"k1": 1.0, "k2": 0.5, "k3": 0.05}, "observer_poles": [-20.0, -21.0, -22.0, -23.0],
                   "sliding_epsilon": [0.03, 0.03]},
    "log": {"rate": 500.0}, "metrics": {"settle_window": 0.0},
}


def _cli(*args, cwd: Path = ROOT):
    return subprocess.run([sys.executable, "-m", "twin", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, env=ENV)


@pytest.fixture(scope="module")
def record(tmp_path_factory):
    """A closed-loop record made by the twin (the truth: fellag2024), its scenario with a
    different reference (so that only the record's columns can give the right one), and a
    perturbed parameter file."""
    folder = tmp_path_factory.mktemp("closed_loop")
    run = run_scenario(parse_scenario(SCENARIO), folder / "truth")
    assert run.result.status == "ok"
    rec = read(folder / "truth" / "log.mcap").recording
    columns = {"t": rec["t"], "front_V": rec["u_applied.front"], "back_V": rec["u_applied.back"],
               "pitch": rec["meas.pitch"], "yaw": rec["meas.yaw"], "theta_ref": rec["ref.pitch"],
               "ref_yaw": rec["ref.yaw"]}
    csv = folder / "record.csv"
    np.savetxt(csv, np.column_stack(list(columns.values())), delimiter=",", header=",".join(columns), comments="")
    other = {**SCENARIO, "reference": {"pitch": {"type": "constant"}, "yaw": {"type": "constant"}}}
    scenario = folder / "controller.yaml"
    scenario.write_text(yaml.safe_dump(other))
    base = get_params("fellag2024")
    perturbed = dataclasses.replace(base, Jp=1.3 * base.Jp, Jy=1.3 * base.Jy)  # the truth differs
    params = folder / "perturbed.yaml"
    params.write_text(params_to_yaml(perturbed, rotor="table1", name="perturbed"))
    return folder, csv, scenario, params


def test_the_matching_set_replays_the_closed_loop_record_and_a_perturbed_one_does_not(record):
    folder, csv, scenario, params = record
    figures = {}
    for name, params_arg in (("match", "fellag2024"), ("perturbed", params)):
        proc = _cli("replay", csv, "--params", params_arg, "--out", folder / name, "--closed-loop", scenario,
                    "--columns", "ref_pitch=theta_ref")
        assert proc.returncode == 0, proc.stderr
        assert "closed loop (sta3" in proc.stdout
        figures[name] = json.loads((folder / name / "replay.json").read_text())["closed_loop"]
        assert (folder / name / "replay.png").is_file()
    match, perturbed = figures["match"], figures["perturbed"]
    assert match["reference_source"] == {"pitch": "record", "yaw": "record"}
    assert match["scenario"] == str(scenario)
    for axis in ("pitch", "yaw"):
        assert match["rmse_rad"][axis] < 1e-6
        assert perturbed["rmse_rad"][axis] > 1e-3
    for motor in ("front", "back"):
        assert match["rmse_volts"][motor] < 1e-6
        assert perturbed["rmse_volts"][motor] > 0.05


def test_a_record_without_reference_columns_uses_the_scenarios_reference(record, tmp_path):
    folder, csv, _scenario, _params = record
    data = np.genfromtxt(csv, delimiter=",", names=True)
    plain = tmp_path / "plain.csv"
    names = ("t", "front_V", "back_V", "pitch", "yaw")
    np.savetxt(plain, np.column_stack([data[n] for n in names]), delimiter=",", header=",".join(names), comments="")
    truth = tmp_path / "truth.yaml"
    truth.write_text(yaml.safe_dump(SCENARIO))
    proc = _cli("replay", plain, "--params", "fellag2024", "--out", tmp_path / "out", "--closed-loop", truth)
    assert proc.returncode == 0, proc.stderr
    closed = json.loads((tmp_path / "out" / "replay.json").read_text())["closed_loop"]
    assert closed["reference_source"] == {"pitch": "scenario", "yaw": "scenario"}
    assert max(closed["rmse_rad"].values()) < 1e-6


def test_a_bad_closed_loop_scenario_is_one_line_exit_2_and_nothing_written(record, tmp_path):
    _folder, csv, _scenario, _params = record
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({**SCENARIO, "controller": {**SCENARIO["controller"], "gain_typo": 1.0}}))
    proc = _cli("replay", csv, "--params", "fellag2024", "--out", tmp_path / "out", "--closed-loop", bad)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "gain_typo" in proc.stderr
    assert not (tmp_path / "out").exists()


def test_held_waypoints_hold_each_value_with_zero_rate():
    from twin.analysis.replay_closed_loop import reference_points_deg
    from twin.plant.references import Waypoints

    held = Waypoints([0.0, 1.0, 2.0], [0.0, 0.5, -0.2], "hold")
    assert [held(0.99), held(1.0), held(1.99), held(5.0)] == [(0.0, 0.0, 0.0), (0.5, 0.0, 0.0), (0.5, 0.0, 0.0),
                                                               (-0.2, 0.0, 0.0)]
    t = np.array([0.0, 0.1, 0.2, 0.3])
    points = reference_points_deg(t, np.radians([1.0, 1.0, 2.0, 2.0]))
    np.testing.assert_allclose(points, [[0.0, 1.0], [0.1999, 2.0], [0.2999, 2.0]])


def test_a_policy_controller_runs_only_with_allow_code(record, tmp_path):
    _folder, csv, _scenario, _params = record
    assert TRUST_ENV not in ENV  # the commands below run with ENV only
    (tmp_path / "probe_policy.py").write_text('from pathlib import Path\nPath("IMPORTED").write_text("ran")\n'
                                              "def act(obs):\n    return [0.0, 0.0]\n")
    policy = tmp_path / "policy.yaml"
    policy.write_text(yaml.safe_dump({**SCENARIO, "controller": {"type": "policy", "policy": "probe_policy:act",
                                                                  "rate": 100.0}, "log": {"rate": 100.0}}))
    args = ("replay", csv, "--params", "fellag2024", "--out", tmp_path / "out", "--closed-loop", policy)
    proc = _cli(*args, cwd=tmp_path)
    assert proc.returncode == 2 and "--allow-code" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "IMPORTED").exists() and not (tmp_path / "out").exists()
    proc = _cli(*args, "--allow-code", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "IMPORTED").exists()
    closed = json.loads((tmp_path / "out" / "replay.json").read_text())["closed_loop"]
    assert closed["controller"] == "policy" and closed["rmse_volts"]["front"] > 1.0  # zero volts: not the record's
