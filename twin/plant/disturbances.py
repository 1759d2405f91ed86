"""Additive disturbance profiles, per axis, on the motor voltage (V) or as a joint torque (N m).

* ``sinusoid``: ``amplitude sin(omega t + phase) + offset`` (scenario keys ``omega_rad_s``, ``phase_rad``);
  eq. (14) of Fellag & Belhocine (2024) is two of these:
  ``d_theta = 0.2 sin t + 0.5`` and ``d_psi = 0.2 sin t - 1``. The paper gives no unit;
  the shipped scenarios apply them to the motor voltages (V).
* ``step``: ``value`` from ``time`` on (0 before).

Channel ``voltage`` adds to the command of the motor that drives the axis (pitch ->
front motor Vp, yaw -> back motor Vy) *before* the amplifier's saturation; channel
``torque`` adds a generalized force on the axis' hinge (``qfrc_applied``). Disturbances
are sampled at the control ticks and held in between.

One source for both simulation backends: a set packs into :data:`DIST_SIZE`-slot rows
(:meth:`DisturbanceSet.pack`) and :func:`disturbance_sum` evaluates them with scalar
arithmetic (``twin.sim.kernels`` compiles it); ``DisturbanceSet.sample`` calls it too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

__all__ = ["Sinusoid", "StepDisturbance", "Disturbance", "DisturbanceSet", "disturbance_sum", "DIST_SIZE",
           "SLOTS"]

DIST_SIZE = 8
"""Slots of one packed disturbance: kind (1 sinusoid, 2 step), output slot, parameters."""
SLOTS = {("voltage", "pitch"): 0, ("voltage", "yaw"): 1, ("torque", "pitch"): 2, ("torque", "yaw"): 3}
"""Output slot of each (channel, axis): front/back motor volts, pitch/yaw hinge torque."""

Axis = Literal["pitch", "yaw"]
Channel = Literal["voltage", "torque"]


@dataclass(frozen=True)
class Sinusoid:
    axis: Axis
    channel: Channel
    amplitude: float
    frequency: float  # rad/s
    phase: float = 0.0  # rad
    offset: float = 0.0

    def pack(self) -> list[float]:
        return [1.0, SLOTS[(self.channel, self.axis)], self.amplitude, self.frequency, self.phase, self.offset,
                0.0, 0.0]


@dataclass(frozen=True)
class StepDisturbance:
    axis: Axis
    channel: Channel
    time: float   # s
    value_after: float

    def pack(self) -> list[float]:
        return [2.0, SLOTS[(self.channel, self.axis)], self.time, self.value_after, 0.0, 0.0, 0.0, 0.0]


Disturbance = Sinusoid | StepDisturbance


def _value(a, b: int, t: float) -> float:
    """The packed disturbance at ``a[b:b + DIST_SIZE]`` at time t (s)."""
    if a[b] == 1.0:  # amplitude sin(omega t + phase) + offset
        return a[b + 2] * math.sin(a[b + 3] * t + a[b + 4]) + a[b + 5]
    return a[b + 3] if t >= a[b + 2] else 0.0  # step: value from time on


def disturbance_sum(a, base: int, n: int, t: float) -> tuple[float, float, float, float]:
    """Sum of the ``n`` packed disturbances at ``a[base:]`` per slot: (Vp, Vy, tau_pitch, tau_yaw)."""
    d0, d1, d2, d3 = 0.0, 0.0, 0.0, 0.0
    for j in range(n):
        b = base + DIST_SIZE * j
        v = _value(a, b, t)
        slot = a[b + 1]
        if slot == 0.0:
            d0 += v
        elif slot == 1.0:
            d1 += v
        elif slot == 2.0:
            d2 += v
        else:
            d3 += v
    return d0, d1, d2, d3


class DisturbanceSet:
    """Sum of the profiles per (channel, axis): ``sample(t) -> (Vp, Vy, tau_pitch, tau_yaw)``."""

    def __init__(self, items: list[Disturbance]) -> None:
        self.items = list(items)
        self.has_torque = any(d.channel == "torque" for d in self.items)
        self._packed = np.array(self.pack(), dtype=float)

    def pack(self) -> list[float]:
        """The items' packed rows, one after the other."""
        return [v for d in self.items for v in d.pack()]

    def sample(self, t: float) -> list[float]:
        return list(disturbance_sum(self._packed, 0, len(self.items), t))
