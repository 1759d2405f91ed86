"""Rig physics (plant.rotor: rig): rotor speed states, w|w| thrust and drag, friction, couplings."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from twin.plant import rotor
from twin.plant.model import build_model, roll_inertia
from twin.plant.params import get_params

RIG = get_params("quanser_aero_rig")


def _model(params=RIG, **kw):
    return build_model(params, rotor="rig", scene=False, **kw)


def _run(model, front: float, back: float, seconds: float) -> tuple[mujoco.MjData, np.ndarray]:
    d = mujoco.MjData(model)
    d.ctrl[model.actuator("front_motor").id] = front
    d.ctrl[model.actuator("back_motor").id] = back
    rows = []
    for _ in range(int(round(seconds / model.opt.timestep))):
        mujoco.mj_step(model, d)
        rows.append(d.sensordata.copy())
    return d, np.array(rows)


def _speed(model, rows, which):
    return rows[:, int(model.sensor(rotor.SPEED_SENSORS[which]).adr[0])]


@pytest.mark.parametrize("volts, expected", [(1.0, 12.0), (2.0, 40.0), (5.0, 102.0), (10.0, 183.0)])
def test_steady_rotor_speed_matches_the_measured_speed_voltage_curve(volts, expected):
    """Both rotors: the speeds measured on a real Aero at 1 / 2 / 5 / 10 V (the dead-zone shape)."""
    model = _model()
    _, rows = _run(model, volts, volts, 3.0)
    for which in rotor.ROTORS:
        assert _speed(model, rows, which)[-1] == pytest.approx(expected, rel=0.02)


def test_rotor_sticks_below_its_breakaway_voltage_and_turns_above():
    model = _model()
    breakaway_V = RIG.Cr * RIG.Rm / RIG.Km
    _, rows = _run(model, 0.8 * breakaway_V, 0.8 * breakaway_V, 2.0)
    assert abs(_speed(model, rows, "front")[-1]) < 1.0   # stiction holds it (soft constraint creep only)
    _, rows = _run(model, 1.5 * breakaway_V, 1.5 * breakaway_V, 2.0)
    assert _speed(model, rows, "front")[-1] > 5.0


@pytest.mark.parametrize("volts", [24.0, -24.0])
def test_amplifier_current_limit_caps_the_motor_torque_from_rest(volts):
    """From rest at 24 V the motor would draw 24 / 8.4 = 2.9 A; the amplifier gives 2 A peak."""
    model = _model()
    d = mujoco.MjData(model)
    d.ctrl[model.actuator("front_motor").id] = volts
    mujoco.mj_forward(model, d)
    assert d.actuator_force[model.actuator("front_motor").id] == pytest.approx(math.copysign(RIG.Km * RIG.I_max, volts))
    unlimited = _model(RIG.replace(I_max=0.0))
    d = mujoco.MjData(unlimited)
    d.ctrl[unlimited.actuator("front_motor").id] = volts
    mujoco.mj_forward(unlimited, d)
    assert d.actuator_force[unlimited.actuator("front_motor").id] == pytest.approx(RIG.Km * volts / RIG.Rm)


def test_compiled_rotor_law_equals_the_python_reference_for_every_actuator():
    model = _model(RIG.replace(kT_rev=0.5 * RIG.kT_fwd, Cr_slide=0.5 * RIG.Cr))
    d = mujoco.MjData(model)
    spin = rotor.rotor_dofs(model)
    for front, back, w_front, w_back in ((-20.0, 7.0, 50.0, -30.0), (24.0, -24.0, -300.0, 10.0), (0.3, 0.0, 0.0, 2.0)):
        d.ctrl[model.actuator("front_motor").id], d.ctrl[model.actuator("back_motor").id] = front, back
        d.qvel[spin[0]], d.qvel[spin[1]] = w_front, w_back
        mujoco.mj_forward(model, d)
        for i in range(model.nu):
            if model.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_USER:
                assert d.actuator_force[i] == pytest.approx(rotor.aero_bias(model, d, i), rel=1e-12, abs=1e-15)


def test_rotor_speed_time_constant_is_the_measured_0_154_s_at_10_volts():
    model = _model()
    _, rows = _run(model, 10.0, 0.0, 2.0)
    w = _speed(model, rows, "front")
    t63 = (np.argmax(w >= 0.632 * w[-1]) + 1) * model.opt.timestep
    assert t63 == pytest.approx(0.154, rel=0.15)


def test_voltage_signs_match_the_real_rig():
    """+front volts raise pitch and turn yaw negative; +back volts raise pitch and turn yaw positive."""
    model = _model()
    d, _ = _run(model, 10.0, 0.0, 3.0)
    assert d.qpos[model.joint("pitch").qposadr[0]] > 0.05 and d.qpos[model.joint("yaw").qposadr[0]] < -0.05
    d, _ = _run(model, 0.0, 10.0, 3.0)
    assert d.qpos[model.joint("pitch").qposadr[0]] > 0.02 and d.qpos[model.joint("yaw").qposadr[0]] > 0.05


def test_thrust_and_drag_go_as_speed_squared_with_separate_reverse_coefficients():
    params = RIG.replace(kT_rev=0.5 * RIG.kT_fwd, kQ_rev=0.25 * RIG.kQ_fwd)
    model = _model(params)
    d = mujoco.MjData(model)
    dof = int(model.joint(rotor.SPIN_JOINTS["front"]).dofadr[0])
    thrust, drag = model.actuator("front_thrust").id, model.actuator("front_drag").id
    for w in (100.0, 200.0, -100.0, -200.0):
        d.qvel[dof] = w
        mujoco.mj_forward(model, d)
        kt, kq = (params.kT_fwd, params.kQ_fwd) if w > 0 else (params.kT_rev, params.kQ_rev)
        assert d.actuator_force[thrust] == pytest.approx(kt * w * abs(w), rel=1e-12)
        assert d.actuator_force[drag] == pytest.approx(kq * w * abs(w), rel=1e-12)


def test_compiled_rotor_callback_gives_the_same_trajectory_as_the_python_reference():
    model = _model()
    runs = []
    for callback in (rotor.compiled_bias().ctypes, rotor.aero_bias):
        mujoco.set_mjcb_act_bias(callback)
        try:
            d, rows = _run(model, 12.0, -8.0, 1.0)
        finally:
            mujoco.set_mjcb_act_bias(None)
            rotor.install()
        runs.append(rows)
    np.testing.assert_array_equal(runs[0], runs[1])


def test_spin_up_reaction_torque_kicks_pitch_before_the_thrust_builds():
    """The back rotor's motor torque reacts on the arm about the pitch axis (Jr w' = tau)."""
    model = _model()
    d = mujoco.MjData(model)
    d.ctrl[model.actuator("back_motor").id] = 10.0
    mujoco.mj_forward(model, d)  # at rest: no thrust, no drag yet; only the reaction
    pitch = int(model.joint("pitch").dofadr[0])
    tau_motor = RIG.Km / RIG.Rm * 10.0 - RIG.Cr
    assert d.qacc[pitch] > 0
    assert d.qacc[pitch] * RIG.Jp == pytest.approx(tau_motor, rel=0.1)


def test_gyroscopic_yaw_torque_of_the_spinning_front_rotor_comes_from_the_engine():
    model = _model(RIG.replace(Cp=0.0, Cy=0.0, Cr=0.0))
    d = mujoco.MjData(model)
    theta, thetad, w = 0.5, 1.0, 200.0
    d.qpos[model.joint("pitch").qposadr[0]] = theta
    d.qvel[model.joint("pitch").dofadr[0]] = thetad
    spin = int(model.joint(rotor.SPIN_JOINTS["front"]).dofadr[0])
    yaw = int(model.joint("yaw").dofadr[0])
    biases = []
    for speed in (w, 0.0):
        d.qvel[spin] = speed
        mujoco.mj_forward(model, d)
        biases.append(d.qfrc_bias[yaw])
    gyro = biases[0] - biases[1]
    assert abs(gyro) == pytest.approx(RIG.Jr * w * thetad * math.sin(theta), rel=0.02)


def test_coulomb_friction_stops_yaw_dead_where_viscous_damping_alone_does_not():
    rates = []
    for cy in (RIG.Cy, 0.0):
        model = _model(RIG.replace(Cy=cy))
        d = mujoco.MjData(model)
        d.qvel[model.joint("yaw").dofadr[0]] = 1.0
        mujoco.mj_step(model, d, nstep=8000)
        rates.append(abs(d.qvel[model.joint("yaw").dofadr[0]]))
    assert rates[0] < 1e-3 < rates[1]


def test_pitch_range_holds_the_arm_where_the_set_gives_one():
    model = _model(RIG.replace(pitch_limit=0.3))
    d, _ = _run(model, 18.0, 0.0, 4.0)
    assert model.jnt_limited[model.joint("pitch").id]
    assert d.qpos[model.joint("pitch").qposadr[0]] < 0.3 + 0.02
    assert not _model().jnt_limited[_model().joint("pitch").id]


def test_totals_about_pitch_and_yaw_stay_jp_and_jy_with_the_rotor_bodies():
    model = _model()
    d = mujoco.MjData(model)
    mujoco.mj_forward(model, d)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, d, M)
    assert M[model.joint("pitch").dofadr[0], model.joint("pitch").dofadr[0]] == pytest.approx(RIG.Jp, rel=1e-9)
    assert M[model.joint("yaw").dofadr[0], model.joint("yaw").dofadr[0]] == pytest.approx(RIG.Jy, rel=1e-9)


def test_yaw_inertia_falls_towards_the_roll_inertia_with_pitch():
    model = _model()
    d = mujoco.MjData(model)
    yaw = model.joint("yaw").dofadr[0]
    d.qpos[model.joint("pitch").qposadr[0]] = math.pi / 2
    mujoco.mj_forward(model, d)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, d, M)
    assert roll_inertia(RIG) < 0.2 * RIG.Jy
    assert M[yaw, yaw] == pytest.approx(roll_inertia(RIG) + 1e-6, rel=0.05)  # arm on end: roll + yoke


def test_table1_builds_ignore_the_rig_fields():
    a = build_model(RIG, scene=False)
    b = build_model(RIG.replace(Cp=0.01, Cy=0.02, Jr=1e-4, kT_fwd=1e-5, pitch_limit=0.2), scene=False)
    assert a.nq == 2 and a.nu == 2
    for field in ("body_inertia", "body_mass", "dof_frictionloss", "actuator_gear", "jnt_range"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))


def test_rotor_forces_follow_the_integrator_stages():
    """The w|w| forces are evaluated at every stage (user bias), so RK4 and Euler agree to
    their integration error rather than to a stale-force error."""
    runs = []
    for integrator in ("Euler", "RK4"):
        model = _model(integrator=integrator)
        _, rows = _run(model, 10.0, 6.0, 3.0)
        runs.append(rows)
    pitch = int(_model().sensor("pitch_angle").adr[0])
    assert np.abs(runs[0][:, pitch] - runs[1][:, pitch]).max() < 1e-3
    assert np.abs(runs[0][:, pitch]).max() > 0.05


def test_parameter_files_round_trip_and_bad_ones_are_one_line(tmp_path):
    from twin.core.errors import ScenarioError
    from twin.config.scenario import parse_scenario
    from twin.plant.params import load_params_file, params_to_yaml

    path = tmp_path / "p.yaml"
    path.write_text(params_to_yaml(RIG.replace(Ksp=0.05), rotor="rig", name="mine"))
    assert load_params_file(path) == (RIG.replace(Ksp=0.05), "rig")
    raw = {"name": "x", "duration": 10.0, "plant": {"params": str(path)}, "metrics": {"settle_window": 0.0},
           "controller": {"type": "open_loop"}}
    assert parse_scenario(raw).plant.resolved_rotor() == "rig"  # the file's rotor model
    for text, expected in (("params: {Ksp: high}", "params.Ksp: expected a number"),
                           ("params: {Kspp: 1.0}", "params.Kspp: expected a parameter name"),
                           ("rotor: fast\nparams: {}", "rotor: expected table1 or rig"),
                           ("[1, 2]", "expected a mapping with a 'params' mapping")):
        path.write_text(text)
        with pytest.raises(ScenarioError, match=expected):
            parse_scenario({**raw, "plant": {"params": str(path)}})
    with pytest.raises(ScenarioError, match="plant.motor_lag: rig mode has no lag filter"):
        parse_scenario({**raw, "plant": {"params": "quanser_aero_rig", "motor_lag": 0.1}})


def test_rig_models_skip_collision_detection_with_the_same_trajectory():
    """No geom pair of the twin can touch, so rig models skip collision detection (the
    replay's speed); with it on, every sensor of every step is the same."""
    fast = _model()
    assert fast.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    slow = _model()
    slow.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    a, b = _run(fast, 10.0, -6.0, 1.0)[1], _run(slow, 10.0, -6.0, 1.0)[1]
    assert np.abs(a).max() > 1.0
    assert np.array_equal(a, b)


def test_a_geom_that_can_touch_keeps_collision_detection():
    def touching(spec):
        body = spec.worldbody.add_body(name="block", pos=[0, 0, -5])
        body.add_geom(name="block", size=[0.1, 0.1, 0.1], type=mujoco.mjtGeom.mjGEOM_BOX, contype=1, conaffinity=1)
        other = spec.worldbody.add_body(name="block2", pos=[0, 0, -5.1])
        other.add_geom(name="block2", size=[0.1, 0.1, 0.1], type=mujoco.mjtGeom.mjGEOM_BOX, contype=1, conaffinity=1)

    assert not _model(modifiers=(touching,)).opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
