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
those of the signal (the normalised delta_e, delta_f; Hz for the mean frequency). The
arithmetic of one servo and one motor step is in the plain functions :func:`servo_step`,
:func:`lag_step`, :func:`delay_step` and :func:`notch_step` (floats and float arrays), which the compiled
flight (:mod:`twin.sim.fwmav_compiled`) runs too.
"""

from __future__ import annotations

import math
import numpy as np
from scipy.linalg import expm

__all__ = ["servo_step", "lag_step", "notch_step", "delay_step", "Servo", "Motor", "Notch"]


def servo_step(a: float, b: float, c: float, d: float, b0: float, b1: float, x0: float, x1: float,
               u: float) -> tuple[float, float]:
    """The servo state (position, rate) after one step: ``x <- [[a, b], [c, d]] x + [b0, b1] u``."""
    return a * x0 + b * x1 + b0 * u, c * x0 + d * x1 + b1 * u


def lag_step(alpha: float, y: float, u: float) -> float:
    """The first-order lag after one step: ``y <- y + alpha (u - y)``, ``alpha = 1 - exp(-dt / tau)``."""
    return y + alpha * (u - y)


def notch_step(a, f: int, s: int, x: float) -> float:
    """One notch step on ``a``: coefficients (b0, b1, b2, a1, a2) at ``a[f:]``, state (x1, x2, y1, y2) at ``a[s:]``."""
    y = a[f] * x + a[f + 1] * a[s] + a[f + 2] * a[s + 1] - a[f + 3] * a[s + 2] - a[f + 4] * a[s + 3]
    a[s + 1], a[s], a[s + 3], a[s + 2] = a[s], x, a[s + 2], y
    return y


def delay_step(ring, head: int, u: float) -> tuple[float, int]:
    """(the input of ``len(ring)`` steps ago, the next head): ``u`` is stored at ``ring[head]``."""
    out = ring[head]
    ring[head] = u
    return out, (head + 1) % len(ring)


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
        self.x = list(servo_step(a, b, c, d, self.bd[0], self.bd[1], self.x[0], self.x[1], u))
        return self.x[0]


class Motor:
    """First order behind a delay (module docstring): ``tau`` s, ``delay`` s, step ``dt`` s, initial value ``y0``."""

    def __init__(self, tau: float, delay: float, dt: float, y0: float = 0.0) -> None:
        self.alpha = 1.0 - math.exp(-dt / tau)
        self.n_delay = int(round(delay / dt))
        self.reset(y0)

    def reset(self, y0: float = 0.0) -> None:
        self.y = float(y0)
        self.ring = [float(y0)] * self.n_delay
        self.head = 0

    def step(self, u: float) -> float:
        if self.n_delay:
            u, self.head = delay_step(self.ring, self.head, float(u))
        self.y = lag_step(self.alpha, self.y, u)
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
        self.packed = [*self.b, *self.a, 0.0, 0.0, 0.0, 0.0]
        """(b0, b1, b2, a1, a2, x1, x2, y1, y2): :func:`notch_step`'s block."""
        self.reset()

    def reset(self, x0: float = 0.0) -> None:
        self.packed[5:9] = [float(x0)] * 4

    def step(self, x: float) -> float:
        if not self.enabled:
            return x
        return notch_step(self.packed, 0, 5, x)
