"""The controller interface shared by every law of the twin.

A controller is a plain Python object (no MuJoCo) called once per control tick:

* ``reset()`` returns it to its initial state;
* ``update(t, y, r) -> (Vp, Vy)`` takes the time (s), the measured angles
  ``y = (theta, psi)`` (rad) and the reference sample
  ``r = (theta_d, psi_d, theta_d', psi_d', theta_d'', psi_d'')`` (rad, rad/s, rad/s^2) and
  returns the two motor voltages (V) *before* the plant's saturation;
* ``signal_names`` / ``signals()`` name and return the internal signals to log
  (estimates ``xhat.*``, sliding variables ``phi.*``, integral states ``P.*``, gains).

Scalars are Python floats: at 1 kHz the per-tick cost of small numpy arrays would
dominate the physics step.
"""

from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

__all__ = ["Controller", "Reference", "sign", "check_gains"]

Reference = tuple[float, float, float, float, float, float]
"""(theta_d, psi_d, theta_d', psi_d', theta_d'', psi_d''): rad, rad/s, rad/s^2."""


@runtime_checkable
class Controller(Protocol):
    """What the twin's runtime calls; see the module docstring."""

    signal_names: tuple[str, ...]
    sliding_names: tuple[str, ...]

    def reset(self) -> None: ...

    def update(self, t: float, y: tuple[float, float], r: Reference) -> tuple[float, float]: ...

    def signals(self) -> tuple[float, ...]: ...


def sign(x: float) -> float:
    """sign(x) with sign(0) = 0."""
    return float((x > 0.0) - (x < 0.0))


def check_gains(obj: object, *, positive: tuple[str, ...] = (), nonnegative: tuple[str, ...] = ()) -> None:
    """Raise ``ValueError`` naming the first attribute of ``obj`` that is not a finite number
    > 0 (``positive``) or >= 0 (``nonnegative``): the check every gain dataclass runs."""
    for names, ok, what in ((positive, lambda v: v > 0, "a positive finite number"),
                            (nonnegative, lambda v: v >= 0, "a finite number >= 0")):
        for name in names:
            value = getattr(obj, name)
            if not (math.isfinite(value) and ok(value)):
                raise ValueError(f"{name}: expected {what}, got {value!r}")
