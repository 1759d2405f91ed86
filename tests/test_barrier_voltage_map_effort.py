"""The barrier gain's reaching phase, one sensor set per comparison, the decoupled voltage
map of Fellag & Belhocine, control effort per motor on the commanded voltage."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from controllers.voltage_map import VoltageMap, uncancelled_acceleration
from twin.config.compare_spec import load_compare
from twin.config.scenario import parse_scenario
from twin.plant.params import get_params
from twin.sim.runtime import Simulation

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
R2D = 180.0 / math.pi


def _stall(adapt: str) -> dict:
    return {"name": "stall", "duration": 15.0,
            "plant": {"motor_lag": 0.0, "initial": {"pitch_deg": 5.0}, "sensors": {"noise_std_deg": 0.0}},
            "controller": {"type": "smc_barrier", "observer": "none",
                           "pitch": {"adapt": adapt}, "yaw": {"adapt": adapt}}}


def test_barrier_smc_without_observer_reaches_the_surface_from_a_5_degree_start():
    """Obeid et al.'s reaching law Ma' = Mbar |s| (the default): |e| < 0.5 deg after 10 s."""
    rec = Simulation(parse_scenario(_stall("s"))).run().recording
    late = rec["t"] >= 10.0
    assert np.max(np.abs(rec["state.pitch"][late])) * R2D < 0.5
    assert rec["ctrl.phase.pitch"][-1] == 1.0       # the gain switched to the barrier phase


def test_the_printed_reaching_law_on_s_rate_stalls_off_the_surface():
    """Park, Kim & Suk as printed (Ma' = Mbar |s'|, M(0) = 0): s does not move, M never grows."""
    rec = Simulation(parse_scenario(_stall("s_rate"))).run().recording
    assert abs(rec["state.pitch"][-1]) * R2D > 4.5
    assert rec["ctrl.M.pitch"][-1] < 1e-3           # (only encoder steps move s)


def test_every_law_of_the_study_gets_the_same_sensors():
    spec = load_compare(SCENARIOS / "compare_seed001.yaml")
    sensors = {label: sc.plant.sensors for label, sc in spec.scenarios.items()}
    first = next(iter(sensors.values()))
    assert all(s == first for s in sensors.values())
    assert first.rate == "differentiated"           # encoders only: no law gets a rate gyro


def test_a_law_without_observer_gets_rates_differentiated_from_the_encoders_only():
    spec = load_compare(SCENARIOS / "compare_seed001.yaml")
    raw = spec.scenarios["smc_barrier"].model_dump(mode="json")
    raw.update(duration=1.0, metrics={"settle_window": 0.0})
    raw["plant"]["dummy_mass"] = None
    sim = Simulation(parse_scenario(raw))
    rec = sim.run().recording
    T = sim.scenario.control_period
    a = math.exp(-2 * math.pi * raw["plant"]["sensors"]["rate_filter_hz"] * T)
    y = np.stack([rec["meas.pitch"], rec["meas.yaw"]], axis=1)
    want = np.zeros_like(y)                           # r[0] = 0; r[k] = a r[k-1] + (1 - a) dy / T
    for k in range(1, len(y)):
        want[k] = a * want[k - 1] + (1.0 - a) * (y[k] - y[k - 1]) / T
    np.testing.assert_array_equal(rec["meas.pitch_rate"], want[:, 0])
    np.testing.assert_array_equal(rec["meas.yaw_rate"], want[:, 1])
    assert not np.allclose(rec["meas.pitch_rate"], rec["state.pitch_rate"], atol=1e-3)


def test_decoupled_map_inverts_only_the_diagonal_and_leaves_the_drift_in_f():
    model = get_params("fellag2024").linear_model()
    bl, al = model.input_block, model.axis_stiffness()
    vm = VoltageMap(model, "decoupled")
    x = [0.1, -0.2, 0.3, 0.05]
    u = vm.volts(0.4, -0.3, x)
    assert u == pytest.approx((0.4 / bl[0, 0], -0.3 / bl[1, 1]))
    f = uncancelled_acceleration(model, "decoupled", np.array(x), np.array(u))
    want = al @ x + np.array([bl[0, 1] * u[1], bl[1, 0] * u[0]])       # drift + the other rotor
    np.testing.assert_allclose(f, want, rtol=1e-12)
    full = VoltageMap(model, "full").volts(0.4, -0.3, x)
    np.testing.assert_allclose(uncancelled_acceleration(model, "full", np.array(x), np.array(full)), 0.0,
                               atol=1e-12)


def test_control_effort_is_per_motor_on_the_commanded_voltage():
    raw = _stall("s")
    raw["disturbances"] = [{"type": "sinusoid", "axis": "pitch", "amplitude": 0.0, "offset": 3.0}]
    sim = Simulation(parse_scenario(raw))
    result = sim.run()
    from twin.pipeline.run import metrics_of

    m = metrics_of(result)
    rec = result.recording
    for motor in ("front", "back"):
        want = math.sqrt(np.sum(np.clip(rec[f"u_cmd.{motor}"], -24.0, 24.0) ** 2))
        assert m["control_effort"][motor] == pytest.approx(want, rel=1e-12)
    assert m["control_effort_pooled"] == pytest.approx(math.hypot(*m["control_effort"].values()), rel=1e-12)
    applied = math.sqrt(np.sum(rec["u_applied.front"] ** 2))
    assert abs(applied - m["control_effort"]["front"]) > 10.0   # the 3 V disturbance is not the law's effort


@pytest.mark.parametrize("voltage_map", ["full", "decoupled"])
def test_figs_4_5_plot_x5_equal_to_p_plus_the_uncancelled_drift(tmp_path, voltage_map):
    from twin.analysis.plots import third_state
    from twin.apps.cli import main
    from twin.io.replay import load_replay

    out = tmp_path / voltage_map
    assert main(["run", str(SCENARIOS / "sta3_tracking.yaml"), "--out", str(out), "--set", "duration=3",
                 "--set", "metrics.settle_window=1", "--set", f"controller.voltage_map={voltage_map}"]) == 0
    r = load_replay(out)
    x5, P = third_state(r, "pitch")
    model = get_params("fellag2024").linear_model()
    bl, al = model.input_block, model.axis_stiffness()
    xhat = np.column_stack([r.log[f"ctrl.xhat.{n}"] for n in ("pitch", "yaw", "pitch_rate", "yaw_rate")])
    u = np.clip(np.column_stack([r.log["u_cmd.front"], r.log["u_cmd.back"]]), -24, 24)
    if voltage_map == "full":
        unsat = np.all(np.abs(np.column_stack([r.log["u_cmd.front"], r.log["u_cmd.back"]])) < 24, axis=1)
        np.testing.assert_allclose(x5[unsat], P[unsat], atol=1e-9)
    else:
        np.testing.assert_allclose(x5 - P, xhat @ al[0] + bl[0, 1] * u[:, 1], rtol=1e-9, atol=1e-12)
        assert np.max(np.abs(x5 - P)) > 1e-3


def test_compiled_backend_runs_the_decoupled_map_as_the_python_one():
    from twin.config.scenario import load_scenario

    sets = ["duration=3", "metrics.settle_window=1", "controller.voltage_map=decoupled"]
    py = Simulation(load_scenario(SCENARIOS / "sta3_tracking.yaml", sets=sets)).run().recording
    from twin.sim.compiled import CompiledSimulation

    sc = load_scenario(SCENARIOS / "sta3_tracking.yaml", sets=sets + ["controller.backend=compiled"])
    cc = CompiledSimulation(sc).run().recording
    for col in ("u_cmd.front", "u_cmd.back", "state.pitch", "state.yaw"):
        np.testing.assert_allclose(cc[col], py[col], rtol=0, atol=1e-9)
