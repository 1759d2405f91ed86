"""FwmavHover-v0: the four-wing MAV's hover environment."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium.utils.env_checker import check_env

import twin.envs  # noqa: F401  (registers the ids)


def test_the_hover_env_passes_gymnasiums_checker_and_a_zero_action_hovers():
    env = gym.make("FwmavHover-v0", duration=2.0)
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=3)
    assert obs.shape == (12,) and np.max(np.abs(obs[:3])) <= 0.2
    total, steps = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(np.zeros(3, np.float32))
        total += reward
        steps += 1
        if terminated or truncated:
            break
    assert truncated and not terminated and steps == 100          # 2 s at the 50 Hz outer rate
    assert total < 0.0
    again, _ = env.reset(seed=3)
    np.testing.assert_array_equal(again, env.reset(seed=3)[0])     # the seed fixes the start
