"""Adaptive-gain super-twisting control, Shtessel, Taleb & Plestan (2012).

Y. Shtessel, M. Taleb, F. Plestan, "A novel adaptive-gain supertwisting sliding mode
controller: methodology and application", Automatica 48(5):759-769, 2012. Seed 001
compares an "Adaptive Super-Twisting SMC" (its ref. [21], not in the extracted text);
this is the published law the twin implements in its place.

Per axis, on ``s = e' + lam e``::

    v     = -lam e' - alpha |s|^(1/2) sign(s) + w                    (the STA)
    w'    = -beta sign(s)
    alpha' = omega1 sqrt(gamma1 / 2) sign(|s| - mu)   if alpha > alpha_min
           = eta                                      if alpha <= alpha_min
    beta  = 2 eps_b alpha + lambda_b + 4 eps_b^2

(the gain-adaptation law of the paper's Section 3, with its eps, lambda named eps_b,
lambda_b here)

The gains grow while |s| is outside the band mu (the sliding region) and shrink inside
it, so they stay near the smallest values that keep the sliding mode. alpha is kept in
[alpha_min, alpha_max] and frozen while the motors saturate (anti-windup); w as well.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from controllers.base import check_gains, sign

__all__ = ["AdaptiveStaGains", "AdaptiveStaAxis"]


@dataclass(frozen=True)
class AdaptiveStaGains:
    """One axis (units with s in rad/s: alpha rad^(1/2)/s^(3/2), beta rad/s^3)."""

    lam: float
    mu: float
    alpha0: float
    alpha_min: float = 0.01
    alpha_max: float = 5.0
    omega1: float = 1.0
    gamma1: float = 2.0
    eps_b: float = 0.5
    lambda_b: float = 0.01
    eta: float = 0.1

    def __post_init__(self) -> None:
        check_gains(self, positive=("lam", "mu", "alpha0", "alpha_min", "alpha_max", "omega1", "gamma1",
                                    "eps_b", "eta"), nonnegative=("lambda_b",))
        if not self.alpha_min <= self.alpha0 <= self.alpha_max:
            raise ValueError("alpha0: expected alpha_min <= alpha0 <= alpha_max")


class AdaptiveStaAxis:
    """One axis of the adaptive STA (module docstring)."""

    names = ("s", "w", "alpha", "beta")
    sliding = "s"

    def __init__(self, gains: AdaptiveStaGains) -> None:
        self.g = gains
        self._rate = gains.omega1 * math.sqrt(gains.gamma1 / 2.0)
        self.reset()

    def reset(self) -> None:
        self.s = 0.0
        self.w = 0.0
        self.alpha = self.g.alpha0

    @property
    def beta(self) -> float:
        g = self.g
        return 2.0 * g.eps_b * self.alpha + g.lambda_b + 4.0 * g.eps_b ** 2

    def output(self, e: float, e_rate: float) -> float:
        g = self.g
        s = self.s = e_rate + g.lam * e
        return -g.lam * e_rate - self.alpha * math.copysign(math.sqrt(abs(s)), s) + self.w

    def advance(self, period: float, frozen: bool) -> None:
        if frozen:
            return
        g = self.g
        self.w -= self.beta * sign(self.s) * period
        if self.alpha > g.alpha_min:
            da = self._rate * sign(abs(self.s) - g.mu)
        else:
            da = g.eta
        self.alpha = min(max(self.alpha + da * period, g.alpha_min), g.alpha_max)

    def signals(self) -> tuple[float, ...]:
        return (self.s, self.w, self.alpha, self.beta)
