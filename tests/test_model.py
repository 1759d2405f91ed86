"""The MJCF model: loads, steps cleanly, and matches Table 1 / eqs. (3)-(4)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from twin.plant.linearize import linearize
from twin.plant.model import ROBOT_XML, SCENE_XML, build_model
from twin.plant.naming import joint_indices
from twin.plant.params import PARAMETER_SETS, get_params


def _step_randomly(model: mujoco.MjModel, seconds: float = 2.0) -> mujoco.MjData:
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    lo, hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    for _ in range(int(seconds / model.opt.timestep)):
        data.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(model, data)
    return data


@pytest.mark.parametrize("path", [ROBOT_XML, SCENE_XML], ids=lambda p: p.name)
def test_every_xml_loads_and_steps_under_random_controls_without_warnings(path):
    model = mujoco.MjModel.from_xml_path(str(path))
    data = _step_randomly(model)
    assert all(w.number == 0 for w in data.warning), [w.number for w in data.warning]
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))


@pytest.mark.parametrize("mode", ["gravity", "spring"])
@pytest.mark.parametrize("integrator", ["Euler", "RK4", "implicitfast"])
def test_built_models_step_without_warnings(mode, integrator):
    model = build_model(get_params("fellag2024"), stiffness_mode=mode, integrator=integrator)
    data = _step_randomly(model, 1.0)
    assert all(w.number == 0 for w in data.warning)


@pytest.mark.parametrize("name", sorted(PARAMETER_SETS))
@pytest.mark.parametrize("mode", ["gravity", "spring"])
def test_inertia_about_each_joint_axis_equals_jp_and_jy(name, mode):
    params = get_params(name)
    model = build_model(params, stiffness_mode=mode)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    idx = joint_indices(model)
    assert M[idx.pitch_dof, idx.pitch_dof] == pytest.approx(params.Jp, rel=1e-12)
    assert M[idx.yaw_dof, idx.yaw_dof] == pytest.approx(params.Jy, rel=1e-12)
    assert M[idx.pitch_dof, idx.yaw_dof] == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize("name", sorted(PARAMETER_SETS))
@pytest.mark.parametrize("mode", ["gravity", "spring"])
def test_linearization_of_the_mujoco_model_agrees_with_eqs_3_4(name, mode):
    lin = linearize(get_params(name), stiffness_mode=mode)
    assert lin.max_rel_diff < 1e-4
    # and the check can fail: a wrong stiffness is seen
    wrong = linearize(get_params(name).replace(Ksp=get_params(name).Ksp * 1.01), stiffness_mode=mode)
    assert np.abs(wrong.A_mujoco[2, 0] - lin.A_analytic[2, 0]) > 1e-3 * abs(lin.A_analytic[2, 0])


def test_gravity_mode_puts_the_centre_of_mass_below_the_pivot_with_mgl_equal_ksp():
    params = get_params("fellag2024")
    model = build_model(params, stiffness_mode="gravity")
    arm = model.body("arm")
    l = -arm.ipos[2]
    assert arm.mass[0] * 9.81 * l == pytest.approx(params.Ksp, rel=1e-12)
    assert model.jnt_stiffness[model.joint("pitch").id] == 0.0
    spring = build_model(params, stiffness_mode="spring")
    assert spring.jnt_stiffness[spring.joint("pitch").id] == pytest.approx(params.Ksp)
    assert spring.body("arm").ipos[2] == 0.0


def test_motor_lag_is_first_order_with_time_constant_tau_m():
    params = get_params("fellag2024")
    model = build_model(params)
    data = mujoco.MjData(model)
    idx = joint_indices(model)
    data.ctrl[idx.front_ctrl] = 10.0
    steps = int(round(params.tau_m / model.opt.timestep))
    mujoco.mj_step(model, data, nstep=steps)
    # after one time constant a first-order lag reaches 1 - 1/e of the step
    assert data.act[idx.front_act] == pytest.approx(10.0 * (1 - np.exp(-1.0)), rel=1e-3)


def test_voltage_range_is_plus_minus_24_volts():
    model = build_model(get_params("fellag2024"))
    np.testing.assert_array_equal(model.actuator_ctrlrange, [[-24, 24], [-24, 24]])
