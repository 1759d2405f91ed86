"""The Aero 2 environments: Gymnasium's and dm_env's own checks, seeded determinism, the
mujoco.batch vector env against N single envs, domain randomization, and a policy run as a
scenario controller that sees the environment's plant."""

from __future__ import annotations

import json
import math
import os
import textwrap
import unittest
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from dm_env import test_utils
from gymnasium.utils.env_checker import check_env

import twin.envs
from twin.core.errors import ScenarioError
from twin.config.scenario import load_scenario
from twin.envs import Aero2Env, Aero2VectorEnv, from_identified, from_uncertainty, task_spec
from twin.envs.evaluate import evaluate, evaluate_policy, policy_controller, summarize, trial_scenarios
from twin.envs.spec import scenario_spec
from twin.plant.params import get_params
from twin.plant.uncertainty import UncertaintyConfig, perturbed_params
from twin.pipeline.run import run_scenario

from conftest import SCENARIOS

IDS = ("Aero2Track-v0", "Aero2Hold-v0", "Aero2Recover-v0")


def _rollout(env, seed: int, actions: np.ndarray):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rewards = []
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        out.append(obs)
        rewards.append(r)
    return np.array(out), np.array(rewards)


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env_passes(env_id):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # check_env warns, e.g. of an unbounded observation space
        check_env(gym.make(env_id).unwrapped, skip_render_check=True)


def test_observations_are_clipped_to_the_documented_bounds():
    from controllers.observation import OBSERVATION_BOUNDS, observation

    y, y_prev = np.array([[7.0, -0.1]]), np.array([[0.0, -4.0]])  # 7 rad, and a 390 rad/s difference
    obs = observation(y, y_prev, np.array([[0.1, 0.2, 0.0, 0.0]]), np.array([[0.5, -1.0]]), None, 0.01)[0]
    assert np.array_equal(obs, [2 * math.pi, -0.1, 200.0, 200.0, 0.1, 0.2, 0.0, 0.0, 0.5, -1.0])
    env = Aero2Env("track", observer=True)
    assert np.array_equal(env.observation_space.high, OBSERVATION_BOUNDS.astype(np.float32))


def test_scenario_env_is_any_scenario_file():
    env = gym.make("Aero2Scenario-v0", scenario=str(SCENARIOS / "sta3_smoothed.yaml"))
    check_env(env.unwrapped, skip_render_check=True)
    spec = env.unwrapped.env_spec
    assert spec.name == "sta3_smoothed" and spec.n_steps == 6000  # 60 s at 100 Hz
    obs, _ = env.reset(seed=0)
    env.step(np.zeros(2, dtype=np.float32))
    obs, *_ = env.step(np.zeros(2, dtype=np.float32))
    # the smoothed edge starts at t = 0: 20 deg/s^2 x 0.02 s = 0.4 deg/s of reference rate
    assert obs[6] == pytest.approx(math.radians(20.0) * 0.02, rel=1e-5)


def test_bad_scenario_and_control_period_are_one_line_errors(tmp_path):
    with pytest.raises(ScenarioError, match="expected a scenario file; this looks like a compare file"):
        gym.make("Aero2Scenario-v0", scenario=str(SCENARIOS / "compare_seed001.yaml"))
    with pytest.raises(ScenarioError, match="control_timestep: expected a whole multiple"):
        gym.make("Aero2Scenario-v0", scenario=str(SCENARIOS / "sta3_tracking.yaml"), control_timestep=0.0025)
    with pytest.raises(ValueError, match="task: expected one of"):
        Aero2Env("fly")
    with pytest.raises(ValueError, match="actuator stage cannot run at it: notch.frequency_hz"):
        Aero2Env("track", control_timestep=0.05, sets={"plant.actuator": {"notch": {"frequency_hz": 12.5}}})


class TestDmEnvTrack(test_utils.EnvironmentTestMixin, unittest.TestCase):
    """dm_env's own conformance checks on the dm_control environment of each task."""

    def make_object_under_test(self):
        return twin.envs.load("track", random=0, control_timestep=0.05)


class TestDmEnvRecover(test_utils.EnvironmentTestMixin, unittest.TestCase):
    def make_object_under_test(self):
        return twin.envs.load("recover", random=0, control_timestep=0.05, observer=True)


class TestDmEnvHold(test_utils.EnvironmentTestMixin, unittest.TestCase):
    def make_object_under_test(self):
        return twin.envs.load("hold", random=0, control_timestep=0.05)


