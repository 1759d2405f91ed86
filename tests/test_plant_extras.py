"""Plant extras: the dangling dummy mass, seeded parameter uncertainty, the actuator stage and rate noise."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from twin.io import log as twin_log
from twin.plant.actuator import ActuatorConfig, ActuatorStage, NotchConfig, SecondOrderConfig
from twin.plant.dummy_mass import DEFAULT_MASS, QUAT_COLUMNS, DummyMassConfig, dummy_mass_modifier
from twin.core.errors import ScenarioError
from twin.plant.model import build_model
from twin.plant.params import get_params
from twin.sim.recording import Recording
from twin.io.replay import load_replay
from twin.pipeline.run import run_scenario
from twin.sim.runtime import Simulation
from twin.config.scenario import parse_scenario
from twin.plant.uncertainty import UncertaintyConfig, draw_factors

from conftest import small_scenario

R2D = 180.0 / math.pi


def test_dummy_mass_default_is_seed001s_mass_ratio_on_the_aero2_body():
    assert DEFAULT_MASS == pytest.approx(0.010 / 0.120 * 1.07)


def test_the_dummy_mass_adds_its_mass_on_a_ball_joint_and_is_visible():
    params = get_params("fellag2024")
    bare = build_model(params)
    cfg = DummyMassConfig(mass=0.05)
    model = build_model(params, modifiers=[dummy_mass_modifier(cfg)])
    assert model.body_mass.sum() == pytest.approx(bare.body_mass.sum() + 0.05)
    assert model.jnt_type[model.joint("dummy_mass_swing").id] == mujoco.mjtJoint.mjJNT_BALL
    assert model.body("dummy_mass").parentid[0] == model.body("arm").id
    geoms = [model.geom(n) for n in ("dummy_mass_rod", "dummy_mass_ball")]
    assert all(g.group[0] == 2 and g.contype[0] == 0 for g in geoms)


def test_the_dummy_mass_swings_under_a_pitch_step_and_is_logged(tmp_path):
    plant = {"dummy_mass": {"initial_swing_deg": 0.0, "random_azimuth": False}}
    raw = small_scenario(duration=3.0, plant=plant)
    out = run_scenario(parse_scenario(raw), tmp_path)
    rec = out.result.recording
    assert out.result.status == "ok"
    swing = rec["dummy.swing"] * R2D
    assert swing[0] == pytest.approx(0.0, abs=1e-9)
    # the pitch step sets it swinging; hung 1 cm below the pivot (the default) the arm's slow
    # step (~0.4 rad/s^2) moves the attach point only millimetres, so the swing is small
    assert swing.max() > 0.005
    # baselines: without the pitch step (the yaw step and the voltage disturbances kept) it
    # swings less; with neither steps nor disturbances the arm stays put and it does not swing
    def max_swing(**overrides) -> float:
        raw = small_scenario(duration=3.0, plant=plant, **overrides)
        return float((run_scenario(parse_scenario(raw)).result.recording["dummy.swing"] * R2D).max())

    hold = {"type": "constant", "value_deg": 0.0}
    assert max_swing(reference={"pitch": hold, "yaw": raw["reference"]["yaw"]}) < 0.9 * swing.max()
    assert max_swing(reference={"pitch": hold, "yaw": hold}, disturbances=[]) < 1e-6
    data = twin_log.read(tmp_path / "log.mcap")
    np.testing.assert_array_equal(data["dummy.swing"], rec["dummy.swing"][::10])
    assert np.all(np.isfinite(data["dummy.x"]))


def test_the_replay_swings_the_dummy_mass_as_logged(tmp_path):
    raw = small_scenario(duration=2.0, plant={"dummy_mass": {"initial_swing_deg": 30.0, "random_azimuth": False}})
    run_scenario(parse_scenario(raw), tmp_path)
    replay = load_replay(tmp_path)
    data = mujoco.MjData(replay.model)
    site = replay.model.site("dummy_mass").id
    logged = np.column_stack([replay.log[c] for c in ("dummy.x", "dummy.y", "dummy.z")])
    for k in (0, 37, 100, len(replay.t) - 1):  # at the logged ticks: the logged position
        replay.pose(data, float(replay.t[k]))
        np.testing.assert_allclose(data.site_xpos[site], logged[k], atol=1e-9)
    assert abs(logged[0, 0] - 0.06) < 1e-3  # 30 deg towards +x: 12 cm x sin 30 deg (not hanging straight)
    for t in (0.255, 1.3725):  # between ticks: within the interpolation error
        replay.pose(data, t)
        expected = [replay.value_at(c, t) for c in ("dummy.x", "dummy.y", "dummy.z")]
        np.testing.assert_allclose(data.site_xpos[site], expected, atol=2e-4)
        assert np.linalg.norm(data.qpos[replay.model.joint("dummy_mass_swing").qposadr[0]:][:4]) \
            == pytest.approx(1.0)


def test_a_log_without_the_ball_joint_columns_still_replays_with_the_mass_at_rest(tmp_path):
    raw = small_scenario(duration=1.0, plant={"dummy_mass": {"initial_swing_deg": 30.0, "random_azimuth": False}})
    run_scenario(parse_scenario(raw), tmp_path)
    log = twin_log.read(tmp_path / "log.mcap")
    rec = log.recording
    keep = [c for c in rec.columns if c not in QUAT_COLUMNS]
    old = Recording.from_arrays(keep, np.column_stack([rec[c] for c in keep]))
    twin_log.write_log(tmp_path / "old.mcap", old, every=1, scenario_yaml=log.scenario_yaml)
    replay = load_replay(tmp_path / "old.mcap")
    assert replay.ball_quat_at(0.5) is None
    data = mujoco.MjData(replay.model)
    replay.pose(data, 0.5)  # as before the columns: the joint at its rest pose, hanging straight
    assert replay.angles_at(0.5)[0] == data.qpos[replay.idx.pitch_qpos]
    adr = replay.model.joint("dummy_mass_swing").qposadr[0]
    np.testing.assert_array_equal(data.qpos[adr:adr + 4], [1.0, 0.0, 0.0, 0.0])


def test_initial_swing_is_set_and_its_azimuth_is_drawn_from_the_seed():
    def sim(seed):
        raw = small_scenario(seed=seed, plant={"dummy_mass": {"initial_swing_deg": 8.0}})
        s = Simulation(parse_scenario(raw))
        mujoco.mj_kinematics(s.model, s.data)
        return s, s.dummy_mass.sample(s.data)

    (s1, a), (_s2, b), (s3, _c) = sim(1), sim(1), sim(2)
    assert a[3] * R2D == pytest.approx(8.0)
    assert a == b and s1.dummy_mass.azimuth != s3.dummy_mass.azimuth


def test_uncertainty_draws_are_reproducible_from_the_seed_and_stay_within_the_bound():
    cfg = UncertaintyConfig(percent=20.0)
    assert draw_factors(cfg, 3) == draw_factors(cfg, 3)
    assert draw_factors(cfg, 3) != draw_factors(cfg, 4)
    all_f = np.array([list(draw_factors(cfg, s).values()) for s in range(200)])
    assert all_f.min() >= 0.8 and all_f.max() <= 1.2
    assert all_f.min() < 0.82 and all_f.max() > 1.18     # the whole band is used
    assert set(draw_factors(cfg, 0)) == set(cfg.parameters)


def test_the_plant_is_perturbed_and_the_controller_keeps_the_nominal_model():
    raw = small_scenario(seed=5, plant={"uncertainty": {"percent": 20.0, "parameters": ["Dp", "Kpp"]}})
    sim = Simulation(parse_scenario(raw))
    nominal = get_params("fellag2024")
    f = sim.uncertainty_factors
    assert sim.model.dof_damping[sim.idx.pitch_dof] == pytest.approx(nominal.Dp * f["Dp"])
    assert sim.model.actuator("front_motor").gear[2] == pytest.approx(nominal.Kpp * f["Kpp"])
    assert sim.params == nominal
    np.testing.assert_allclose(sim.controller.observer.L, Simulation(parse_scenario(small_scenario())).controller.observer.L)


def test_actuator_stage_delay_second_order_and_notch():
    T = 0.001
    stage = ActuatorStage(ActuatorConfig(delay=0.028), T, 24.0)
    out = [stage.step(1.0, -1.0)[0] for _ in range(40)]
    assert out[27] == 0.0 and out[28] == 1.0                     # 28 ticks late
    so = ActuatorStage(ActuatorConfig(second_order=SecondOrderConfig(omega_n=50.54, zeta=0.5)), T, 24.0)
    y = np.array([so.step(1.0, 1.0)[0] for _ in range(1000)])
    assert y[-1] == pytest.approx(1.0, abs=1e-3)                 # unit DC gain
    assert y.max() == pytest.approx(1 + math.exp(-math.pi * 0.5 / math.sqrt(0.75)), abs=0.01)  # 16 % overshoot
    notch = ActuatorStage(ActuatorConfig(notch=NotchConfig(frequency_hz=12.5, q=1.0)), T, 24.0)
    t = np.arange(4000) * T
    yn = np.array([notch.step(math.sin(2 * math.pi * 12.5 * tk), 0.0)[0] for tk in t])
    assert np.abs(yn[2000:]).max() < 0.02                        # the notch frequency is removed
    dc = ActuatorStage(ActuatorConfig(notch=NotchConfig(frequency_hz=12.5)), T, 24.0)
    assert [dc.step(2.0, 0.0)[0] for _ in range(3000)][-1] == pytest.approx(2.0, abs=1e-6)


def test_the_actuator_stage_acts_between_the_amplifier_and_the_motors():
    raw = small_scenario(duration=1.0, plant={"actuator": {"delay": 0.01}})
    rec = run_scenario(parse_scenario(raw)).result.recording
    np.testing.assert_array_equal(rec["u_actuator.front"][10:], rec["u_applied.front"][:-10])
    assert np.all(rec["u_actuator.front"][:10] == 0.0)


def test_rate_noise_reaches_the_laws_that_use_measured_rates_reproducibly():
    raw = small_scenario(duration=2.0, controller={"type": "pd"},
                         plant={"sensors": {"rate_noise_std_deg_s": 2.0}})
    r1 = run_scenario(parse_scenario(raw)).result.recording
    r2 = run_scenario(parse_scenario(raw)).result.recording
    noise = (r1["meas.pitch_rate"] - r1["state.pitch_rate"]) * R2D
    assert noise.std() == pytest.approx(2.0, rel=0.1)
    np.testing.assert_array_equal(r1["meas.pitch_rate"], r2["meas.pitch_rate"])


@pytest.mark.parametrize("plant, key", [
    ({"dummy_mass": {"mas": 0.1}}, "plant.dummy_mass.mas"),
    ({"dummy_mass": {"length": -0.1}}, "plant.dummy_mass.length"),
    ({"uncertainty": {"percent": 150}}, "plant.uncertainty.percent"),
    ({"uncertainty": {"parameters": ["v_max"]}}, "plant.uncertainty"),
    ({"actuator": {"notch": {"frequency_hz": 600.0}}}, "plant.actuator"),
    ({"actuator": {"second_order": {"omega_n": 0}}}, "plant.actuator.second_order.omega_n"),
    ({"sensors": {"rate_noise_std_deg_s": -1}}, "plant.sensors.rate_noise_std_deg_s"),
])
def test_bad_plant_extras_are_one_line_errors_naming_the_key(plant, key):
    with pytest.raises(ScenarioError) as err:
        parse_scenario(small_scenario(plant=plant), "f.yaml")
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(f"f.yaml: {key}")
