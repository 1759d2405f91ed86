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
from twin.core.callback import control_callback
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


# ---- the decoupled voltage map, barrier reaching laws and plant extras, on both backends ------------------------------------

@pytest.mark.parametrize("adapt", ["s", "s_rate"])
def test_the_barrier_gains_reaching_laws_run_the_same_on_both_backends(adapt):
    """Ma' = m_bar |s| (adapt s) and m_bar |s'| (s_rate), without observer from a 3 deg start."""
    law = {"type": "smc_barrier", "observer": "none", "pitch": {"adapt": adapt}, "yaw": {"adapt": adapt}}
    cc, py, cls = _three_runs(law, plant={"initial": {"pitch_deg": 3.0}})
    assert cc.status == py.status == cls.status == "ok"
    assert np.array_equal(cc.recording.data, py.recording.data)
    assert np.array_equal(cls.recording.data, py.recording.data)
    rec = py.recording
    reaching = rec["ctrl.phase.pitch"] == 0.0
    assert reaching[0] and np.ptp(rec["ctrl.M.pitch"][reaching]) > 0.0   # the phase-a gain adapted


def test_the_two_reaching_laws_differ():
    law = {"type": "smc_barrier", "observer": "none"}
    runs = [CompiledSimulation(_scenario({**law, "pitch": {"adapt": a}, "yaw": {"adapt": a}}, "compiled",
                                         plant={"initial": {"pitch_deg": 3.0}})).run() for a in ("s", "s_rate")]
    assert not np.array_equal(runs[0].recording["ctrl.M.pitch"], runs[1].recording["ctrl.M.pitch"])


@pytest.mark.parametrize("law", ["sta3", "pd", "pi_observer_smc"])
def test_the_decoupled_voltage_map_runs_the_same_on_both_backends(law):
    cc, py, cls = _three_runs({**LAWS[law], "voltage_map": "decoupled"})
    assert cc.status == py.status == cls.status == "ok"
    assert np.array_equal(cc.recording.data, py.recording.data)
    assert np.array_equal(cls.recording.data, py.recording.data)
    full = CompiledSimulation(_scenario(LAWS[law], "compiled")).run()
    assert not np.allclose(full.recording["u_cmd.front"], cc.recording["u_cmd.front"])  # the map is used


@pytest.mark.parametrize("law", ["pd", "smc_barrier"])
def test_rates_differentiated_from_the_encoders_run_the_same_on_both_backends(law):
    sensors = {"rate": "differentiated", "rate_filter_hz": 30.0, "noise_std_deg": 0.02,
               "rate_noise_std_deg_s": 0.5}   # the rate noise belongs to a rate sensor: unused here
    cc, py, cls = _three_runs({**LAWS[law], "observer": "none"}, plant={"sensors": sensors})
    assert cc.status == py.status == cls.status == "ok"
    assert np.array_equal(cc.recording.data, py.recording.data)
    assert np.array_equal(cls.recording.data, py.recording.data)
    rec = py.recording
    assert rec["meas.pitch_rate"][0] == rec["meas.yaw_rate"][0] == 0.0   # no previous sample on tick 0
    T = py.scenario.control_period
    a = np.exp(-2 * np.pi * 30.0 * T)
    # r[k] - a r[k-1] = (1 - a) (y[k] - y[k-1]) / T: the filter's equation on the recorded angles
    np.testing.assert_allclose(rec["meas.pitch_rate"][1:] - a * rec["meas.pitch_rate"][:-1],
                               (1 - a) * np.diff(rec["meas.pitch"]) / T, rtol=0, atol=1e-9)


# ---- open-loop programs and rig mode on the kernel -------------------------------

PROGRAMS = {
    "type": "open_loop", "rate": 500,
    "front": [{"type": "step", "time": 0.1, "value_V": 4.0}, {"type": "pulse", "start": 0.3, "width_s": 0.2, "value_V": -3.0},
              {"type": "chirp", "amplitude_V": 2.0, "offset_V": 1.0, "f0_hz": 0.5, "f1_hz": 4.0, "start": 0.5,
               "duration_s": 0.8},
              {"type": "samples", "times": [0.0, 0.2, 0.25, 0.9], "values_V": [0.5, -1.0, 2.0, 0.0]}],
    "back": [{"type": "prbs", "amplitude_V": 5.0, "bit_s": 0.05, "start": 0.2, "duration_s": 1.0, "seed": 3},
             {"type": "multisine", "amplitude_V": 6.0, "frequencies_hz": [0.7, 1.9, 3.1], "start": 0.0,
              "duration_s": 1.4, "offset_V": -0.5}],
}
RIG = {"params": "quanser_aero_rig", "rotor": "rig"}