def test_dm_control_physics_has_named_accessors_and_checks_the_control_period():
    env = twin.envs.load("hold", random=3)
    env.reset()
    for _ in range(20):
        ts = env.step(np.array([1.0, 0.0]))
    p = env.physics
    assert p.named.data.qpos["pitch"][0] == p.angles()[0] != 0.0
    assert p.named.data.act["front_motor"] == p.motor_voltages()[0] > 0.0
    assert p.named.data.qpos["dummy_mass_swing"].shape == (4,)
    assert list(ts.observation) == ["angles", "rates", "reference", "last_action"]
    with pytest.raises(ValueError):  # dm_control: the control step must be a multiple of the physics step
        twin.envs.load("track", control_timestep=0.0015)


@pytest.mark.parametrize("env_id", IDS)
def test_a_seed_gives_the_same_episode_and_another_seed_another(env_id):
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (300, 2)).astype(np.float32)
    opts = {"sets": {"plant.sensors.noise_std_deg": 0.05}}
    a_obs, a_rew = _rollout(gym.make(env_id, **opts), 7, actions)
    b_obs, b_rew = _rollout(gym.make(env_id, **opts), 7, actions)
    c_obs, _ = _rollout(gym.make(env_id, **opts), 8, actions)
    assert np.array_equal(a_obs, b_obs) and np.array_equal(a_rew, b_rew)
    assert not np.array_equal(a_obs, c_obs)  # another noise draw (and attitude, azimuth)


@pytest.mark.parametrize("env_id,options", [
    ("Aero2Recover-v0", {"control_timestep": 0.05, "sets": {"plant.sensors.noise_std_deg": 0.05}}),
    ("Aero2Hold-v0", {"control_timestep": 0.05, "observer": True}),
    ("Aero2Track-v0", {"control_timestep": 0.2, "sets": {"plant.uncertainty": {"percent": 20.0}}}),
    ("Aero2Track-v0", {"control_timestep": 0.1, "sets": {"duration": 5.0, "metrics.settle_window": 1.0, "plant.actuator": {"delay": 0.2}}}),
])
def test_vector_env_on_mujoco_batch_equals_n_single_envs(env_id, options):
    """Through a truncation and the next-step autoreset, with noise, observer, randomization."""
    n = 4
    vec = gym.make_vec(env_id, num_envs=n, **options)
    ref = gym.make_vec(env_id, num_envs=n, vectorization_mode="sync", **options)
    assert type(vec.unwrapped).__name__ == "Aero2VectorEnv"
    steps = vec.unwrapped.env_spec.n_steps
    o1, _ = vec.reset(seed=11)
    o2, _ = ref.reset(seed=11)
    assert np.array_equal(o1, o2)
    rng = np.random.default_rng(1)
    truncations = 0
    for _ in range(steps + 5):
        a = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
        r1, r2 = vec.step(a), ref.step(a)
        for x, y in zip(r1[:4], r2[:4]):
            assert np.array_equal(x, y)
        truncations += int(r1[3].sum())
    assert truncations == n


