"""Actuator models of the four-wing MAV (Park, Kim & Suk 2025, Section III.D) and the notch filter.

* :class:`Servo`: the wing-root deflection servo, second order
  ``omega^2 / (s^2 + 2 zeta omega s + omega^2)`` (printed: 50.54 rad/s, zeta 0.5), exact
  zero-order-hold discretisation at the physics step.
* :class:`Motor`: a flapping motor, first order ``1 / (tau s + 1)`` behind a pure delay
  (printed: 0.028 s; tau estimated), the delay a ring buffer of whole physics steps.
* :class:`Notch`: the notch filter at the flapping frequency on the control input
  (``(s^2 + w0^2) / (s^2 + (w0/Q) s + w0^2)``, bilinear transform prewarped at w0), run at
  the controller period.

Each ``step(x)`` takes the input of one period and returns the output after it. Units are
those of the signal (the normalised delta_e, delta_f; Hz for the mean frequency).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from scipy.linalg import expm

__all__ = ["Servo", "Motor", "Notch"]


class Servo:
    """Second-order servo (module docstring): ``omega_rad_s``, ``zeta``, step ``dt`` s, initial value ``y0``."""

    def __init__(self, omega_rad_s: float, zeta: float, dt: float, y0: float = 0.0) -> None:
        w = float(omega_rad_s)
        A = np.array([[0.0, 1.0], [-w * w, -2.0 * zeta * w]])
        M = np.zeros((3, 3))
        M[:2, :2] = A
        M[1, 2] = w * w
        E = expm(M * dt)
        self.ad = E[:2, :2].tolist()
        self.bd = E[:2, 2].tolist()
        self.x = [float(y0), 0.0]

    def reset(self, y0: float = 0.0) -> None:
        self.x = [float(y0), 0.0]

    @property
    def y(self) -> float:
        return self.x[0]

    def step(self, u: float) -> float:
        (a, b), (c, d) = self.ad
        x0, x1 = self.x
        self.x = [a * x0 + b * x1 + self.bd[0] * u, c * x0 + d * x1 + self.bd[1] * u]
        return self.x[0]


class Motor:
    """First order behind a delay (module docstring): ``tau`` s, ``delay`` s, step ``dt`` s, initial value ``y0``."""

    def __init__(self, tau: float, delay: float, dt: float, y0: float = 0.0) -> None:
        self.alpha = 1.0 - math.exp(-dt / tau)
        self.n_delay = int(round(delay / dt))
        self.reset(y0)

    def reset(self, y0: float = 0.0) -> None:
        self.y = float(y0)
        self.buffer = deque([float(y0)] * self.n_delay)

    def step(self, u: float) -> float:
        if self.n_delay:
            self.buffer.append(float(u))
            u = self.buffer.popleft()
        self.y += self.alpha * (u - self.y)
        return self.y


class Notch:
    """Notch at ``frequency_hz`` with quality ``q`` at the period ``dt`` s (module docstring);
    ``enabled=False`` passes the input through."""

    def __init__(self, frequency_hz: float, q: float, dt: float, *, enabled: bool = True) -> None:
        w0 = 2.0 * math.pi * float(frequency_hz)
        if not 0 < w0 * dt < math.pi:
            raise ValueError(f"notch: {frequency_hz} Hz is not below the Nyquist frequency of {1 / (2 * dt):g} Hz")
        k = w0 / math.tan(w0 * dt / 2.0)          # prewarped bilinear transform
        a0 = k * k + k * w0 / q + w0 * w0
        self.b = ((k * k + w0 * w0) / a0, 2.0 * (w0 * w0 - k * k) / a0, (k * k + w0 * w0) / a0)
        self.a = (2.0 * (w0 * w0 - k * k) / a0, (k * k - k * w0 / q + w0 * w0) / a0)
        self.enabled = enabled
        self.reset()

    def reset(self, x0: float = 0.0) -> None:
        self.x1 = self.x2 = self.y1 = self.y2 = float(x0)

    def step(self, x: float) -> float:
        if not self.enabled:
            return x
        b0, b1, b2 = self.b
        a1, a2 = self.a
        y = b0 * x + b1 * self.x1 + b2 * self.x2 - a1 * self.y1 - a2 * self.y2
        self.x2, self.x1, self.y2, self.y1 = self.x1, x, self.y1, y
        return y
