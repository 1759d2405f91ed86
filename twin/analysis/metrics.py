"""Run metrics (metrics.json), computed online from the recorded rows as the run goes.

All errors in degrees at the edges (``*_deg``); volts for inputs.

* ``rmse_deg``, ``max_abs_error_deg``: tracking error true - reference per axis, over
  ``t >= settle_window_s`` (named in the file).
* ``control_effort``: {front, back}: sqrt(sum over ticks of u^2) per motor, V, as in Park,
  Kim & Suk ("the root of the sum of squared control inputs"), on the
  *commanded* voltage u = clip(u_cmd, -v_max, v_max) -- what the law asks of the
  amplifier, without the scenario's voltage disturbance; it grows with the run length
  and the control rate.
* ``control_effort_pooled``: the same over both motors together, sqrt(front^2 + back^2), V.
* ``max_abs_voltage``: {front, back}, V (applied).
* ``saturation_fraction``: {front, back}: fraction of ticks whose command plus voltage
  disturbance exceeded the amplifier limit.
* ``chattering``: {front, back}: total variation of u_applied per second, V/s.
* ``reaching_time_s``: per axis, per reference change: the first time |phi| < epsilon
  after the change (s after it), and the time from which it then stays below epsilon
  until the next change (``settled_time_s``; see :func:`reaching_times`).
* ``estimation_rmse``: observer error per state (deg, deg/s), when the law has ``xhat``.

:class:`OnlineMetrics` keeps running sums, counts, maxima and the sliding-variable band
crossings of each reference interval, fed block by block (:meth:`OnlineMetrics.update`,
consecutive recording rows), so a run of any length needs no more than one block in
memory; :func:`compute_metrics` feeds it a whole recording at once. Blocked or not, the
figures agree to rounding (the sums are added block by block: within 1e-12 relative,
tests/test_metrics_online.py); maxima, counts and times are exact.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from twin.sim.recording import Recording

__all__ = ["compute_metrics", "reaching_times", "OnlineMetrics"]

R2D = 180.0 / math.pi
AXES = ("pitch", "yaw")
MOTORS = ("front", "back")
ESTIMATES = (("pitch", "deg"), ("yaw", "deg"), ("pitch_rate", "deg_s"), ("yaw_rate", "deg_s"))


@dataclass
class _Band:
    """The sliding variable against its band |phi| < eps over one reference interval [c, nxt)."""

    c: float
    nxt: float
    seen: bool = False
    first: float | None = None      # first tick inside the band, s after c
    outside: bool = False           # some tick was outside the band
    pending: bool = False           # the last tick seen was outside the band
    settled: float | None = None    # the tick after the last one outside, s after c

    def update(self, t: np.ndarray, phi: np.ndarray, eps: float) -> None:
        if not len(t) or t[0] >= self.nxt or t[-1] < self.c:
            return
        a, b = np.searchsorted(t, self.c, "left"), np.searchsorted(t, self.nxt, "left")
        if a >= b:
            return
        tt, inside = t[a:b], np.abs(phi[a:b]) < eps
        self.seen = True
        if self.first is None and inside.any():
            self.first = float(tt[int(np.argmax(inside))] - self.c)
        out = np.flatnonzero(~inside)
        if out.size:
            self.outside = True
            self.pending = out[-1] == inside.size - 1
            if not self.pending:
                self.settled = float(tt[out[-1] + 1] - self.c)
        elif self.pending:
            self.pending, self.settled = False, float(tt[0] - self.c)

    def result(self) -> dict:
        settled = 0.0 if not self.outside else (None if self.pending else self.settled)
        return {"change_s": float(self.c), "reaching_time_s": self.first, "settled_time_s": settled,
                "stays": settled is not None}


def _bands(changes: Sequence[float], end: float) -> list[_Band]:
    bounds = list(changes) + [end]
    return [_Band(float(c), float(min(nxt, end))) for c, nxt in zip(bounds, bounds[1:])]


def reaching_times(t: np.ndarray, phi: np.ndarray, eps: float, changes: list[float],
                   end: float) -> list[dict]:
    """Per reference change c (until the next change n; ``t`` increasing):

    * ``reaching_time_s``: first time after c with |phi| < eps (s after c), null if never;
    * ``settled_time_s``: time after c from which |phi| < eps holds until n (finite-time
      convergence to the band and staying there), null if |phi| >= eps at the end;
    * ``stays``: whether ``settled_time_s`` exists.
    """
    bands = _bands(changes, end)
    for band in bands:
        band.update(t, phi, eps)
    return [band.result() for band in bands if band.seen]


class OnlineMetrics:
    """The metrics of a run fed its recording rows in consecutive blocks (module docstring).

    Args:
        columns: the recording's column names.
        v_max: amplifier limit, V.
        settle_window: tracking errors count from this time on, s.
        sliding_names: the law's sliding variables per axis (``ctrl.<name>`` columns).
        sliding_epsilon: their bands, per axis.
        change_times: the reference change times per axis, s.
        duration: the scenario's duration, s.
    """

    def __init__(self, columns: Sequence[str], *, v_max: float, settle_window: float,
                 sliding_names: Sequence[str], sliding_epsilon: Sequence[float],
                 change_times: dict[str, list[float]], duration: float) -> None:
        index = {c: i for i, c in enumerate(columns)}
        col = index.__getitem__
        self.v_max, self.settle_window, self.duration = v_max, settle_window, duration
        self.sliding_epsilon = list(sliding_epsilon)
        phi = [(ax, f"ctrl.{name}", eps) for ax, name, eps in zip(AXES, sliding_names, sliding_epsilon)
               if f"ctrl.{name}" in index]
        xhat = [(f"{name}_{unit}", f"ctrl.xhat.{name}", f"state.{name}") for name, unit in ESTIMATES] \
            if "ctrl.xhat.pitch" in index else []
        # the columns read, gathered once per block into contiguous rows of this order
        names = ["t", "state.pitch", "state.yaw", "ref.pitch", "ref.yaw", "u_applied.front", "u_applied.back",
                 "u_cmd.front", "u_cmd.back", "dist.voltage_pitch", "dist.voltage_yaw"]
        names += [c for _ax, c, _eps in phi] + [xh for _n, xh, _x in xhat] + [x for _n, _xh, x in xhat]
        self._gather = [col(c) for c in names]
        self._phi = [(ax, 11 + i, eps) for i, (ax, _c, eps) in enumerate(phi)]
        self._xhat_names = [n for n, _xh, _x in xhat]
        # per axis: the bands of the reference intervals, and [0, duration) for a run that ends before its
        # first change
        self._bands = {ax: (_bands(change_times[ax], duration), _bands([0.0], duration)) for ax, _i, _e in self._phi}
        self.n = 0
        self._t01: list[float] = []
        self._t_last = 0.0
        self._err_sq, self._err_n, self._err_max = np.zeros(2), 0, np.full(2, -math.inf)
        self._effort_sq, self._u_max, self._saturated = np.zeros(2), np.zeros(2), np.zeros(2, np.int64)
        self._variation, self._u_last = np.zeros(2), None
        self._est_sq = np.zeros(len(xhat))

    def update(self, rows: np.ndarray) -> None:
        """Add the next consecutive rows (n, len(columns)) of the recording."""
        if not len(rows):
            return
        x = np.ascontiguousarray(rows[:, self._gather].T)  # one contiguous row per signal
        t = x[0]
        self.n += len(t)
        self._t01 = (self._t01 + t[:2].tolist())[:2]
        self._t_last = float(t[-1])
        e = (x[1:3] - x[3:5])[:, t >= self.settle_window] * R2D
        if e.shape[1]:
            self._err_sq += np.sum(e**2, axis=1)
            self._err_n += e.shape[1]
            self._err_max = np.maximum(self._err_max, np.max(np.abs(e), axis=1))
        u, cmd = x[5:7], x[7:9]
        self._effort_sq += np.sum(np.clip(cmd, -self.v_max, self.v_max) ** 2, axis=1)
        self._u_max = np.maximum(self._u_max, np.max(np.abs(u), axis=1))
        self._saturated += np.count_nonzero(np.abs(cmd + x[9:11]) > self.v_max, axis=1)
        joined = u if self._u_last is None else np.concatenate([self._u_last, u], axis=1)
        self._variation += np.sum(np.abs(np.diff(joined, axis=1)), axis=1)
        self._u_last = u[:, -1:].copy()
        for ax, i, eps in self._phi:
            for band in (*self._bands[ax][0], *self._bands[ax][1]):
                band.update(t, x[i], eps)
        if len(self._est_sq):
            k, m = 11 + len(self._phi), len(self._est_sq)
            self._est_sq += np.sum(((x[k:k + m] - x[k + m:k + 2 * m]) * R2D) ** 2, axis=1)

    def result(self) -> dict:
        """The metrics dictionary of the rows fed so far."""
        n, counted = self.n, self._err_n
        dt = self._t01[1] - self._t01[0] if n > 1 else 0.0
        metrics: dict = {"settle_window_s": self.settle_window, "ticks": n}
        metrics["rmse_deg"] = {ax: math.sqrt(float(self._err_sq[i]) / counted) if counted else None
                               for i, ax in enumerate(AXES)}
        metrics["max_abs_error_deg"] = {ax: float(self._err_max[i]) if counted else None for i, ax in enumerate(AXES)}
        metrics["control_effort"] = {m: math.sqrt(float(self._effort_sq[i])) for i, m in enumerate(MOTORS)}
        metrics["control_effort_pooled"] = math.sqrt(float(self._effort_sq[0]) + float(self._effort_sq[1]))
        metrics["max_abs_voltage"] = {m: float(self._u_max[i]) for i, m in enumerate(MOTORS)}
        metrics["saturation_fraction"] = {m: int(self._saturated[i]) / n if n else 0.0 for i, m in enumerate(MOTORS)}
        span = n * dt if n else 1.0
        metrics["chattering"] = {m: float(self._variation[i]) / span if n > 1 else 0.0 for i, m in enumerate(MOTORS)}
        metrics["sliding_epsilon"] = dict(zip(AXES, self.sliding_epsilon))
        metrics["reaching_time_s"] = {}
        end = self._t_last + dt if n else 0.0
        if n:
            for ax, _i, _eps in self._phi:
                changes, fallback = self._bands[ax]
                bands = [b for b in changes if b.c < end] or fallback
                metrics["reaching_time_s"][ax] = [b.result() for b in bands if b.seen]
        if self._xhat_names and n:
            metrics["estimation_rmse"] = {name: math.sqrt(float(self._est_sq[i]) / n)
                                          for i, name in enumerate(self._xhat_names)}
        return metrics


def compute_metrics(rec: Recording, *, v_max: float, settle_window: float, sliding_names: tuple[str, ...],
                    sliding_epsilon: list[float], change_times: dict[str, list[float]],
                    duration: float) -> dict:
    """The metrics dictionary of one whole recording (see the module docstring)."""
    online = OnlineMetrics(rec.columns, v_max=v_max, settle_window=settle_window, sliding_names=sliding_names,
                           sliding_epsilon=sliding_epsilon, change_times=change_times, duration=duration)
    online.update(rec.data)
    return online.result()
