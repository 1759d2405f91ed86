"""The observation of every Aero 2 environment, and of a policy run in a scenario.

Built from the encoder angles, the references, the previous action and (optionally) the
Luenberger estimate (:class:`Estimates`) by :func:`observation`; :func:`command` turns an
action into volts. The environments (:mod:`twin.envs.core`) and
:class:`controllers.policy.PolicyController` call these same functions.

Entries (float, in this order; :data:`OBSERVATION_NAMES`), each clipped to its bound
(:data:`OBSERVATION_BOUNDS`; the Box of the Gymnasium spaces):

=====  ======================  =======  =====  =====================================
index  name                    unit     bound  source
=====  ======================  =======  =====  =====================================
0, 1   pitch, yaw              rad      2 pi   encoders (quantized, noisy), joints
                                               ``pitch``, ``yaw``
2, 3   pitch_rate, yaw_rate    rad/s    200    backward difference of the encoder
                                               angles over T
4, 5   ref_pitch, ref_yaw      rad      2 pi   the task's references at this tick
6, 7   ref_pitch_rate, ...     rad/s    200    their rates
8, 9   last_front, last_back   1        1      the previous action (the motors lag it
                                               by 0.155 s)
10-13  xhat (optional)         rad,     2 pi,  Luenberger estimate [theta, psi, theta',
                               rad/s    200    psi'], eqs. (5)-(7) of Fellag & Belhocine, exact at
                                               T, fed with the clipped command and the
                                               encoder angles
=====  ======================  =======  =====  =====================================

Both joints turn freely, so the bounds are a choice, not physics: one turn for the angles
(a run that leaves it has crashed or run away, and the reward still sees the true angle),
and 200 rad/s for the rates, above the terminal rates at full voltage (K v_max / D: 38 rad/s
pitch, 77 rad/s yaw on the fellag2024 set, about 1.5 x that at +-20 % uncertainty). The
clip is part of :func:`observation`, which a policy in a scenario run
(:mod:`controllers.policy`) sees too.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.kernels import luenberger_step
from controllers.luenberger import LuenbergerObserver

__all__ = ["OBSERVATION_NAMES", "ESTIMATE_NAMES", "OBSERVATION_BOUNDS", "ANGLE_BOUND_RAD", "RATE_BOUND_RAD_S",
           "observation", "Estimates", "command"]

OBSERVATION_NAMES = ("pitch", "yaw", "pitch_rate", "yaw_rate", "ref_pitch", "ref_yaw", "ref_pitch_rate",
                     "ref_yaw_rate", "last_front", "last_back")
ESTIMATE_NAMES = ("xhat_pitch", "xhat_yaw", "xhat_pitch_rate", "xhat_yaw_rate")
ANGLE_BOUND_RAD, RATE_BOUND_RAD_S = 2 * math.pi, 200.0
OBSERVATION_BOUNDS = np.array([ANGLE_BOUND_RAD] * 2 + [RATE_BOUND_RAD_S] * 2 + [ANGLE_BOUND_RAD] * 2
                              + [RATE_BOUND_RAD_S] * 2 + [1.0] * 2 + [ANGLE_BOUND_RAD] * 2 + [RATE_BOUND_RAD_S] * 2)
"""|entry| of the 14 observation entries (module docstring; the first 10 without the observer)."""
_LOWER = -OBSERVATION_BOUNDS


def command(action: np.ndarray, v_max: float) -> tuple[np.ndarray, np.ndarray]:
    """(a, u): the action clipped to [-1, 1] and the motor voltages it asks for, ``u = v_max a`` (V,
    within +-v_max; the disturbance volts are added and the sum limited by the tick)."""
    a = np.minimum(np.maximum(np.asarray(action, dtype=float), -1.0), 1.0)
    return a, a * v_max


class Estimates:
    """The Luenberger estimates of N environments (or of one policy in a scenario run), eqs. (5)-(7)
    of Fellag & Belhocine, exact at the control period: one copy of ``observer``'s block per row,
    each advanced by :func:`controllers.kernels.luenberger_step` (the 3-STA's observer step).

    Args:
        observer: the observer of the nominal linear model at the control period.
        n: rows.
    """

    def __init__(self, observer: LuenbergerObserver, n: int) -> None:
        self._p, self._x = observer.par_at, observer.state_at
        self.blocks = np.tile(observer.a, (n, 1))
        self._rows = [memoryview(row) for row in self.blocks]  # a Python float per element read

    @property
    def xhat(self) -> np.ndarray:
        """(N, 4) estimates [theta, psi, theta', psi'] (rad, rad/s): a view."""
        return self.blocks[:, self._x:self._x + 4]

    def start(self, i: int, y0: float, y1: float) -> None:
        """Row i's estimate at the first tick: the measured angles, zero rates."""
        self.blocks[i, self._x:self._x + 4] = (y0, y1, 0.0, 0.0)

    def step(self, i: int, u0: float, u1: float, y0: float, y1: float) -> None:
        """Row i's estimate of the next tick from the applied command (V, within +-v_max) and angles (rad)."""
        p = self._p
        luenberger_step(self._rows[i], p, p + 16, p + 24, self._x, u0, u1, y0, y1)

    def step_rows(self, rows, u: np.ndarray, y: np.ndarray) -> None:
        """:meth:`step` of the rows ``rows`` (a slice or indices) at once, from (n, 2) commands and angles:
        the same function on one numpy array per block slot (each slot's n values), so every
        estimate gets the IEEE operations of :meth:`step` in the same order, to the last bit."""
        slots = list(self.blocks[rows].T)  # a list: the function rebinds a slot, it never writes into one
        p = self._p
        luenberger_step(slots, p, p + 16, p + 24, self._x, u[:, 0], u[:, 1], y[:, 0], y[:, 1])
        self.blocks[rows, self._x:self._x + 4] = np.array(slots[self._x:self._x + 4]).T


def observation(y: np.ndarray, y_prev: np.ndarray, ref: np.ndarray, last_action: np.ndarray,
                xhat: np.ndarray | None, period: float) -> np.ndarray:
    """The (N, 10) or (N, 14) observation rows (module docstring) from (N, 2) angles, the
    previous angles, (N, >= 4) reference rows (pitch, yaw, pitch rate, yaw rate, ...), the
    previous action and the estimate, each entry clipped to its bound."""
    parts = [y, (y - y_prev) / period, ref[:, :4], last_action]
    if xhat is not None:
        parts.append(xhat)
    obs = np.concatenate(parts, axis=1)
    n = obs.shape[1]
    np.maximum(obs, _LOWER[:n], out=obs)
    return np.minimum(obs, OBSERVATION_BOUNDS[:n], out=obs)
