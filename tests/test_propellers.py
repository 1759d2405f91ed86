"""Propellers: the blades turn by the integral of the rotor speed, a blur disc shows when
fast, in Table-1 mode (a welded propeller body turned) and rig mode (the rotor hinge), and
posing them changes nothing in the physics."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from twin.plant.model import build_model
from twin.plant.params import get_params
from twin.plant.propellers import (BLUR_FULL_RAD_S, SPEED_CURVE_RAD_S, SPEED_CURVE_V, PropellerMotion,
                                   blur_fraction, speed_of_voltage, spin_angles)

T = np.linspace(0.0, 1.0, 101)


def _rot_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_the_speed_follows_the_measured_curve_odd_in_the_voltage():
    np.testing.assert_allclose(speed_of_voltage(np.array(SPEED_CURVE_V)), SPEED_CURVE_RAD_S)
    np.testing.assert_allclose(speed_of_voltage(-np.array(SPEED_CURVE_V)), -np.array(SPEED_CURVE_RAD_S))
    slope = (300.0 - 183.0) / 8.0
    assert speed_of_voltage(np.array([24.0]))[0] == pytest.approx(300.0 + 6.0 * slope)


def test_a_constant_speed_turns_the_rotor_by_speed_times_time():
    np.testing.assert_allclose(spin_angles(T, np.full_like(T, 50.0)), 50.0 * T, atol=1e-12)


def test_blur_is_off_at_rest_and_full_when_fast():
    assert blur_fraction(0.0) == 0.0 and blur_fraction(-2 * BLUR_FULL_RAD_S) == 1.0
    assert 0.0 < blur_fraction(60.0) < 1.0


def test_table1_mode_turns_the_welded_propeller_about_the_rotor_axis():
    model = build_model(get_params("fellag2024"))
    data = mujoco.MjData(model)
    motion = PropellerMotion(model, T, {"front": np.full_like(T, 100.0), "back": np.zeros_like(T)})
    mujoco.mj_kinematics(model, data)
    site_before = data.site("front_rotor").xmat.copy()
    motion.apply(model, data, 0.01)
    mujoco.mj_kinematics(model, data)
    rotor = data.body("front_rotor").xmat.reshape(3, 3)
    np.testing.assert_allclose(data.body("front_prop").xmat.reshape(3, 3), rotor @ _rot_z(1.0), atol=1e-12)
    np.testing.assert_allclose(data.body("back_prop").xmat.reshape(3, 3), data.body("back_rotor").xmat.reshape(3, 3),
                               atol=1e-12)
    np.testing.assert_array_equal(data.site("front_rotor").xmat, site_before)  # the thrust axis stays
    assert model.geom("front_blur").rgba[3] > 0.3 and model.geom("back_blur").rgba[3] == 0.0
    assert model.geom("front_blade_a").rgba[3] < 0.5 and model.geom("back_blade_a").rgba[3] == 1.0


def test_rig_mode_sets_the_rotor_hinge_angle():
    model = build_model(get_params("quanser_aero_rig"), rotor="rig")
    data = mujoco.MjData(model)
    motion = PropellerMotion(model, T, {"front": np.full_like(T, 20.0), "back": np.full_like(T, -10.0)})
    motion.apply(model, data, 0.5)
    assert data.joint("front_spin").qpos[0] == pytest.approx(10.0)
    assert data.joint("back_spin").qpos[0] == pytest.approx(-5.0)
    assert model.geom("front_blur").rgba[3] == 0.0  # 20 rad/s: blades, no disc


def test_posing_the_propellers_changes_nothing_in_the_physics():
    model = build_model(get_params("fellag2024"))
    runs = []
    for turn in (False, True):
        data = mujoco.MjData(model)
        data.qpos[:] = [0.3, -0.2]
        data.ctrl[:] = [12.0, -6.0]
        if turn:
            PropellerMotion(model, T, {"front": np.full_like(T, 250.0), "back": np.full_like(T, 90.0)}).apply(
                model, data, 0.7)
        mujoco.mj_step(model, data, nstep=200)
        runs.append(np.concatenate([data.qpos, data.qvel, data.act]))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_from_a_log_the_table1_speeds_come_from_the_motor_lag_state():
    model = build_model(get_params("fellag2024"))
    columns = {"act.front": np.full_like(T, 10.0), "act.back": np.full_like(T, -5.0)}
    motion = PropellerMotion.from_log(model, T, columns.get)
    assert motion.speed_at("front", 0.5) == pytest.approx(183.0)
    assert motion.speed_at("back", 0.5) == pytest.approx(-102.0)
    assert PropellerMotion.from_log(model, T, {}.get) is None


def test_the_viewer_shows_a_blur_disc_only_while_a_rotor_is_fast(tmp_path):
    import socket

    import viser

    from conftest import small_scenario
    from twin.apps.viewer_scene import Aero2Scene
    from twin.config.scenario import parse_scenario
    from twin.io.replay import load_replay
    from twin.pipeline.run import run_scenario

    run = run_scenario(parse_scenario(small_scenario(duration=1.5)), tmp_path / "run").out_dir
    replay = load_replay(run)
    fast = float(replay.t[np.argmax(np.abs(replay.column("act.front")))])
    assert abs(replay.propellers.speed_at("front", fast)) > BLUR_FULL_RAD_S
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
    try:
        scene = Aero2Scene(server, [replay])
        front = next(h for rotor, _, h in scene.blur.discs if rotor == "front")
        scene.update(0.0)
        assert not front.visible  # at rest: the blades, no disc
        scene.update(fast)
        assert front.visible
        np.testing.assert_allclose(front.position, scene.data.body("front_prop").xpos)
    finally:
        server.stop()
