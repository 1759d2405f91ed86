"""The MJCF model: loads, steps cleanly, matches Table 1 / eqs. (3)-(4), holds the builder's
numbers, and its looks (every geom) have no effect on the physics."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from twin.plant.linearize import linearize
from twin.plant.meshes import GUARD_RING
from twin.plant.mjcf_sync import RIG_SET, RIG_XML, TABLE1_SET, stale_files
from twin.plant.model import MODELS_DIR, ROBOT_XML, SCENE_XML, build_model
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


@pytest.mark.parametrize("path", [ROBOT_XML, SCENE_XML, RIG_XML, MODELS_DIR / "scene_rig.xml"],
                         ids=lambda p: p.name)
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


def test_the_model_files_are_what_the_builder_and_params_write():
    # a change in params.py or in the builder's mapping that is not written back fails here
    assert stale_files() == [], "run: python -m twin.plant.mjcf_sync"


_PHYSICS = ("body_mass", "body_inertia", "body_ipos", "body_iquat", "body_pos", "body_quat", "jnt_type",
            "jnt_axis", "jnt_stiffness", "jnt_range", "dof_damping", "dof_frictionloss", "dof_armature",
            "actuator_trntype", "actuator_trnid", "actuator_dyntype", "actuator_dynprm", "actuator_gaintype",
            "actuator_gainprm", "actuator_biastype", "actuator_biasprm", "actuator_gear", "actuator_ctrlrange")


@pytest.mark.parametrize("path, set_name, rotor", [(ROBOT_XML, TABLE1_SET, "table1"), (RIG_XML, RIG_SET, "rig")],
                         ids=["aero2.xml", "aero2_rig.xml"])
def test_each_robot_file_compiles_to_the_builders_physics_bit_for_bit(path, set_name, rotor):
    from_file = mujoco.MjModel.from_xml_path(str(path))
    built = build_model(get_params(set_name), rotor=rotor, scene=False)
    for field in _PHYSICS:
        np.testing.assert_array_equal(getattr(from_file, field), getattr(built, field), err_msg=field)


def _without_geoms(spec: mujoco.MjSpec) -> None:
    for geom in list(spec.geoms):
        spec.delete(geom)


@pytest.mark.parametrize("rotor, set_name", [("table1", TABLE1_SET), ("rig", RIG_SET)])
def test_the_visual_geoms_change_nothing_in_the_physics(rotor, set_name):
    params = get_params(set_name)
    full = build_model(params, rotor=rotor)
    bare = build_model(params, rotor=rotor, modifiers=(_without_geoms,))
    assert bare.ngeom == 0 and full.ngeom > 20
    assert np.all(full.geom_contype == 0) and np.all(full.geom_conaffinity == 0)
    runs = []
    for model in (full, bare):
        data = mujoco.MjData(model)
        rng = np.random.default_rng(3)
        for _ in range(500):
            data.ctrl[:2] = rng.uniform(-24, 24, 2)
            mujoco.mj_step(model, data)
        runs.append(np.concatenate([data.qpos, data.qvel, data.act]))
    np.testing.assert_array_equal(runs[0], runs[1])  # the same trajectory, to the last bit


def test_the_robot_geoms_are_visual_class_in_group_2():
    model = mujoco.MjModel.from_xml_path(str(ROBOT_XML))
    assert set(model.geom_group) == {2}
    assert np.all(model.body_mass[[model.body(b).id for b in ("base", "front_rotor", "front_prop")]] == 0)


def test_the_guard_ring_mesh_is_a_closed_solid_of_the_stated_size():
    # MuJoCo computes a mesh's volume from its faces: a hole or a face turned inside out shows
    spec = mujoco.MjSpec.from_string(
        f'<mujoco><compiler meshdir="{MODELS_DIR / "meshes"}"/><asset><mesh name="r" file="guard_ring.obj" inertia="exact"/>'
        '</asset><worldbody><body><freejoint/><geom type="mesh" mesh="r" density="1000"/></body>'
        '</worldbody></mujoco>')
    model = spec.compile()
    ring = GUARD_RING
    n = ring["segments"]
    polygon = 0.5 * n * np.sin(2 * np.pi / n)  # area of the unit n-gon
    volume = polygon * (ring["outer_radius"] ** 2 - ring["inner_radius"] ** 2) * 2 * ring["half_depth"]
    assert model.body_mass[1] == pytest.approx(1000 * volume, rel=1e-4)  # vertices written to 1 um
