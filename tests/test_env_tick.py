"""The environments step through the scenario run's control tick: its encoders, disturbances, limits
and actuator stage are the tick's own functions, and its Luenberger estimate the 3-STA's observer."""

from __future__ import annotations

import numpy as np
import pytest

from controllers.luenberger import LuenbergerObserver
from twin.envs import Aero2Env, Aero2VectorEnv, task_spec
from twin.sim.kernels import tick


@pytest.fixture
def plain_tick(monkeypatch):
    """The tick as plain Python (the functions of twin.sim.kernels.tick, looked up at each call)."""
    monkeypatch.setenv("AERO2_TWIN_TICK", "plain")
    return monkeypatch


def _true_angles(env) -> np.ndarray:
    d, idx = env.data, env.io.idx
    return np.array([d.qpos[idx.pitch_qpos], d.qpos[idx.yaw_qpos]])


def test_the_environments_measure_with_the_tick_encoders(plain_tick):
    plain_tick.setattr(tick, "quantize", lambda x, q: x + 0.25)  # an encoder that reads 0.25 rad high
    env = Aero2Env("recover")
    obs, _ = env.reset(seed=1)
    assert np.array_equal(obs[:2], (_true_angles(env) + 0.25).astype(np.float32))
    obs, *_ = env.step(np.zeros(2))
    assert np.array_equal(obs[:2], (_true_angles(env) + 0.25).astype(np.float32))
    vec = Aero2VectorEnv(2, "recover")
    obs, _ = vec.reset(seed=1)
    assert np.allclose(obs[:, :2], vec.batch.bind("qpos")[:, [env.io.idx.pitch_qpos, env.io.idx.yaw_qpos]] + 0.25,
                       atol=1e-6)


def test_the_environments_apply_the_tick_disturbances_limits_and_actuator(plain_tick):
    plain_tick.setattr(tick, "disturbance_sum", lambda ud, at, n, t: (30.0, -2.0 - t, 0.0, 0.0))
    env = Aero2Env("track")
    env.reset(seed=0)
    for k in range(3):
        _, _, _, _, info = env.step(np.array([0.5, 0.5]))
        assert np.array_equal(info["u_applied"], [24.0, 12.0 - 2.0 - k * env.io.period])  # 12 + 30 clipped at 24 V
    assert np.array_equal(env.data.ctrl[[env.io.idx.front_ctrl, env.io.idx.back_ctrl]], info["u_applied"])
    seen = []
    plain_tick.setattr(tick, "actuator_step", lambda ud, p, s, vm, a0, a1: seen.append((a0, a1)) or (1.0, 2.0))
    env = Aero2Env("track", sets={"plant.actuator": {"delay": 0.02}})
    env.reset(seed=0)
    env.step(np.array([0.0, 0.25]))
    assert seen == [(24.0, 4.0)] and list(env.data.ctrl[[env.io.idx.front_ctrl, env.io.idx.back_ctrl]]) == [1.0, 2.0]


def test_the_estimate_is_the_luenberger_observer_of_the_3sta():
    """Observation entries 10-13 are :class:`LuenbergerObserver` stepped with the applied command
    (no disturbance here) and the encoder angles, started at the first angles with zero rates."""
    spec = task_spec("recover", observer=True, sets={"plant.sensors.noise_std_deg": 0.05})
    env = Aero2Env(spec=spec)
    obs, _ = env.reset(seed=2)
    ref = LuenbergerObserver(env.io.nominal.linear_model(), spec.observer_poles, spec.period,
                             x0=(float(env.io.y[0, 0]), float(env.io.y[0, 1]), 0.0, 0.0))
    rng = np.random.default_rng(0)
    for _ in range(50):
        y = env.io.y[0].copy()
        assert np.array_equal(obs[10:], np.float32(ref.x))
        obs, _, _, _, info = env.step(rng.uniform(-1, 1, 2))
        ref.step(*info["u_applied"], *y)
    assert abs(ref.x[2]) > 0.01  # it moved


def test_the_compiled_and_the_plain_tick_give_the_same_episode(monkeypatch):
    from twin.sim.kernels import jit

    if jit.cached_entries() is None:
        pytest.skip("numba's disk cache holds no compiled tick (python -m twin.sim.kernels.build fills it)")
    spec = task_spec("hold", control_timestep=0.02, observer=True,
                     sets={"plant.sensors.noise_std_deg": 0.05, "plant.actuator": {"delay": 0.03}, "duration": 4.0,
                           "metrics.settle_window": 1.0})
    actions = np.random.default_rng(3).uniform(-1, 1, (spec.n_steps, 2))
    out = {}
    for mode in ("compiled", "plain"):
        monkeypatch.setenv("AERO2_TWIN_TICK", mode)
        env = Aero2Env(spec=spec)
        obs, _ = env.reset(seed=5)
        rows = [obs]
        rows += [env.step(a)[0] for a in actions]
        out[mode] = np.array(rows)
    assert np.array_equal(out["compiled"], out["plain"])


def test_no_tick_runs_past_the_episode_end():
    """The tick writes one recording row per step: a step after the last is refused before it writes."""
    env = Aero2Env("recover", control_timestep=0.5)
    env.reset(seed=0)
    for _ in range(env.env_spec.n_steps):
        env.step(np.zeros(2))
    with pytest.raises(RuntimeError, match="a step after the episode's last"):
        env.io.apply(np.zeros((1, 2)))


@pytest.mark.parametrize("mode", ["plain", "auto"])
def test_a_diverging_state_ends_the_episode_with_one_line(monkeypatch, mode):
    import gymnasium as gym

    from twin.core.errors import NonFiniteStateError

    monkeypatch.setenv("AERO2_TWIN_TICK", mode)
    env = Aero2Env("track")
    env.reset(seed=0)
    env.data.qvel[env.io.idx.pitch_dof] = np.inf  # MuJoCo resets the state and warns
    with pytest.raises(NonFiniteStateError, match=r"^MuJoCo warning mjWARN_BADQVEL at t = 0.0100 s \(non-finite state\)$"):
        env.step(np.zeros(2))
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(2))
    obs, _ = env.reset(seed=0)
    assert np.isfinite(obs).all()
