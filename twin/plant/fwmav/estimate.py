"""The onboard attitude estimate fed to the flight controller (the paper's onboard EKF output).

The estimate is the true attitude and the body-rate sensor, in the paper's axes, with
white Gaussian noise and a latency::

    (phi, theta, psi)  from the body's orientation (Z-Y-X Euler angles, rad)
    (p, q, r)          from the MJCF gyro ``body_rate`` (rad/s): it sees the flapping wobble
    + N(0, angle_noise_rad^2), N(0, rate_noise_rad_s^2)
    delayed by ``latency_ticks`` controller periods

The noise draws come from the ``numpy.random.Generator`` it is given (never global state).
"""

from __future__ import annotations

from collections import deque

import mujoco
import numpy as np

from twin.plant.fwmav.model import BODY
from twin.plant.fwmav.trim import euler_from_xmat

__all__ = ["Estimate", "OnboardEstimate"]

Estimate = tuple[float, float, float, float, float, float]
"""(phi, theta, psi, p, q, r): rad and rad/s, paper axes."""


class OnboardEstimate:
    """The estimate (module docstring): ``angle_noise_rad``, ``rate_noise_rad_s`` (standard
    deviations) and ``latency_ticks`` (controller periods)."""

    def __init__(self, model: mujoco.MjModel, rng: np.random.Generator, *, angle_noise_rad: float = 0.0,
                 rate_noise_rad_s: float = 0.0, latency_ticks: int = 0) -> None:
        self.body = model.body(BODY).id
        gyro = model.sensor("body_rate")
        self.gyro_adr = int(gyro.adr[0])
        self.rng = rng
        self.angle_noise, self.rate_noise = float(angle_noise_rad), float(rate_noise_rad_s)
        self.latency = int(latency_ticks)
        self.buffer: deque[Estimate] = deque()

    def truth(self, data: mujoco.MjData) -> Estimate:
        """The noise-free, undelayed estimate now (needs the sensors of the last ``mj_forward``/``mj_step``)."""
        phi, theta, psi = euler_from_xmat(data.xmat[self.body])
        wx, wy, wz = data.sensordata[self.gyro_adr:self.gyro_adr + 3].tolist()
        return phi, theta, psi, wx, -wy, -wz

    def sample(self, data: mujoco.MjData) -> Estimate:
        """The estimate the controller reads this tick (module docstring)."""
        x = self.truth(data)
        if self.angle_noise or self.rate_noise:
            n = self.rng.standard_normal(6)
            s = (self.angle_noise,) * 3 + (self.rate_noise,) * 3
            x = tuple(v + si * ni for v, si, ni in zip(x, s, n.tolist()))
        if not self.latency:
            return x
        self.buffer.append(x)
        if len(self.buffer) <= self.latency:
            return self.buffer[0]
        return self.buffer.popleft()
