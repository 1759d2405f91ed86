"""``FwmavHover-v0``: hold the four-wing MAV at a hover point (Gymnasium).

The attitude law of the scenario (default: the proposed PI observer + barrier SMC) runs
inside; the agent replaces the outer loop. One step is one outer-loop period (the
scenario's ``controller.outer_rate_hz``, 50 Hz by default).

=======  =====================================================  ===============
index    observation (float32)                                   unit
=======  =====================================================  ===============
0-2      position minus the hover point (MuJoCo world, z up)     m
3-5      velocity (world)                                        m/s
6-8      roll, pitch, yaw (the paper's axes)                     rad
9-11     p, q, r (body rates, the paper's axes)                  rad/s
=======  =====================================================  ===============

=======  =====================================================  ===============
index    action in [-1, 1]                                       maps to
=======  =====================================================  ===============
0        pitch asked about the trim                              x tilt_max (15 deg)
1        roll asked                                              x tilt_max
2        mean flapping frequency about the trim                  x 3 Hz
=======  =====================================================  ===============

Reward per step: ``-(|p - p0|^2 + 0.1 |v|^2)`` (m^2, m^2/s^2). The episode ends (terminated)
when the vehicle is more than 1 m from the hover point or tilts beyond 60 deg, and is
truncated after the scenario's ``duration``. ``reset(seed=...)`` draws the start 0.2 m
around the hover point (and the scenario's trial randomisation) from that seed.
"""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np

from twin.config.fwmav_scenario import FwmavScenario, derive, load_fwmav_scenario
from twin.plant.fwmav.control import OuterLoopGains
from twin.sim.fwmav_run import Flight, design_model

__all__ = ["FwmavHoverEnv", "DEFAULT_SCENARIO"]

DEFAULT_SCENARIO = Path(__file__).resolve().parent.parent.parent / "scenarios" / "fwmav_hover.yaml"


class FwmavHoverEnv(gym.Env):
    """The hover task (module docstring); ``scenario``: a ``plant.vehicle: fwmav`` file or model."""

    metadata = {"render_modes": []}

    def __init__(self, scenario: str | Path | FwmavScenario = DEFAULT_SCENARIO, *, duration: float = 10.0,
                 hover: tuple[float, float, float] = (0.0, 0.0, 1.0)) -> None:
        sc = scenario if isinstance(scenario, FwmavScenario) else load_fwmav_scenario(scenario)
        self.sc = derive(sc, {"duration": float(duration)})
        self.hover = np.asarray(hover, dtype=float)
        self.designs = design_model()
        self.gains = OuterLoopGains()
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (12,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
        self.flight: Flight | None = None
        self._seed = 0

    def _obs(self) -> np.ndarray:
        f = self.flight
        pos = f.data.qpos[f.adr:f.adr + 3] - self.hover
        vel = f.data.qvel[f.vadr:f.vadr + 3]
        return np.concatenate([pos, vel, f.estimate.truth(f.data)]).astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self._seed = int(seed)
        start = self.hover + self.np_random.uniform(-0.2, 0.2, 3)
        sc = derive(self.sc, {"seed": self._seed, "start": start.tolist()})
        self._seed += 1
        self.flight = Flight(sc, designs=self.designs)
        return self._obs(), {}

    def step(self, action):
        if self.flight is None:
            raise RuntimeError("call reset() before step()")
        a = np.clip(np.asarray(action, dtype=float).reshape(3), -1.0, 1.0)
        f = self.flight
        tilt = self.gains.tilt_max_rad
        commands = (f.trim.pitch_rad + a[0] * tilt, a[1] * tilt, f.trim.flap_hz + a[2] * self.gains.frequency_span_hz,
                    0.0)
        for _ in range(f.outer_every):
            f.tick(commands)
        obs = self._obs()
        err, vel = obs[0:3].astype(float), obs[3:6].astype(float)
        reward = -float(err @ err + 0.1 * vel @ vel)
        terminated = bool(np.linalg.norm(err) > 1.0 or max(abs(obs[6]), abs(obs[7])) > math.radians(60.0))
        truncated = f.t >= self.sc.duration - 1e-9
        return obs, reward, terminated, truncated, {"t": f.t}
