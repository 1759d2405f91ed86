"""The frame shared by the per-axis laws of seed 001's study: state source, voltage map, anti-windup.

Each law of ``pd``, ``smc_barrier``, ``sta``, ``adaptive_sta`` and ``pi_observer_smc`` is
a per-axis :class:`AxisLaw` that turns the tracking errors ``e = x_angle - angle_d``,
``e' = x_rate - rate_d`` into the closed-loop error acceleration ``v`` (rad/s^2);
:class:`AxisLawController` asks the plant for ``a = v + angle_d''`` and turns the two
accelerations into volts with the same :class:`~controllers.voltage_map.VoltageMap` as
sta3 (``u = B_lower^-1 (a - A_lower x)``).

The state ``x`` comes from one of three sources (``observer`` in the scenario):

* ``none``: the measurements themselves -- encoder angles and the measured rates
  (the law sets ``rate_input = True`` and the twin passes ``y = (theta, psi, theta',
  psi')``, the rates with the scenario's rate-sensor noise); seed 001's baselines used the
  EKF's angles and rates the same way;
* ``p``: the per-axis proportional observer of :mod:`controllers.pi_observer`;
* ``pi``: the PI observer, eqs. (20)-(21), whose integral state gives ``h`` (eq. 42).

As in seed 001, the sliding variable of an observer-based law is computed on the
estimate (eq. 26) and the observer is fed with the command (clipped to the amplifier
limit), not with the unknown actuator output: the discontinuous control acts in the
observer loop, which has no actuator lag.

Anti-windup: while either commanded voltage exceeds ``v_max`` the laws' integral and
adaptive states are frozen (conditional integration, as sta3).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal, Protocol

from controllers.base import Reference
from controllers.linear_model import LinearModel
from controllers.pi_observer import AxisObserverPair
from controllers.voltage_map import VoltageMap

__all__ = ["AxisLaw", "AxisLawController", "ObserverKind"]

ObserverKind = Literal["none", "p", "pi"]


class AxisLaw(Protocol):
    """One axis of a law: ``v = law.output(e, e_rate)`` then ``law.advance(T, frozen)``."""

    names: tuple[str, ...]       # per-axis signal names, first the sliding variable
    sliding: str                 # the name (in ``names``) of the sliding variable

    def reset(self) -> None: ...

    def output(self, e: float, e_rate: float) -> float: ...

    def advance(self, period: float, frozen: bool) -> None: ...

    def signals(self) -> tuple[float, ...]: ...


class AxisLawController:
    """Two :class:`AxisLaw` objects, a state source and the voltage map (module docstring).

    Args:
        model: the nominal linear plant (the controller never sees the perturbed one).
        laws: (pitch, yaw) laws.
        observer: ``none`` | ``p`` | ``pi``.
        poles: per-axis observer poles: a set name of :data:`controllers.pi_observer.POLE_SETS`
            or a list (3 for ``pi``, 2 for ``p``).
        h_feedback: add eq. (42)'s h (PI observer only).
        period: controller period, s.
        v_max: amplifier limit, V.
        x0: initial estimate.
        voltage_map: ``full`` or ``decoupled`` (:mod:`controllers.voltage_map`).
    """

    def __init__(self, model: LinearModel, laws: Sequence[AxisLaw], *, observer: ObserverKind = "none",
                 poles: str | Sequence[float] = "fast", h_feedback: bool = False, period: float,
                 v_max: float, x0: Sequence[float] = (0.0, 0.0, 0.0, 0.0), voltage_map: str = "full") -> None:
        if observer not in ("none", "p", "pi"):
            raise ValueError(f"observer: expected 'none', 'p' or 'pi', got {observer!r}")
        if h_feedback and observer != "pi":
            raise ValueError("h_feedback needs the PI observer (observer: pi)")
        self.laws = tuple(laws)
        self.observer_kind = observer
        self.observer = None if observer == "none" else AxisObserverPair(
            model, poles, integral=observer == "pi", period=period, x0=x0)
        self.rate_input = observer == "none"
        self.h_feedback = h_feedback
        self.voltage_map = VoltageMap(model, voltage_map)
        self.period = float(period)
        self.v_max = float(v_max)
        per_axis = []
        for axis, law in zip(("pitch", "yaw"), self.laws):
            per_axis += [f"{n}.{axis}" for n in law.names]
        self.signal_names = ("xhat.pitch", "xhat.yaw", "xhat.pitch_rate", "xhat.yaw_rate",
                             "v.pitch", "v.yaw", "h.pitch", "h.yaw", *per_axis)
        self.sliding_names = tuple(f"{law.sliding}.{axis}" for axis, law in zip(("pitch", "yaw"), self.laws))
        self.reset()

    def reset(self) -> None:
        if self.observer is not None:
            self.observer.reset()
        for law in self.laws:
            law.reset()
        self.v = [0.0, 0.0]
        self.h = (0.0, 0.0)
        self._x_used = [0.0, 0.0, 0.0, 0.0] if self.observer is None else self.observer.x

    def update(self, t: float, y: tuple[float, ...], r: Reference) -> tuple[float, float]:
        obs = self.observer
        x = self._x_used = [y[0], y[1], y[2], y[3]] if obs is None else obs.x
        v = self.v
        for axis in (0, 1):
            v[axis] = self.laws[axis].output(x[axis] - r[axis], x[axis + 2] - r[axis + 2])
        u0, u1 = self.voltage_map.volts(v[0] + r[4], v[1] + r[5], x)
        if self.h_feedback:
            self.h = obs.h_volts()
            u0 += self.h[0]
            u1 += self.h[1]
        vm = self.v_max
        frozen = not (-vm <= u0 <= vm and -vm <= u1 <= vm)
        T = self.period
        for law in self.laws:
            law.advance(T, frozen)
        if obs is not None:
            obs.step(min(max(u0, -vm), vm), min(max(u1, -vm), vm), y[0], y[1])
        return u0, u1

    def signals(self) -> tuple[float, ...]:
        x = self._x_used
        p, q = self.laws
        return (x[0], x[1], x[2], x[3], self.v[0], self.v[1], self.h[0], self.h[1],
                *p.signals(), *q.signals())