def test_gymnasium_entry_point_of_pyproject_registers_the_ids():
    import importlib
    import tomllib

    from conftest import ROOT

    group = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["entry-points"]["gymnasium.envs"]
    module, _, attr = group["aero2"].partition(":")
    register = getattr(importlib.import_module(module), attr)
    for env_id in IDS + ("Aero2Scenario-v0",):
        gym.registry.pop(env_id)
    register()
    assert set(IDS) < set(gym.registry) and gym.spec("Aero2Track-v0").vector_entry_point
    assert "gymnasium" in " ".join(tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"])


def test_domain_randomization_draws_a_new_plant_each_reset():
    env = Aero2Env("track", sets={"plant.uncertainty": {"percent": 20.0, "parameters": ["Kpp", "Jp"]}})
    nominal = get_params("fellag2024")
    drawn = []
    for seed in range(3):
        env.reset(seed=seed)
        drawn.append(env.io.nominal.Kpp != env._params.Kpp)
        kpp = env.model.actuator("front_motor").gear[2]
        assert kpp == pytest.approx(env._params.Kpp) and abs(kpp / nominal.Kpp - 1) <= 0.2
        assert env._params.Dp == nominal.Dp  # not listed: not drawn
    assert all(drawn)
    env.reset(seed=0)
    first = env._params
    env.reset(seed=0)
    assert env._params == first


def test_identified_interval_file_is_read_and_drawn_within_its_intervals(tmp_path):
    path = tmp_path / "identify.json"
    path.write_text(json.dumps({"parameters": {
        "Kpp": {"initial": 0.0032, "value": 0.0095, "interval": [0.0091, 0.0099]},
        "Ksp": {"value": 0.040, "interval": [0.038, 0.042]},
        "Dp": {"value": 0.0021}}}))
    rnd = from_identified(path)
    rng = np.random.default_rng(0)
    nominal = get_params("fellag2024")
    draws = [rnd.draw(rng, nominal) for _ in range(200)]
    kpp = np.array([d.Kpp for d in draws])
    assert 0.0091 <= kpp.min() < 0.0092 and 0.0098 < kpp.max() <= 0.0099
    assert all(d.Dp == 0.0021 and d.Jp == nominal.Jp for d in draws)
    env = Aero2Env("hold", randomization=rnd)
    env.reset(seed=4)
    assert 0.038 <= env._params.Ksp <= 0.042
    bad = tmp_path / "bad.yaml"
    for text, message in (("Kpp: {value: 0.01, interval: [0.02, 0.03]}", "Kpp.interval: expected lo <= value"),
                          ("Kxx: {value: 1.0}", "Kxx: expected a parameter name"),
                          ("Kpp: {value: .nan}", "Kpp.value: expected a finite number"),
                          ("Kpp: {value: 0.01, interval: [0.0]}", "Kpp.interval: expected \\[lo, hi\\]")):
        bad.write_text(text)
        with pytest.raises(ScenarioError, match=message):
            from_identified(bad)


def test_uncertainty_randomizer_spans_plus_minus_percent():
    rnd = from_uncertainty(UncertaintyConfig(percent=10.0, parameters=["Dp", "tau_m"]))
    nominal = get_params("fellag2024")
    rng = np.random.default_rng(2)
    f = np.array([[d.Dp / nominal.Dp, d.tau_m / nominal.tau_m] for d in (rnd.draw(rng, nominal) for _ in range(300))])
    assert f.min() >= 0.9 and f.max() <= 1.1 and f.min() < 0.91 and f.max() > 1.09
    seed = int(np.random.default_rng(5).integers(2**63))  # the draw of a scenario run of that seed
    assert rnd.draw(np.random.default_rng(5), nominal) == perturbed_params(nominal, rnd.uncertainty, seed)[0]


@pytest.fixture
def pd_policy(tmp_path, monkeypatch):
    (tmp_path / "aero2_test_policies.py").write_text(textwrap.dedent("""
        import numpy as np

        def pd(obs):  # on the estimated rates when the observation carries the observer's estimate
            e, de = obs[0:2] - obs[4:6], (obs[12:14] if obs.size == 14 else obs[2:4]) - obs[6:8]
            return np.clip([-2.0 * e[0] - 2.0 * de[0], -1.0 * e[1] - 1.5 * de[1]], -1.0, 1.0)
    """))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("AERO2_TRUST_POLICIES", "1")  # these tests' own policies: trusted
    import importlib

    return importlib.import_module("aero2_test_policies").pd


@pytest.mark.parametrize("task,options", [
    ("track", {}),
    ("hold", {"sets": {"plant.dummy_mass.random_azimuth": False}, "observer": True}),
    ("recover", {}),
    ("track", {"sets": {"plant.actuator": {"delay": 0.03, "second_order": {}, "notch": {}}}}),
    ("track", {"sets": {"plant.params": "quanser_aero_rig", "duration": 12.0, "metrics.settle_window": 2.0}}),
])
def test_a_policy_in_a_scenario_run_sees_the_environment_plant(pd_policy, task, options):
    """The same policy, rolled out in the environment and run as ``controller.type: policy`` by
    the twin's runtime, gives the same trajectory to the last bit (noise-free encoders); rig
    physics (the quanser_aero_rig set) reaches the environment through the one plant build."""
    spec = task_spec(task, **options)
    scenario = trial_scenarios(spec, policy_controller(spec, "aero2_test_policies:pd"), seed=3)[0]
    result = run_scenario(scenario).result
    assert result.status == "ok"
    rec = result.recording
    env = Aero2Env(spec=scenario_spec(scenario, observer=spec.observer))  # the trial's attitude, no draw
    obs, info = env.reset(seed=3)
    states, volts = [], []
    for _ in range(spec.n_steps):
        states.append(info["state"])
        obs, _, _, _, info = env.step(pd_policy(obs))
        volts.append(info["u_applied"])
    expected = np.column_stack([rec[c] for c in ("state.pitch", "state.yaw", "state.pitch_rate", "state.yaw_rate")])
    assert np.array_equal(np.array(states), expected)
    assert np.array_equal(np.array(volts), np.column_stack([rec["u_applied.front"], rec["u_applied.back"]]))
    vec = Aero2VectorEnv(2, spec=env.env_spec)  # the same ticks, on the rows of a mujoco.batch.Batch
    obs, _ = vec.reset(seed=3)
    idx, qpos, qvel = env.io.idx, vec.batch.bind("qpos"), vec.batch.bind("qvel")
    for k in range(spec.n_steps):
        state = np.column_stack([qpos[:, idx.pitch_qpos], qpos[:, idx.yaw_qpos], qvel[:, idx.pitch_dof],
                                 qvel[:, idx.yaw_dof]])
        assert np.array_equal(state, [expected[k]] * 2)
        obs, *_ = vec.step(np.array([pd_policy(o) for o in obs]))
    if spec.initial.active:
        assert abs(expected[0, 0]) > 0 and abs(expected[0, 1]) > 0  # a drawn attitude, not level


def test_a_policy_raising_partway_ends_the_run_with_one_line_and_keeps_the_log(tmp_path, monkeypatch, capsys):
    from twin.apps.cli import main
    from twin.io.log import read

    (tmp_path / "aero2_raising_policy.py").write_text(textwrap.dedent("""
        calls = [0]

        def act(obs):  # one probe (validation and the run's build share it), then ticks 0..299, then raises
            calls[0] += 1
            if calls[0] > 301:
                raise RuntimeError("policy blew up")
            return [0.0, 0.0]
    """))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delenv("AERO2_TRUST_POLICIES", raising=False)  # what --allow-code sets is undone after the test
    raw = yaml.safe_load((SCENARIOS / "sta3_tracking.yaml").read_text())
    raw.update(duration=6.0, controller={"type": "policy", "policy": "aero2_raising_policy:act", "rate": 100.0})
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(raw))
    code = main(["run", str(path), "--out", str(tmp_path / "out"), "--allow-code"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 3, err
    assert err[-1].startswith("aero2-twin: error: ") and "Traceback" not in "\n".join(err)
    assert "PolicyController raised RuntimeError: policy blew up at t = 3.0000 s" in err[-1]
    log = read(tmp_path / "out" / "log.mcap")
    assert log.status == "failed" and log.recording.n == 300


def test_policy_and_classical_law_get_the_same_metrics_keys(pd_policy):
    spec = task_spec("track", sets={"duration": 12.0})
    learned = evaluate_policy("aero2_test_policies:pd", spec, trials=2, seed=0)
    classical = evaluate(spec, spec.scenario.controller.model_dump(mode="json"), trials=2, seed=0)
    assert set(learned[0]) >= {"rmse_deg", "control_effort", "saturation_fraction", "chattering"}
    assert set(learned[0]) - {"reaching_time_s", "estimation_rmse"} == set(classical[0]) - {"reaching_time_s",
                                                                                          "estimation_rmse"}
    s = summarize(learned)
    assert s["trials_ok"] == 2 and 0 < s["rmse_deg.pitch"] < 15.0


def test_policy_controller_in_a_compare_file(pd_policy, tmp_path):
    from twin.pipeline.compare import run_compare
    from twin.config.compare_spec import load_compare

    path = tmp_path / "cmp.yaml"
    path.write_text(yaml.safe_dump({
        "name": "cmp", "base": str(SCENARIOS / "sta3_tracking.yaml"), "trials": 1,
        "controllers": {"pd_policy": {"type": "policy", "policy": "aero2_test_policies:pd", "rate": 100.0},
                        "sta3": load_scenario(SCENARIOS / "sta3_tracking.yaml").controller.model_dump(mode="json")}}))
    summary = run_compare(load_compare(path), tmp_path / "out", workers=1)
    rows = summary["controllers"]
    assert rows["pd_policy"]["type"] == "policy" and rows["sta3"]["type"] == "sta3"
    assert rows["pd_policy"]["n_ok"] == rows["sta3"]["n_ok"] == 1
    assert rows["pd_policy"]["metrics"]["rmse_deg.pitch"]["mean"] > 0


def test_a_saved_sb3_model_runs_as_a_scenario_controller(tmp_path, monkeypatch):
    """A real stable-baselines3 .zip (the rl extra) acts in a scenario run as it acts in the env."""
    sb3 = pytest.importorskip("stable_baselines3")
    monkeypatch.setenv("AERO2_TRUST_POLICIES", "1")  # the model this test saved: trusted
    monkeypatch.setenv("SB3_LOGDIR", str(tmp_path / "sb3_log"))  # not a fresh SB3-<date> folder in /tmp
    spec = task_spec("track", control_timestep=0.05, sets={"duration": 6.0})
    env = Aero2Env(spec=spec)
    model = sb3.PPO("MlpPolicy", env, n_steps=64, batch_size=32, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=64)
    path = tmp_path / "model.zip"
    model.save(path)
    scenario = trial_scenarios(spec, policy_controller(spec, str(path)), seed=0)[0]
    rec = run_scenario(scenario).result.recording
    obs, info = env.reset(seed=0)
    volts = []
    for _ in range(spec.n_steps):
        obs, _, _, _, info = env.step(model.predict(obs, deterministic=True)[0])
        volts.append(info["u_applied"])
    assert np.array_equal(np.array(volts), np.column_stack([rec["u_applied.front"], rec["u_applied.back"]]))


def test_vector_env_resets_some_sub_envs_while_the_others_step():
    """The next-step autoreset of only some sub-environments (rows stepped by index) matches
    single environments that reset while the others step."""
    n, options = 3, {"control_timestep": 0.05, "observer": True, "sets": {"plant.sensors.noise_std_deg": 0.05}}
    vec = twin.envs.Aero2VectorEnv(n, "hold", **options)
    singles = [Aero2Env("hold", **options) for _ in range(n)]
    o1, _ = vec.reset(seed=5)
    o2 = np.array([e.reset(seed=5 + i)[0] for i, e in enumerate(singles)])
    assert np.array_equal(o1, o2)
    rng = np.random.default_rng(3)
    for step in range(40):
        a = rng.uniform(-1, 1, (n, 2)).astype(np.float32)
        if step in (10, 25):
            vec._autoreset[step % n] = True  # as if sub-env step % n had just ended its episode
        reset = vec._autoreset.copy()
        obs, rew, term, trunc, _ = vec.step(a)
        for i, env in enumerate(singles):
            if reset[i]:
                expected, r = env.reset()[0], 0.0
            else:
                expected, r, *_ = env.step(a[i])
            assert np.array_equal(obs[i], expected) and rew[i] == r


def test_rgb_array_render_shows_the_rig_and_follows_a_new_model():
    env = Aero2Env("hold", render_mode="rgb_array", sets={"plant.uncertainty": {"percent": 10.0}})
    env.reset(seed=0)
    first = env.render()
    assert first.shape == (480, 640, 3) and first.dtype == np.uint8 and first.std() > 5.0
    env.reset(seed=1)  # a new parameter draw: a new model, a new renderer
    assert env.render().shape == (480, 640, 3)
    env.close()


def test_a_policy_file_saved_over_is_loaded_anew_and_few_policies_stay_loaded(tmp_path, monkeypatch):
    import controllers.policy as pol

    loads = []

    def fake_load(ref, algorithm="PPO"):
        value = float(Path(ref).read_text())
        loads.append(value)
        return lambda obs: [value, 0.0]

    monkeypatch.setattr(pol, "load_policy", fake_load)
    monkeypatch.setattr(pol, "_CHECKED", {})
    path = tmp_path / "m.zip"
    path.write_text("0.25")
    assert pol.checked_policy(str(path))(None) == [0.25, 0.0]
    assert pol.checked_policy(str(path))(None) == [0.25, 0.0] and loads == [0.25]  # loaded and probed once
    path.write_text("0.5")  # retrained and saved over the same file
    os.utime(path, ns=(path.stat().st_atime_ns, path.stat().st_mtime_ns + 10**9))
    assert pol.checked_policy(str(path))(None) == [0.5, 0.0] and loads == [0.25, 0.5]
    for i in range(20):
        (tmp_path / f"c{i}.zip").write_text("0.1")
        pol.checked_policy(str(tmp_path / f"c{i}.zip"))
    assert len(pol._CHECKED) == pol._CHECKED_MAX
