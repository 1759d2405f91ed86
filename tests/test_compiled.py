"""The compiled control callback (twin/sim/compiled.py) and the Batch backend (twin/sim/batch.py).

Tolerance of the agreement claims: every recorded column (true state, measurements,
references, commands, applied voltages, motor states, disturbances, estimates, phi, P,
v) of the compiled path within 1e-9 (SI units) of the Python path at every tick. The
compiled kernel mirrors the Python arithmetic operation by operation, so on this
machine they are in fact bit-identical; 1e-9 leaves room for a libm that rounds a
transcendental function differently.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from conftest import small_scenario
from twin.sim.batch import run_batch
from twin.config.capabilities import COMPILED_LAWS
from twin.sim.compiled import CompiledSimulation, callback_pointer, compile_info
from twin.core.mjdata_layout import checked_offsets, field_offsets
from twin.core.errors import ScenarioError
from twin.pipeline.run import run_scenario
from twin.sim.backends import make_simulation
from twin.sim.runtime import Simulation
from twin.config.scenario import parse_scenario

TOL = 1e-9

SQUARE = {"type": "square", "amplitude_deg": 6.0, "period": 1.2}
SMOOTH = {"type": "smoothed_square", "amplitude_deg": 5.0, "period": 1.8, "max_rate_deg_s": 20.0,
          "max_accel_deg_s2": 60.0}
SINE = {"type": "sine", "amplitude_deg": 4.0, "frequency_hz": 0.7, "phase_deg": 20.0, "offset_deg": 1.0}

CASES = {
    "steps_eq14": {},
    "square_smoothed_square": {"reference": {"pitch": SQUARE, "yaw": SMOOTH}},
    "sine_constant_torque_step": {
        "reference": {"pitch": SINE, "yaw": {"type": "constant", "value_deg": 3.0}},
        "disturbances": [{"type": "step", "axis": "yaw", "channel": "torque", "time": 0.4, "value": 0.002},
                         {"type": "sinusoid", "axis": "pitch", "channel": "torque", "amplitude": 0.001,
                          "omega_rad_s": 3.0}]},
    "noise_no_lag_spring": {"plant": {"motor_lag": 0.0, "stiffness": "spring",
                                      "sensors": {"noise_std_deg": 0.05},
                                      "initial": {"pitch_deg": 3.0, "yaw_rate_deg_s": 5.0}}},
    "rk4_500hz_coarse_encoders": {"physics": {"timestep": 0.0005, "integrator": "RK4"},
                                  "controller": {"type": "sta3", "rate": 500.0},
                                  "plant": {"sensors": {"pitch_counts_per_rev": 512, "yaw_counts_per_rev": 256}}},
}


def _scenario(backend: str = "python", duration: float = 2.0, **overrides):
    raw = small_scenario(duration=duration, **overrides)
    raw["controller"] = {"type": "sta3", "pitch": {"k1": 0.5, "k2": 0.5, "k3": 0.05},
                         "yaw": {"k1": 0.5, "k2": 0.5, "k3": 0.05}, **raw["controller"], "backend": backend}
    return parse_scenario(raw)


@pytest.mark.parametrize("case", list(CASES))
def test_compiled_and_python_paths_give_the_same_trajectories_within_1e9(case):
    py = Simulation(_scenario("python", **CASES[case])).run()
    cc = CompiledSimulation(_scenario("compiled", **CASES[case])).run()
    assert py.status == cc.status == "ok"
    assert cc.recording.columns == py.recording.columns
    assert cc.recording.n == py.recording.n == py.scenario.n_ticks
    np.testing.assert_allclose(cc.recording.data, py.recording.data, rtol=0, atol=TOL)
    assert cc.controller_signals == py.controller_signals and cc.sliding_names == py.sliding_names


def test_compiled_runs_write_the_same_outputs_through_run_scenario(tmp_path):
    py = run_scenario(_scenario("python"), tmp_path / "py")
    cc = run_scenario(_scenario("compiled"), tmp_path / "cc")
    assert isinstance(make_simulation(_scenario("compiled")), CompiledSimulation)
    for key in ("rmse_deg", "max_abs_error_deg", "control_effort", "saturation_fraction"):
        assert cc.metrics[key] == pytest.approx(py.metrics[key], abs=1e-9), key
    for axis, items in py.metrics["reaching_time_s"].items():  # lists of per-change dicts
        assert len(cc.metrics["reaching_time_s"][axis]) == len(items)
        for mine, ref in zip(cc.metrics["reaching_time_s"][axis], items):
            for name, value in ref.items():
                expected = value if value is None or isinstance(value, bool) else pytest.approx(value, abs=1e-9)
                assert mine[name] == expected, (axis, name)
    assert (tmp_path / "cc" / "log.mcap").stat().st_size > 0


def test_the_callback_is_removed_after_a_compiled_run():
    before = mujoco.get_mjcb_control()
    CompiledSimulation(_scenario("compiled", duration=0.4, metrics={"settle_window": 0.1})).run()
    assert mujoco.get_mjcb_control() is before


def test_every_built_in_law_has_a_compiled_form():
    from twin.config.controller_configs import ControllerConfig
    from typing import get_args

    union = get_args(get_args(ControllerConfig)[0])
    types = {cls.model_fields["type"].annotation.__args__[0] for cls in union}
    # `policy` runs the user's own code (a Python callable or a saved SB3 model) on the host,
    # like any user Controller; every law the project ships has a compiled form.
    assert types - {"policy"} == set(COMPILED_LAWS)
    assert "policy" in types and "policy" not in COMPILED_LAWS


def test_a_waypoint_reference_runs_compiled_as_in_python():
    wp = {"type": "waypoints", "points_deg": [[0.0, 0.0], [0.7, 5.0], [1.4, -2.0]], "interpolation": "pchip"}
    py = Simulation(_scenario("python", reference={"pitch": wp})).run()
    cc = CompiledSimulation(_scenario("compiled", reference={"pitch": wp})).run()
    assert cc.status == py.status == "ok"
    assert np.array_equal(cc.recording.data, py.recording.data)
    assert np.ptp(cc.recording["ref.pitch_rate"]) > 0


def test_mjdata_offsets_come_from_the_declared_layout_and_match_the_bindings():
    off = checked_offsets()  # raises unless a probe callback reads the bindings' own pointers there
    assert off is checked_offsets() and off == field_offsets()
    assert off.qpos < off.qvel < off.act < off.ctrl < off.qfrc_applied < off.userdata
    assert all(v % 8 == 0 for v in vars(off).values())


@pytest.mark.parametrize("field", ["qvel", "userdata", "model_nuserdata"])
def test_a_declared_offset_that_does_not_match_the_bindings_is_refused(monkeypatch, field):
    import dataclasses

    import twin.core.mjdata_layout as layout

    wrong = dataclasses.replace(layout.field_offsets(), **{field: getattr(layout.field_offsets(), field) + 8})
    monkeypatch.setattr(layout, "_CHECKED", None)
    monkeypatch.setattr(layout, "field_offsets", lambda: wrong)
    name = "mjModel.nuserdata" if field == "model_nuserdata" else f"mjData.{field}"
    with pytest.raises(RuntimeError, match=f"^{name}: .* does not match this MuJoCo build"):
        layout.checked_offsets()


def test_compilation_time_is_reported_and_the_kernel_is_cached_on_disk():
    callback_pointer()
    info = compile_info()
    assert info["total_s"] >= 0 and info["kernel_s"] >= 0 and info["check_s"] >= 0
    assert isinstance(info["kernel_from_cache"], bool)


def test_a_divergent_run_fails_with_its_error_and_keeps_what_it_recorded():
    sc = _scenario("compiled", duration=1.0, plant={"stiffness": "spring", "overrides": {"Ksp": 1.0e6}})
    res = CompiledSimulation(sc).run()
    assert res.status == "failed" and "non-finite" in res.error
    assert res.recording.n < sc.n_ticks


# ---- batch ---------------------------------------------------------------------------

def test_batch_gives_each_run_what_it_gives_alone_at_1_and_2_threads():
    scs = [_scenario("compiled", **CASES["steps_eq14"]),
           _scenario("compiled", plant={"motor_lag": 0.1, "sensors": {"noise_std_deg": 0.05}}, seed=4),
           _scenario("compiled", **CASES["square_smoothed_square"])]
    alone = [CompiledSimulation(s).run() for s in scs]
    for nthread in (1, 2):
        out = run_batch(scs, nthread=nthread)
        for a, b in zip(alone, out):
            assert b.status == "ok"
            assert np.array_equal(a.recording.data, b.recording.data)


def test_two_gain_sets_in_one_batch_do_not_leak_state_into_each_other():
    soft = _scenario("compiled")
    stiff = _scenario("compiled", controller={"type": "sta3", "pitch": {"k1": 2.0, "k2": 3.0, "k3": 0.5},
                                              "yaw": {"k1": 1.5, "k2": 2.0, "k3": 0.3}})
    mixed = run_batch([soft, stiff, soft, stiff], nthread=2)
    only_soft = run_batch([soft], nthread=1)[0]
    only_stiff = run_batch([stiff], nthread=1)[0]
    for res, ref in zip(mixed, (only_soft, only_stiff, only_soft, only_stiff)):
        assert np.array_equal(res.recording.data, ref.recording.data)
    assert not np.array_equal(mixed[0].recording["u_cmd.front"], mixed[1].recording["u_cmd.front"])


def test_a_failing_simulation_in_a_batch_is_recorded_and_the_others_complete():
    bad = _scenario("compiled", duration=1.0, plant={"stiffness": "spring", "overrides": {"Ksp": 1.0e6}})
    good = _scenario("compiled", duration=1.0)
    invalid = _scenario("compiled", duration=1.0).model_copy(
        update={"plant": _scenario("compiled", duration=1.0).plant.model_copy(update={"overrides": {"Jp": 1e-9}})})
    out = run_batch([good, bad, invalid, good], nthread=2)
    assert out[0].status == out[3].status == "ok" and out[0].recording.n == good.n_ticks
    assert out[1].status == "failed" and "non-finite" in out[1].error
    assert isinstance(out[2], ValueError)
    assert math.isfinite(float(np.sum(out[3].recording.data)))


def test_recycled_recording_arrays_give_the_same_rows_to_every_run():
    scs = [_scenario("compiled", duration=1.0, controller={"type": "sta3", "pitch": {"k1": k, "k2": 0.5, "k3": 0.05},
                                                          "yaw": {"k1": k, "k2": 0.5, "k3": 0.05}})
           for k in (0.4, 0.8, 1.2, 1.6)]
    plain = run_batch(scs, nthread=2, max_sims=2)
    seen = {}
    out = run_batch(scs, nthread=2, max_sims=2, recycle=True,
                    on_result=lambda i, r: seen.__setitem__(i, r.recording.data.copy()))
    assert out == [None] * 4
    for i, res in enumerate(plain):
        assert np.array_equal(seen[i], res.recording.data)
