"""Run metrics (metrics.json) computed from the recorded arrays.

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
"""

from __future__ import annotations

import math

import numpy as np

from twin.sim.recording import Recording

__all__ = ["compute_metrics", "reaching_times"]

R2D = 180.0 / math.pi
AXES = ("pitch", "yaw")
MOTORS = ("front", "back")


def reaching_times(t: np.ndarray, phi: np.ndarray, eps: float, changes: list[float],
                   end: float) -> list[dict]:
    """Per reference change c (until the next change n):

    * ``reaching_time_s``: first time after c with |phi| < eps (s after c), null if never;
    * ``settled_time_s``: time after c from which |phi| < eps holds until n (finite-time
      convergence to the band and staying there), null if |phi| >= eps at the end;
    * ``stays``: whether ``settled_time_s`` exists.
    """
    out = []
    bounds = list(changes) + [end]
    for c, nxt in zip(bounds, bounds[1:]):
        m = (t >= c) & (t < nxt)
        if not m.any():
            continue
        inside = np.abs(phi[m]) < eps
        tt = t[m]
        first = float(tt[int(np.argmax(inside))] - c) if inside.any() else None
        outside = np.nonzero(~inside)[0]
        if not outside.size:
            reach = 0.0
        elif outside[-1] == inside.size - 1:
            reach = None
        else:
            reach = float(tt[outside[-1] + 1] - c)
        out.append({"change_s": float(c), "reaching_time_s": first, "settled_time_s": reach,
                    "stays": reach is not None})
    return out


def compute_metrics(rec: Recording, *, v_max: float, settle_window: float, sliding_names: tuple[str, ...],
                    sliding_epsilon: list[float], change_times: dict[str, list[float]],
                    duration: float) -> dict:
    """The metrics dictionary of one run (see the module docstring)."""
    t = rec["t"]
    n = len(t)
    dt = float(t[1] - t[0]) if n > 1 else 0.0
    after = t >= settle_window
    metrics: dict = {"settle_window_s": settle_window, "ticks": n}
    metrics["rmse_deg"], metrics["max_abs_error_deg"] = {}, {}
    for ax in AXES:
        e = (rec[f"state.{ax}"] - rec[f"ref.{ax}"])[after] * R2D
        metrics["rmse_deg"][ax] = float(np.sqrt(np.mean(e**2))) if e.size else None
        metrics["max_abs_error_deg"][ax] = float(np.max(np.abs(e))) if e.size else None
    u = np.column_stack([rec[f"u_applied.{m}"] for m in MOTORS])
    commanded = np.clip(np.column_stack([rec[f"u_cmd.{m}"] for m in MOTORS]), -v_max, v_max)
    metrics["control_effort"] = {m: float(np.sqrt(np.sum(commanded[:, i]**2))) for i, m in enumerate(MOTORS)}
    metrics["control_effort_pooled"] = float(np.sqrt(np.sum(commanded**2)))
    metrics["max_abs_voltage"] = {m: float(np.max(np.abs(u[:, i]))) if n else 0.0 for i, m in enumerate(MOTORS)}
    wanted = np.column_stack([rec["u_cmd.front"] + rec["dist.voltage_pitch"],
                              rec["u_cmd.back"] + rec["dist.voltage_yaw"]])
    metrics["saturation_fraction"] = {m: float(np.mean(np.abs(wanted[:, i]) > v_max)) if n else 0.0
                                      for i, m in enumerate(MOTORS)}
    span = n * dt if n else 1.0
    metrics["chattering"] = {m: float(np.sum(np.abs(np.diff(u[:, i]))) / span) if n > 1 else 0.0
                             for i, m in enumerate(MOTORS)}
    metrics["sliding_epsilon"] = dict(zip(AXES, sliding_epsilon))
    metrics["reaching_time_s"] = {}
    end = float(t[-1]) + dt if n else 0.0
    for ax, name, eps in zip(AXES, sliding_names, sliding_epsilon):
        col = f"ctrl.{name}"
        if col in rec and n:
            changes = [c for c in change_times[ax] if c < end] or [0.0]
            metrics["reaching_time_s"][ax] = reaching_times(t, rec[col], eps, changes, min(end, duration))
    if "ctrl.xhat.pitch" in rec and n:
        est = {}
        for name, unit in (("pitch", "deg"), ("yaw", "deg"), ("pitch_rate", "deg_s"), ("yaw_rate", "deg_s")):
            err = (rec[f"ctrl.xhat.{name}"] - rec[f"state.{name}"]) * R2D
            est[f"{name}_{unit}"] = float(np.sqrt(np.mean(err**2)))
        metrics["estimation_rmse"] = est
    return metrics
