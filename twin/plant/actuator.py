"""Unmodeled actuator dynamics between the amplifier and the motors (Park, Kim & Suk's self-excitation study).

The stage runs at the controller rate on the amplifier output (volts, after the
voltage disturbance and the +-v_max limit) and writes what it gives to ``mjData.ctrl``,
in front of MuJoCo's first-order motor lag::

    u_applied --> delay (n ticks) --> notch --> second-order actuator --> clip --> ctrl --> motor lag

* ``delay``: a pure input delay, rounded to whole controller periods (Park, Kim & Suk's motor
  model has 0.028 s).
* ``notch``: ``H(s) = (s^2 + w0^2) / (s^2 + (w0/q) s + w0^2)`` at ``frequency_hz``, discretised
  by the bilinear transform pre-warped at w0 (Park, Kim & Suk notches the 12-13 Hz flapping noise
  at the control input; it acts as unmodeled phase lag below w0).
* ``second_order``: ``wn^2 / (s^2 + 2 zeta wn s + wn^2)``, exact zero-order-hold
  discretisation (Park, Kim & Suk's servo: wn = 50.54 rad/s, zeta = 0.5).

The controllers know none of it (they keep the nominal model). With no option set the
stage is the identity and the run is the foundation's to the last bit.

One source for both simulation backends: the stage's numbers pack into
:data:`ACT_PAR_SIZE` slots (:func:`actuator_params`), each channel's state into
:data:`ACT_STATE_SIZE` slots plus its delay line, and :func:`actuator_step` advances
both channels with scalar arithmetic (``twin.sim.kernels`` compiles it);
:class:`ActuatorStage` runs the same function on its own array.
"""

from __future__ import annotations

import math
from typing import Annotated

import numpy as np
from pydantic import Field, PositiveFloat

from controllers.discretize import zoh

from twin.core.strict import StrictModel

__all__ = ["SecondOrderConfig", "NotchConfig", "ActuatorConfig", "ActuatorStage", "actuator_params",
           "actuator_step", "ACT_PAR_SIZE", "ACT_STATE_SIZE"]

ACT_PAR_SIZE = 14
"""n_delay, notch on, b0 b1 b2 a1 a2 (normalised by a0), second order on, Phi (2x2), Gamma (2)."""
ACT_STATE_SIZE = 8
"""Per channel: delay-line position, notch x[k-1] x[k-2] y[k-1] y[k-2], servo (z, z'), delay-line start."""


class SecondOrderConfig(StrictModel):
    omega_n: PositiveFloat = 50.54   # rad/s, Park, Kim & Suk Section III.D (servo)
    zeta: PositiveFloat = 0.5        # Park, Kim & Suk Section III.D


class NotchConfig(StrictModel):
    frequency_hz: PositiveFloat = 12.5   # Park, Kim & Suk: 12-13 Hz flapping frequency
    q: PositiveFloat = 1.0


class ActuatorConfig(StrictModel):
    """``plant.actuator`` keys (all optional; none = identity)."""

    delay: Annotated[float, Field(ge=0.0, le=10.0)] = 0.0  # s; a 10 s delay line is already absurd
    notch: NotchConfig | None = None
    second_order: SecondOrderConfig | None = None

    @property
    def active(self) -> bool:
        return self.delay > 0 or self.notch is not None or self.second_order is not None

    def check(self, rate: float) -> str | None:
        """Why the stage cannot run at the controller ``rate`` (Hz), or None."""
        if self.notch is not None and self.notch.frequency_hz >= 0.5 * rate:
            return f"notch.frequency_hz: expected below half the controller rate ({0.5 * rate:g} Hz)"
        return None


