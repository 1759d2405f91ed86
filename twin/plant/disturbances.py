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
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

__all__ = ["Sinusoid", "StepDisturbance", "Disturbance", "DisturbanceSet"]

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

    def value(self, t: float) -> float:
        return self.amplitude * math.sin(self.frequency * t + self.phase) + self.offset


@dataclass(frozen=True)
class StepDisturbance:
    axis: Axis
    channel: Channel
    time: float   # s
    value_after: float

    def value(self, t: float) -> float:
        return self.value_after if t >= self.time else 0.0


Disturbance = Sinusoid | StepDisturbance


class DisturbanceSet:
    """Sum of the profiles per (channel, axis): ``sample(t) -> (Vp, Vy, tau_pitch, tau_yaw)``."""

    _SLOT = {("voltage", "pitch"): 0, ("voltage", "yaw"): 1, ("torque", "pitch"): 2, ("torque", "yaw"): 3}

    def __init__(self, items: list[Disturbance]) -> None:
        self.items = list(items)
        self._slots = [(self._SLOT[(d.channel, d.axis)], d) for d in self.items]
        self.has_torque = any(d.channel == "torque" for d in self.items)

    def sample(self, t: float) -> list[float]:
        out = [0.0, 0.0, 0.0, 0.0]
        for slot, d in self._slots:
            out[slot] += d.value(t)
        return out
