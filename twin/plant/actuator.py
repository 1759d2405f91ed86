"""Unmodeled actuator dynamics between the amplifier and the motors (seed 001's self-excitation study).

The stage runs at the controller rate on the amplifier output (volts, after the
voltage disturbance and the +-v_max limit) and writes what it gives to ``mjData.ctrl``,
in front of MuJoCo's first-order motor lag::

    u_applied --> delay (n ticks) --> notch --> second-order actuator --> clip --> ctrl --> motor lag

* ``delay``: a pure input delay, rounded to whole controller periods (seed 001's motor
  model has 0.028 s).
* ``notch``: ``H(s) = (s^2 + w0^2) / (s^2 + (w0/q) s + w0^2)`` at ``frequency_hz``, discretised
  by the bilinear transform pre-warped at w0 (seed 001 notches the 12-13 Hz flapping noise
  at the control input; it acts as unmodeled phase lag below w0).
* ``second_order``: ``wn^2 / (s^2 + 2 zeta wn s + wn^2)``, exact zero-order-hold
  discretisation (seed 001's servo: wn = 50.54 rad/s, zeta = 0.5).

The controllers know none of it (they keep the nominal model). With no option set the
stage is the identity and the run is the foundation's to the last bit.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Annotated

import numpy as np
from pydantic import Field, PositiveFloat
from scipy.linalg import expm

from twin.config.strict import StrictModel

__all__ = ["SecondOrderConfig", "NotchConfig", "ActuatorConfig", "ActuatorStage"]


class SecondOrderConfig(StrictModel):
    omega_n: PositiveFloat = 50.54   # rad/s, seed 001 Section III.D (servo)
    zeta: PositiveFloat = 0.5        # seed 001 Section III.D


class NotchConfig(StrictModel):
    frequency_hz: PositiveFloat = 12.5   # seed 001: 12-13 Hz flapping frequency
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


class _Channel:
    def __init__(self, cfg: ActuatorConfig, T: float) -> None:
        self.n_delay = int(round(cfg.delay / T))
        self.notch = None
        if cfg.notch is not None:
            w0 = 2 * math.pi * cfg.notch.frequency_hz
            k = w0 / math.tan(w0 * T / 2)          # pre-warped bilinear transform
            b0, b1, b2 = k * k + w0 * w0, 2 * (w0 * w0 - k * k), k * k + w0 * w0
            a0, a1, a2 = k * k + k * w0 / cfg.notch.q + w0 * w0, 2 * (w0 * w0 - k * k), \
                k * k - k * w0 / cfg.notch.q + w0 * w0
            self.notch = (b0 / a0, b1 / a0, b2 / a0, a1 / a0, a2 / a0)
        self.so = None
        if cfg.second_order is not None:
            wn, z = cfg.second_order.omega_n, cfg.second_order.zeta
            M = np.zeros((3, 3))
            M[:2, :2] = [[0.0, 1.0], [-wn * wn, -2 * z * wn]]
            M[1, 2] = wn * wn
            E = expm(M * T)
            self.so = (tuple(map(float, E[0, :2])), tuple(map(float, E[1, :2])), float(E[0, 2]), float(E[1, 2]))
        self.reset(0.0)

    def reset(self, u0: float) -> None:
        self.buf = deque([u0] * self.n_delay)
        self.nx = [u0, u0, u0, u0]  # notch: x[k-1], x[k-2], y[k-1], y[k-2]
        self.z = [u0, 0.0]

    def step(self, u: float) -> float:
        if self.n_delay:
            self.buf.append(u)
            u = self.buf.popleft()
        if self.notch is not None:
            b0, b1, b2, a1, a2 = self.notch
            x1, x2, y1, y2 = self.nx
            y = b0 * u + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2
            self.nx = [u, x1, y, y1]
            u = y
        if self.so is not None:
            (p00, p01), (p10, p11), q0, q1 = self.so
            z0, z1 = self.z
            self.z = [p00 * z0 + p01 * z1 + q0 * u, p10 * z0 + p11 * z1 + q1 * u]
            u = z0  # the servo's position now; the input held from now on moves it by the next tick
        return u


class ActuatorStage:
    """Both motor channels (module docstring); ``step(a0, a1) -> (c0, c1)`` volts, clipped to +-v_max."""

    def __init__(self, cfg: ActuatorConfig, period: float, v_max: float) -> None:
        self.cfg = cfg
        self.v_max = float(v_max)
        self.channels = (_Channel(cfg, period), _Channel(cfg, period))

    def reset(self) -> None:
        for ch in self.channels:
            ch.reset(0.0)

    def step(self, a0: float, a1: float) -> tuple[float, float]:
        vm = self.v_max
        c0 = self.channels[0].step(a0)
        c1 = self.channels[1].step(a1)
        return min(max(c0, -vm), vm), min(max(c1, -vm), vm)
