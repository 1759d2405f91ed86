"""The frame shared by the per-axis laws of Park, Kim & Suk's study: state source, voltage map, anti-windup.

Each law of ``pd``, ``smc_barrier``, ``sta``, ``adaptive_sta`` and ``pi_observer_smc`` is
a per-axis :class:`AxisLaw` that turns the tracking errors ``e = x_angle - angle_d``,
``e' = x_rate - rate_d`` into the closed-loop error acceleration ``v`` (rad/s^2);
:class:`AxisLawController` asks the plant for ``a = v + angle_d''`` and turns the two
accelerations into volts with the same :class:`~controllers.voltage_map.VoltageMap` as
sta3 (``u = B_lower^-1 (a - A_lower x)``).

The state ``x`` comes from one of three sources (``observer`` in the scenario):

* ``none``: the measurements themselves -- encoder angles and the measured rates
  (the law sets ``rate_input = True`` and the twin passes ``y = (theta, psi, theta',
  psi')``, the rates with the scenario's rate-sensor noise); Park, Kim & Suk's baselines used the
  EKF's angles and rates the same way;
* ``p``: the per-axis proportional observer of :mod:`controllers.pi_observer`;
* ``pi``: the PI observer, eqs. (20)-(21), whose integral state gives ``h`` (eq. 42).

As in Park, Kim & Suk, the sliding variable of an observer-based law is computed on the
estimate (eq. 26) and the observer is fed with the command (clipped to the amplifier
limit), not with the unknown actuator output: the discontinuous control acts in the
observer loop, which has no actuator lag.

Anti-windup: while either commanded voltage exceeds ``v_max`` the laws' integral and
adaptive states are frozen (conditional integration, as sta3).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal, Protocol

import numpy as np

from controllers import kernels as k
from controllers.base import Reference
from controllers.linear_model import LinearModel
from controllers.pi_observer import AxisObserverPair
from controllers.voltage_map import VoltageMap

__all__ = ["AxisLaw", "AxisLawController", "ObserverKind"]

ObserverKind = Literal["none", "p", "pi"]


class AxisLaw(Protocol):
    """One axis of a law (a :class:`~controllers.base.KernelBlock` of one of the kernels' law kinds):
    ``v = law.output(e, e_rate)`` then ``law.advance(T, frozen)``."""

    kind: float                  # controllers.kernels.LAW_*
    names: tuple[str, ...]       # per-axis signal names, first the sliding variable
    sliding: str                 # the name (in ``names``) of the sliding variable

    def bind(self, a, par_at: int, state_at: int) -> None: ...

    def reset(self) -> None: ...

    def output(self, e: float, e_rate: float) -> float: ...

    def advance(self, period: float, frozen: bool) -> None: ...

    def signals(self) -> tuple[float, ...]: ...


_OBSERVER_KINDS = {"none": k.OBS_NONE, "p": k.OBS_P, "pi": k.OBS_PI}


class AxisLawController:
    """Two :class:`AxisLaw` objects, a state source and the voltage map (module docstring).

    One tick is :func:`controllers.kernels.axis_frame_update` on the controller's array
    ``IO block | voltage map | the kernels' axis-frame parameters | its state``; the laws,
    the observers and the voltage map work on their parts of it.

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

    VM, PAR = k.IO_SIZE, k.IO_SIZE + k.VMAP_SIZE
    ST = PAR + k.AX_PAR_SIZE
    """Bases of the voltage map, the parameters and the state in the array (the IO block at 0)."""

    def __init__(self, model: LinearModel, laws: Sequence[AxisLaw], *, observer: ObserverKind = "none",
                 poles: str | Sequence[float] = "fast", h_feedback: bool = False, period: float,
                 v_max: float, x0: Sequence[float] = (0.0, 0.0, 0.0, 0.0), voltage_map: str = "full") -> None:
        if observer not in _OBSERVER_KINDS:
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
        self.a = a = np.zeros(self.ST + k.AX_STATE_SIZE)
        a[self.VM:self.VM + k.VMAP_SIZE] = self.voltage_map.packed
        par, st = self.PAR, self.ST
        bl = model.input_block
        a[par + k.AX_B:par + k.AX_B + 4] = np.ravel(bl)
        a[par + k.AX_BINV:par + k.AX_BINV + 4] = np.ravel(np.linalg.inv(bl))
        if self.observer is not None:
            self.observer.bind(a, par + k.AX_OBS, st + k.AX_Z)
        for i, law in enumerate(self.laws):
            law.bind(a, par + k.AX_LAW + i * k.AX_LAW_STRIDE, st + k.AX_LS + i * k.AX_LS_STRIDE)
        a[par + k.AX_FLAGS:par + k.AX_FLAGS + 4] = [_OBSERVER_KINDS[observer], self.laws[0].kind,
                                                    self.laws[1].kind, 1.0 if h_feedback else 0.0]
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
        a, st = self.a, self.ST
        a[st + k.AX_V:st + k.AX_V + 2] = 0.0
        a[st + k.AX_H:st + k.AX_H + 2] = 0.0
        x = [0.0] * 4 if self.observer is None else self.observer.x
        sig = [*x, 0.0, 0.0, 0.0, 0.0, *self.laws[0].signals(), *self.laws[1].signals()]
        a[k.IO_SIG:k.IO_SIG + len(sig)] = sig

    @property
    def v(self) -> list[float]:
        return self.a[self.ST + k.AX_V:self.ST + k.AX_V + 2].tolist()

    @property
    def h(self) -> tuple[float, float]:
        return tuple(self.a[self.ST + k.AX_H:self.ST + k.AX_H + 2].tolist())

    def kernel_params(self) -> tuple[float, ...]:
        """The law's parameters as the tick's kernel takes them."""
        return tuple(self.a[self.PAR:self.ST].tolist())

    def kernel_state(self) -> tuple[float, ...]:
        """The law's state now (its initial state after :meth:`reset`)."""
        return tuple(self.a[self.ST:].tolist())

    def update(self, t: float, y: tuple[float, ...], r: Reference) -> tuple[float, float]:
        a = self.a
        n = 4 if self.observer is None else 2
        a[k.IO_Y:k.IO_Y + n] = y[:n]
        a[k.IO_R:k.IO_R + 6] = r
        u0, u1 = k.axis_frame_update(a, self.PAR, self.ST, 0, self.VM, self.period, self.v_max)
        return float(u0), float(u1)

    def signals(self) -> tuple[float, ...]:
        return tuple(self.a[k.IO_SIG:k.IO_SIG + len(self.signal_names)].tolist())