def test_the_packed_programs_give_the_programs_values():
    from controllers.open_loop import pack_program, program_value
    from twin.config.controller_configs import OpenLoopConfig
    from twin.sim.kernels.jit import jitted

    fast = jitted(program_value)
    times = np.linspace(-0.1, 1.6, 1701)
    for program in OpenLoopConfig(**PROGRAMS).programs():
        table = np.array(pack_program(program))
        want = program.sample(times)
        assert np.abs(want).max() > 1.0
        assert np.array_equal([program_value(table, 0, float(t)) for t in times], want)
        assert np.array_equal([fast(table, 0, float(t)) for t in times], want)


def test_open_loop_programs_give_the_same_recording_on_both_backends():
    cc, py, cls = _three_runs(PROGRAMS, disturbances=[])
    assert cc.status == py.status == cls.status == "ok"
    assert np.array_equal(cc.recording.data, py.recording.data)
    assert np.array_equal(cls.recording.data, py.recording.data)
    assert np.abs(py.recording["u_cmd.back"]).max() > 5.0


@pytest.mark.parametrize("law", ["open_loop", "pd"])
def test_rig_mode_gives_the_same_recording_on_both_backends_and_in_a_batch(law):
    from twin.sim.batch import run_batch

    plant = dict(RIG, uncertainty={"percent": 10.0, "parameters": ["Cp", "Jr", "Km", "kT_fwd", "kQ_fwd"]})
    cc, py, cls = _three_runs(PROGRAMS if law == "open_loop" else LAWS[law], plant=plant, disturbances=[])
    assert cc.status == py.status == cls.status == "ok"
    assert np.array_equal(cc.recording.data, py.recording.data)
    assert np.array_equal(cls.recording.data, py.recording.data)
    speed = py.recording["rotor.front_speed"]
    assert np.abs(speed).max() > 10.0  # rad/s: the rotor spins
    batch = run_batch([_scenario(PROGRAMS if law == "open_loop" else LAWS[law], "compiled", plant=plant,
                                 disturbances=[])] * 2, nthread=2)
    for out in batch:
        assert np.array_equal(out.recording.data, py.recording.data)


def test_the_rig_parameters_are_perturbed_and_the_table1_draw_is_unchanged():
    from twin.plant.params import get_params
    from twin.plant.uncertainty import UncertaintyConfig, draw_factors, perturbed_params

    nominal = get_params("quanser_aero_rig")
    params, factors = perturbed_params(nominal, UncertaintyConfig(percent=10.0, parameters=["Jr", "kT_fwd", "Dp"]), 4)
    assert params.Jr != nominal.Jr and params.kT_fwd != nominal.kT_fwd
    assert params.Jr == nominal.Jr * factors["Jr"]
    # a name's factor does not depend on the other names asked for (one draw per position)
    assert draw_factors(UncertaintyConfig(percent=10.0, parameters=["Dp"]), 4)["Dp"] == factors["Dp"]


# ---- the plain Python tick (a first run, before numba's cache holds the compiled one) ----------

@pytest.mark.parametrize("law", ["sta3", "adaptive_sta", "pi_observer_smc"])
def test_the_plain_tick_gives_the_compiled_ticks_recording_on_every_driver(law, monkeypatch):
    sc = _scenario(LAWS[law], "python", plant=FEATURES,
                   reference={"pitch": WAYPOINTS, "yaw": dict(WAYPOINTS, interpolation="pchip")})
    monkeypatch.setenv("AERO2_TWIN_TICK", "compiled")
    compiled = Simulation(sc)
    monkeypatch.setenv("AERO2_TWIN_TICK", "plain")
    plain = Simulation(sc)
    assert (compiled.tick_backend, plain.tick_backend) == ("compiled", "plain")
    want = compiled.run().recording.data.copy()
    assert compiled.run(driver="loop").recording.data.tolist() == want.tolist()
    for driver in ("callback", "loop"):
        assert np.array_equal(plain.run(driver=driver).recording.data, want), driver
    host = Simulation(sc, controller=plain.controller)  # the host's law between the plain begin and end
    assert host.tick_backend == "plain"
    assert np.array_equal(host.run().recording.data, want)

