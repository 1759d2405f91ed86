"""The controller interface shared by every law of the twin.

A controller is a plain Python object (no MuJoCo) called once per control tick:

* ``reset()`` returns it to its initial state;
* ``update(t, y, r) -> (Vp, Vy)`` takes the time (s), the measured angles
  ``y = (theta, psi)`` (rad) and the reference sample
  ``r = (theta_d, psi_d, theta_d', psi_d', theta_d'', psi_d'')`` (rad, rad/s, rad/s^2) and
  returns the two motor voltages (V) *before* the plant's saturation;
* ``signal_names`` / ``signals()`` name and return the internal signals to log
  (estimates ``xhat.*``, sliding variables ``phi.*``, integral states ``P.*``, gains).

The built-in laws are written once, as the plain functions of :mod:`controllers.kernels`
over one flat array (what the twin compiles for its tick); their classes keep their
numbers in such an array (:class:`KernelBlock`) and call those functions.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np

from controllers.kernels import sign

__all__ = ["Controller", "Reference", "KernelBlock", "state_slot", "sign", "check_gains"]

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


def state_slot(i: int, doc: str) -> property:
    """A read-only property of a :class:`KernelBlock`: its state slot ``i`` (a float)."""
    return property(lambda self: float(self.a[self.state_at + i]), doc=doc)


class KernelBlock:
    """Parameters and state of a law piece, at ``a[par_at:]`` and ``a[state_at:]`` of a flat float64 array ``a``
    in the layout of its functions in :mod:`controllers.kernels`, which the piece's methods call.

    A piece owns its array until a controller gathers its pieces into one (:meth:`bind`: the
    values are copied there and the piece works on them in place), as the kernel runs them.
    """

    def _own(self, params: Sequence[float], state: Sequence[float]) -> None:
        self.initial_state = tuple(float(v) for v in state)
        self.a = np.array([*params, *state], dtype=float)
        self.par_at, self.state_at = 0, len(params)
        self.n_params, self.n_state = len(params), len(state)

    def bind(self, a: np.ndarray, par_at: int, state_at: int) -> None:
        """Move the parameters to ``a[par_at:]`` and the state to ``a[state_at:]``; work there from now on."""
        a[par_at:par_at + self.n_params] = self.params()
        a[state_at:state_at + self.n_state] = self.state()
        self.a, self.par_at, self.state_at = a, par_at, state_at

    def reset(self) -> None:
        self.a[self.state_at:self.state_at + self.n_state] = self.initial_state

    def params(self) -> tuple[float, ...]:
        return tuple(self.a[self.par_at:self.par_at + self.n_params].tolist())

    def state(self) -> tuple[float, ...]:
        return tuple(self.a[self.state_at:self.state_at + self.n_state].tolist())


def check_gains(obj: object) -> None:
    """Raise ``ValueError`` naming the first attribute of ``obj`` that is not a finite number
    > 0 (listed in its class's ``POSITIVE``) or >= 0 (``NONNEGATIVE``): the check every gain
    dataclass runs, and the bounds the scenario reference lists (twin.config.bounds)."""
    for names, ok, what in ((getattr(obj, "POSITIVE", ()), lambda v: v > 0, "a positive finite number"),
                            (getattr(obj, "NONNEGATIVE", ()), lambda v: v >= 0, "a finite number >= 0")):
        for name in names:
            value = getattr(obj, name)
            if not (math.isfinite(value) and ok(value)):
                raise ValueError(f"{name}: expected {what}, got {value!r}")
