"""The tick written once: every built-in law and plant feature gives the same recording on both backends.

Three runs of each case: the compiled backend (the C callback in mjcb_control), the
Python backend (the same tick called from a Python callback) and the Python backend
driving the law's class (controllers/*.py, through the Controller protocol) instead of
its kernel. The classes are wrappers over the kernel functions (controllers/kernels.py),
so the third run checks how a class packs its numbers and calls them, and the host's
controller path. Claims: all three agree to the last bit; and the whole tick run as
plain Python (the uncompiled source of twin.sim.kernels.tick) gives the jitted tick's
recording to the last bit.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from conftest import small_scenario
from twin.config.scenario import parse_scenario
from twin.sim.callback import control_callback
from twin.sim.compiled import CompiledSimulation
from twin.sim.kernels import tick
from twin.sim.runtime import Simulation, ticks_done

WAYPOINTS = {"type": "waypoints", "points_deg": [[0.0, 0.0], [0.5, 4.0], [1.0, -3.0], [1.5, 2.0]]}
FEATURES = {"dummy_mass": {}, "uncertainty": {"percent": 20.0},
            "actuator": {"delay": 0.01, "notch": {"frequency_hz": 12.5}, "second_order": {}},
            "sensors": {"noise_std_deg": 0.02, "rate_noise_std_deg_s": 0.5}}

LAWS = {
    "sta3": {"type": "sta3", "pitch": {"k1": 0.5, "k2": 0.5, "k3": 0.05}, "yaw": {"k1": 0.5, "k2": 0.5, "k3": 0.05}},
    "pd": {"type": "pd"},
    "sta": {"type": "sta", "observer": "p"},
    "adaptive_sta": {"type": "adaptive_sta", "observer": "pi"},
    "smc_barrier": {"type": "smc_barrier"},
    "pi_observer_smc": {"type": "pi_observer_smc"},
}


def _scenario(law: dict, backend: str, **overrides):
    return parse_scenario(small_scenario(duration=1.5, controller={**law, "backend": backend}, **overrides))


def _three_runs(law: dict, **overrides):
    cc = CompiledSimulation(_scenario(law, "compiled", **overrides)).run()
    py_sim = Simulation(_scenario(law, "python", **overrides))
    py = py_sim.run()
    cls = Simulation(py_sim.scenario, controller=py_sim.controller).run()
    return cc, py, cls


@pytest.mark.parametrize("law", list(LAWS))
def test_each_law_gives_the_same_recording_compiled_in_python_and_as_its_class(law):
    cc, py, cls = _three_runs(LAWS[law])
    assert cc.status == py.status == cls.status == "ok"
    assert cc.recording.columns == py.recording.columns == cls.recording.columns
    assert cc.recording.n == py.recording.n == cls.recording.n == py.scenario.n_ticks
    assert np.array_equal(cc.recording.data, py.recording.data)
    assert np.array_equal(cls.recording.data, py.recording.data)
    assert cc.sliding_names == py.sliding_names == cls.sliding_names


@pytest.mark.parametrize("law", ["sta3", "pd", "pi_observer_smc"])
def test_every_plant_feature_runs_the_same_on_both_backends(law):
    cc, py, cls = _three_runs(LAWS[law], plant=FEATURES,
                              reference={"pitch": WAYPOINTS, "yaw": dict(WAYPOINTS, interpolation="pchip")})
    assert cc.status == py.status == cls.status == "ok"
    for extra in ("dummy.swing", "u_actuator.front"):
        assert extra in py.recording
    assert np.array_equal(cc.recording.data, py.recording.data)
    assert np.array_equal(cls.recording.data, py.recording.data)


def _plain_python_recording(sim: Simulation) -> np.ndarray:
    """The run of ``sim`` with the tick's plain Python source (no numba) in the callback."""
    sim.reset()
    m, d, ud, rec, inst = sim.model, sim.data, sim.data.userdata, sim.recording, sim.instance
    flat = [np.zeros(0) if x is None else x.reshape(-1) for x in (inst.encoder_noise, inst.rate_noise)]

    def callback(m, d):
        status = tick.control(ud, d.time, d.qpos, d.qvel, d.act, d.ctrl, d.qfrc_applied, d.xpos.reshape(-1),
                              d.site_xpos.reshape(-1), rec.buffer.reshape(-1), *flat)
        assert status == 0

    with control_callback(callback):
        mujoco.mj_step(m, d, nstep=sim.n_ticks * sim.scenario.steps_per_tick)
    rec.n = ticks_done(ud, rec)
    return rec.data.copy()


@pytest.mark.parametrize("law", ["sta3", "adaptive_sta", "pi_observer_smc"])
def test_the_whole_tick_uncompiled_gives_the_jitted_ticks_recording(law):
    sim = Simulation(parse_scenario(small_scenario(
        duration=1.0, controller={**LAWS[law], "backend": "python"}, plant=FEATURES,
        reference={"pitch": WAYPOINTS, "yaw": dict(WAYPOINTS, interpolation="pchip")})))
    plain = _plain_python_recording(sim)
    jitted = sim.run().recording
    assert jitted.n == sim.n_ticks == plain.shape[0]
    assert np.array_equal(plain, jitted.data)


def test_the_explicit_loop_gives_the_callbacks_recording_with_every_feature():
    sim = Simulation(_scenario(LAWS["adaptive_sta"], "python", plant=FEATURES,
                               physics={"timestep": 0.0005, "integrator": "RK4"}))
    a = sim.run(driver="callback").recording.data.copy()
    b = sim.run(driver="loop").recording.data
    assert np.array_equal(a, b)


def test_a_reference_the_host_replaces_is_what_the_law_tracks():
    sim = Simulation(_scenario(LAWS["pd"], "python"))
    sim.ref_pitch = lambda t: (0.05 * t, 0.05, 0.0)
    sim.reset()
    rec = sim.run(driver="loop").recording
    np.testing.assert_array_equal(rec["ref.pitch"], 0.05 * rec["t"])
    assert np.all(rec["ref.pitch_rate"] == 0.05)
