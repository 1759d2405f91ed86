"""The control loop in mjcb_control: ticks, drivers, failures, determinism."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from conftest import small_scenario
from twin.core.callback import control_callback
from twin.sim.runtime import Simulation
from twin.config.scenario import parse_scenario


def _sim(**overrides) -> Simulation:
    return Simulation(parse_scenario(small_scenario(**overrides)))


class _Wrapped:
    """The scenario's law as a user's Python Controller, with ``update`` replaced."""

    def __init__(self, sim: Simulation, update) -> None:
        inner = sim.controller
        self.signal_names, self.sliding_names = inner.signal_names, inner.sliding_names
        self.reset, self.signals, self.inner_update = inner.reset, inner.signals, inner.update
        self.update = lambda t, y, r: update(self, t, y, r)


def _with_controller(sim: Simulation, update) -> Simulation:
    return Simulation(sim.scenario, controller=_Wrapped(sim, update))


@pytest.mark.parametrize("integrator", ["Euler", "RK4", "implicitfast"])
def test_callback_and_explicit_loop_give_the_same_trajectory_to_the_last_bit(integrator):
    sim = _sim(physics={"timestep": 0.0005, "integrator": integrator},
               controller={"type": "sta3", "rate": 500.0})
    a = sim.run(driver="callback")
    rec_a = a.recording.data.copy()
    b = sim.run(driver="loop")
    assert a.status == b.status == "ok"
    assert np.array_equal(rec_a, b.recording.data)
    assert np.array_equal(a.recording["t"], np.arange(a.recording.n) * 0.002)


def test_the_controller_acts_only_on_its_ticks_under_rk4():
    calls = []
    sim = _with_controller(_sim(physics={"timestep": 0.001, "integrator": "RK4"},
                                controller={"type": "sta3", "rate": 250.0}),
                           lambda c, t, y, r: (calls.append(t), c.inner_update(t, y, r))[1])
    result = sim.run()
    assert result.status == "ok"
    assert len(calls) == sim.n_ticks == 750
    np.testing.assert_allclose(np.diff(calls), 0.004, rtol=1e-9)


def test_the_previous_callback_is_restored_after_the_controller_raises():
    def boom(c, t, y, r):
        raise RuntimeError("controller failure")

    sim = _with_controller(_sim(), boom)  # (compiling an MjSpec calls mjcb_control: build before installing one)
    sentinel = lambda m, d: None
    mujoco.set_mjcb_control(sentinel)
    try:
        result = sim.run()  # a law that raises ends the run as failed, in one line (ControllerError)
        assert result.status == "failed" and result.recording.n == 0
        assert result.error.endswith("raised RuntimeError: controller failure at t = 0.0000 s")
        assert mujoco.get_mjcb_control() is sentinel
    finally:
        mujoco.set_mjcb_control(None)


def test_control_callback_context_restores_none():
    with control_callback(lambda m, d: None):
        assert mujoco.get_mjcb_control() is not None
    assert mujoco.get_mjcb_control() is None


def test_a_non_finite_state_stops_the_run_and_keeps_the_recording():
    def blow_up(c, t, y, r):
        u = c.inner_update(t, y, r)
        return (math.nan, u[1]) if t >= 1.0 else u

    sim = _with_controller(_sim(duration=2.0), blow_up)
    result = sim.run()
    assert result.status == "failed"
    assert "non-finite" in result.error
    assert result.recording.n == 1000  # ticks 0 .. 0.999 s recorded
    assert np.all(np.isfinite(result.recording.data))


def test_same_seed_gives_identical_arrays_and_another_seed_differs():
    noisy = {"sensors": {"noise_std_deg": 0.05}}
    a = _sim(plant=noisy, seed=7).run().recording.data.copy()
    b = _sim(plant=noisy, seed=7).run().recording.data.copy()
    c = _sim(plant=noisy, seed=8).run().recording.data.copy()
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_encoders_quantize_at_the_vendor_resolution():
    rec = _sim(duration=1.0).run().recording
    q = 2 * math.pi / 2880
    k = rec["meas.pitch"] / q
    np.testing.assert_allclose(k, np.round(k), atol=1e-9)
    assert np.max(np.abs(rec["meas.pitch"] - rec["state.pitch"])) <= q / 2 + 1e-12


def test_voltage_disturbance_adds_to_the_command_and_saturates():
    rec = _sim(duration=1.0).run().recording
    expected = np.clip(rec["u_cmd.back"] + rec["dist.voltage_yaw"], -24, 24)
    np.testing.assert_array_equal(rec["u_applied.back"], expected)
    np.testing.assert_allclose(rec["dist.voltage_yaw"], 0.2 * np.sin(rec["t"]) - 1.0)


def test_torque_disturbance_acts_on_the_hinge():
    free = _sim(duration=1.0, reference={}, controller={"type": "sta3", "pitch": {"k1": 1e-9, "k2": 1e-9, "k3": 1e-9},
                                                          "yaw": {"k1": 1e-9, "k2": 1e-9, "k3": 1e-9}},
                disturbances=[{"type": "step", "axis": "yaw", "channel": "torque", "time": 0.0, "value": 0.01}])
    rec = free.run().recording
    # yaw: Jy psi'' = tau - Dy psi' -> psi' ~ tau t / Jy early on
    assert rec["state.yaw_rate"][-1] == pytest.approx(0.01 / 0.0238 * 0.999, rel=0.05)
