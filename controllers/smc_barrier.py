"""Sliding mode control with the two-phase barrier-function gain, Park, Kim & Suk.

Per axis, on the tracking error ``e = angle - angle_d`` of the law's state (measured,
or the estimate of a P/PI observer, eq. 26: ``s_hat = F x_hat``)::

    s = e' + lam e                                                     (26)
    v = -lam e' - M(s) sign(s)                                         (42)

(``-lam e'`` is the equivalent control of the nominal model: the voltage map already
cancels A's known terms, so on the model ``s' = v + lam e'``; eq. 42's ``+ h`` is added in
volts by :class:`~controllers.axis_law.AxisLawController` when the PI observer is used.)

The gain has two phases, eq. (43) (barrier function of Obeid, Fridman, Laghrouche &
Harmouche, "Barrier function-based adaptive sliding mode control", Automatica 2018)::

    M = Ma,   Ma' = Mbar |s|                       for 0 < t <= tbar   (adapt: s, Obeid et al.)
              Ma' = Mbar |s'|                                          (adapt: s_rate, Park, Kim & Suk as printed)
    M = Mb = Mscale |s| / (eps - |s|)              for t >= tbar

``tbar`` is the first time ``|s| <= eps/2`` (Park, Kim & Suk: "the sliding manifold reaches a
small neighborhood of zero, specifically within eps/2"). Park, Kim & Suk prints the reaching
law on ``|s'|``; from M(0) = 0 and a start off the surface with s not moving (e.g. at rest
with an angle error) that gain never grows and the law stalls off the surface. Obeid et
al.'s law, which Park, Kim & Suk cites, grows the gain with ``|s|`` itself, so M increases for as
long as |s| > eps/2 and the surface is reached from any start (once M exceeds the
disturbance). The default is Obeid's (``adapt: s``, Mbar in 1/s^2); ``adapt: s_rate`` keeps
the printed form (Mbar dimensionless, ``s'`` the backward difference of s over one
controller period). Eq. (43) is dimensionless; ``Mscale``
(rad/s^2) gives Mb the unit of v (Park, Kim & Suk's input is a normalised deflection, i.e.
``Mscale = 1`` in its units). Near ``s = 0`` the barrier acts like a boundary layer of
slope ``Mscale / eps`` (no chattering); the barrier is infinite at ``|s| = eps``, so
the twin caps M at ``m_max`` (rad/s^2) in both phases (if |s| leaves the band, e.g.
after a reference step, M = m_max: a saturated reaching law). Ma is frozen while the
motors saturate (anti-windup).

Sliding region eps (rad/s): Park, Kim & Suk Table II uses classical : super-twisting : proposed
= 2 : 4 : 1 (pitch 5, 10, 2.5). The twin keeps these ratios on the Aero 2's scale (see
the config defaults: classical 0.1 rad/s, adaptive STA band mu 0.2, proposed 0.05).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

from controllers import kernels
from controllers.base import KernelBlock, check_gains, state_slot

__all__ = ["BarrierGains", "BarrierGain", "BarrierSMCAxis", "ADAPT_ON"]

ADAPT_ON = ("s", "s_rate")
"""What the reaching-phase gain integrates: |s| (Obeid et al. 2018) or |s'| (Park, Kim & Suk as printed)."""


@dataclass(frozen=True)
class BarrierGains:
    """One axis.

    Attributes:
        lam: manifold slope, 1/s.
        eps: sliding region, rad/s.
        m_bar: adaptation speed of phase a: Ma' = m_bar |s| (``adapt = "s"``, 1/s^2) or
            Ma' = m_bar |s'| (``adapt = "s_rate"``, dimensionless).
        m0: initial Ma, rad/s^2.
        m_scale: Mscale of phase b, rad/s^2.
        m_max: cap on M, rad/s^2.
    """

    lam: float = 1.5
    eps: float = 0.1
    m_bar: float = 1.0
    m0: float = 0.0
    m_scale: float = 1.0
    m_max: float = 0.5
    adapt: Literal["s", "s_rate"] = "s"

    POSITIVE: ClassVar[tuple[str, ...]] = ("lam", "eps", "m_scale", "m_max")
    NONNEGATIVE: ClassVar[tuple[str, ...]] = ("m_bar", "m0")

    def __post_init__(self) -> None:
        check_gains(self)
        if self.adapt not in ADAPT_ON:
            raise ValueError(f"adapt: expected one of {ADAPT_ON}, got {self.adapt!r}")


class BarrierGain(KernelBlock):
    """The two-phase gain M(s) of eq. (43) (module docstring); ``phase`` is 0 (a) or 1 (b).

    :func:`controllers.kernels.barrier_gain` and ``barrier_gain_advance`` on the block
    ``lam eps m_bar m_scale m_max adapt | s M phase Ma s_prev has_prev`` (``lam``: the manifold
    slope of the law that uses the gain, unused by the gain itself; ``adapt``: one of
    :data:`ADAPT_ON`).
    """

    def __init__(self, eps: float, m_bar: float, m0: float, m_scale: float, m_max: float,
                 adapt: str = "s", *, lam: float = 0.0) -> None:
        self.eps, self.m_bar, self.m0, self.m_scale, self.m_max = eps, m_bar, m0, m_scale, m_max
        on = {"s": kernels.ADAPT_S, "s_rate": kernels.ADAPT_S_RATE}[adapt]
        self._own((lam, eps, m_bar, m_scale, m_max, on), (0.0, min(m0, m_max), 0.0, m0, 0.0, 0.0))

    M = state_slot(1, "The gain M (rad/s^2) of the last value().")
    Ma = state_slot(3, "Phase a's gain Ma (rad/s^2).")

    @property
    def phase(self) -> int:
        return int(self.a[self.state_at + 2])

    def value(self, s: float) -> float:
        """M for the current s (switches to phase b the first time |s| <= eps/2)."""
        self.a[self.state_at] = s
        return float(kernels.barrier_gain(self.a, self.par_at, self.state_at, s))

    def advance(self, period: float, frozen: bool) -> None:
        """Integrate Ma' = m_bar |s| (or m_bar |s'|) over one period (not while frozen, not in phase b)."""
        kernels.barrier_gain_advance(self.a, self.par_at, self.state_at, period, frozen)


class BarrierSMCAxis(BarrierGain):
    """One axis of eq. (42) with the barrier gain of eq. (43) (module docstring):
    :func:`controllers.kernels.barrier_output`; the axis is its gain's block, with ``lam``."""

    kind = kernels.LAW_BARRIER
    names = ("s", "M", "phase")
    sliding = "s"

    def __init__(self, gains: BarrierGains) -> None:
        self.g = gains
        super().__init__(gains.eps, gains.m_bar, gains.m0, gains.m_scale, gains.m_max, gains.adapt, lam=gains.lam)

    @property
    def gain(self) -> BarrierGain:
        return self

    s = state_slot(0, "The sliding variable s = e' + lam e (rad/s).")

    def output(self, e: float, e_rate: float) -> float:
        return kernels.barrier_output(self.a, self.par_at, self.state_at, e, e_rate)

    def signals(self) -> tuple[float, ...]:
        return (self.s, self.M, float(self.phase))