def actuator_params(cfg: ActuatorConfig, period: float) -> list[float]:
    """The stage's :data:`ACT_PAR_SIZE` numbers at the controller period (s), shared by both channels."""
    out = [float(int(round(cfg.delay / period))), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    if cfg.notch is not None:
        w0 = 2 * math.pi * cfg.notch.frequency_hz
        k = w0 / math.tan(w0 * period / 2)          # pre-warped bilinear transform
        b0, b1, b2 = k * k + w0 * w0, 2 * (w0 * w0 - k * k), k * k + w0 * w0
        a0, a1, a2 = k * k + k * w0 / cfg.notch.q + w0 * w0, 2 * (w0 * w0 - k * k), \
            k * k - k * w0 / cfg.notch.q + w0 * w0
        out[1:7] = [1.0, b0 / a0, b1 / a0, b2 / a0, a1 / a0, a2 / a0]
    if cfg.second_order is not None:  # exact zero-order hold
        wn, z = cfg.second_order.omega_n, cfg.second_order.zeta
        Ad, Bd = zoh([[0.0, 1.0], [-wn * wn, -2 * z * wn]], [0.0, wn * wn], period)
        out[7:14] = [1.0, float(Ad[0, 0]), float(Ad[0, 1]), float(Ad[1, 0]), float(Ad[1, 1]), float(Bd[0, 0]),
                     float(Bd[1, 0])]
    return out


def _channel_step(a, p: int, s: int, u: float) -> float:
    """One channel over one tick: delay line, notch, servo (state at ``a[s:]``, parameters at ``a[p:]``)."""
    n = int(a[p])
    if n > 0:  # the input of n ticks ago
        line, pos = int(a[s + 7]), int(a[s])
        out = a[line + pos]
        a[line + pos] = u
        a[s] = float((pos + 1) % n)
        u = out
    if a[p + 1] != 0.0:
        x1, x2, y1, y2 = a[s + 1], a[s + 2], a[s + 3], a[s + 4]
        y = a[p + 2] * u + a[p + 3] * x1 + a[p + 4] * x2 - a[p + 5] * y1 - a[p + 6] * y2
        a[s + 1], a[s + 2], a[s + 3], a[s + 4] = u, x1, y, y1
        u = y
    if a[p + 7] != 0.0:
        z0, z1 = a[s + 5], a[s + 6]
        a[s + 5] = a[p + 8] * z0 + a[p + 9] * z1 + a[p + 12] * u
        a[s + 6] = a[p + 10] * z0 + a[p + 11] * z1 + a[p + 13] * u
        u = z0  # the servo's position now; the input held from now on moves it by the next tick
    return u


def actuator_step(a, p: int, s: int, v_max: float, u0: float, u1: float) -> tuple[float, float]:
    """Both channels (states at ``a[s:]`` and ``a[s + ACT_STATE_SIZE:]``), clipped to +-v_max (V)."""
    c0 = _channel_step(a, p, s, u0)
    c1 = _channel_step(a, p, s + ACT_STATE_SIZE, u1)
    return min(max(c0, -v_max), v_max), min(max(c1, -v_max), v_max)


class ActuatorStage:
    """Both motor channels (module docstring); ``step(a0, a1) -> (c0, c1)`` volts, clipped to +-v_max."""

    def __init__(self, cfg: ActuatorConfig, period: float, v_max: float) -> None:
        self.cfg = cfg
        self.v_max = float(v_max)
        self._params = actuator_params(cfg, period)
        self.reset()

    def reset(self) -> None:
        n = int(self._params[0])
        a = np.zeros(ACT_PAR_SIZE + 2 * ACT_STATE_SIZE + 2 * n)
        a[:ACT_PAR_SIZE] = self._params
        for ch in (0, 1):
            a[ACT_PAR_SIZE + ch * ACT_STATE_SIZE + 7] = ACT_PAR_SIZE + 2 * ACT_STATE_SIZE + ch * n
        self._a = a

    def step(self, a0: float, a1: float) -> tuple[float, float]:
        return actuator_step(self._a, 0, ACT_PAR_SIZE, self.v_max, a0, a1)
