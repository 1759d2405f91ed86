"""The twin's own stability boundary: a parallel actuator-bandwidth sweep of running twins.

For one axis at a time the twin starts ``offset_deg`` off the reference on that axis (the
other at rest), with no noise, no encoder quantization, no disturbance and the nominal
plant, and runs the law for ``duration`` s with the actuator of the analysis: the motor
lag ``tau_m = 1/w`` (``first_order``) or, with the motor lag off, the second-order stage
of twin/plant/actuator.py at ``omega_n = w`` (``second_order``), or the motor lag behind
Park, Kim & Suk's delay, notch and servo (``seed001_stage``). The growth rate of the
tracking error is fitted on its envelope (the maxima of |e| over ``window`` s windows,
log-linear least squares) while it is small (below ``linear_max_rad``, the linear regime)
and above ``floor_rad``; > 0 means the sliding motion is self-excited. The twin's critical
bandwidth is where that growth rate crosses zero (log-linear interpolation between the
sweep points), the counterpart of the largest real part of twin/analysis/stability.py.

The sweep's runs go to one ``mujoco.batch.Batch`` (:func:`twin.sim.batch.run_batch`: the
compiled tick on ``workers`` threads, bit-identical to a run of either backend alone).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["TwinPoint", "check_scenario", "growth_rate", "twin_point", "twin_sweep", "zero_crossing"]


@dataclass(frozen=True)
class TwinPoint:
    """One twin run of the sweep: bandwidth (rad/s), fitted growth rate (1/s, None if no fit),
    the largest |e| over the last window (rad), status."""

    bandwidth_rad_s: float
    growth_rate_1_s: float | None
    final_amplitude_rad: float
    status: str


def check_scenario(axis: str, bandwidth_rad_s: float, controller: dict, *, actuator: str = "first_order",
                   zeta: float = 0.5, duration: float = 40.0, offset_deg: float = 0.02,
                   params: str = "fellag2024") -> dict:
    """The scenario mapping of one sweep point (module docstring)."""
    plant: dict = {"params": params, "sensors": {"pitch_counts_per_rev": 0, "yaw_counts_per_rev": 0},
                   "initial": {f"{axis}_deg": offset_deg}}
    if actuator in ("first_order", "seed001_stage"):
        plant["motor_lag"] = 1.0 / bandwidth_rad_s
        if actuator == "seed001_stage":
            from twin.analysis.stability import SEED001_STAGE

            plant["actuator"] = SEED001_STAGE
    else:
        plant["motor_lag"] = 0.0
        plant["actuator"] = {"second_order": {"omega_n": bandwidth_rad_s, "zeta": zeta}}
    return {"name": f"stability_{axis}_{bandwidth_rad_s:.4g}", "duration": duration, "plant": plant,
            "controller": controller, "metrics": {"settle_window": 0.0}}


def growth_rate(t: np.ndarray, e: np.ndarray, *, window: float = 2.0, linear_max_rad: float = 0.02,
                floor_rad: float = 1e-9) -> float | None:
    """Slope (1/s) of log max|e| over consecutive ``window``-s windows after the first, using the
    windows before the first one above ``linear_max_rad`` and above ``floor_rad``; None with
    fewer than two such windows."""
    t0, t1 = float(t[0]), float(t[-1])
    starts = np.arange(t0 + window, t1 - window + 1e-9, window)
    centres, logs = [], []
    for a in starts:
        m = (t >= a) & (t < a + window)
        peak = float(np.max(np.abs(e[m]))) if m.any() else 0.0
        if peak > linear_max_rad:
            break
        if peak > floor_rad:
            centres.append(a + 0.5 * window)
            logs.append(math.log(peak))
    if len(centres) < 2:
        return None
    return float(np.polyfit(centres, logs, 1)[0])


def twin_point(result, axis: str, bandwidth_rad_s: float) -> TwinPoint:
    """The sweep point of one run's result (a twin.sim.runtime.RunResult): its fitted growth rate."""
    w = float(bandwidth_rad_s)
    if result.status != "ok":
        return TwinPoint(w, None, float("nan"), result.status)
    rec = result.recording
    t, e = rec["t"], rec[f"state.{axis}"] - rec[f"ref.{axis}"]
    last = t >= t[-1] - 4.0
    return TwinPoint(w, growth_rate(t, e), float(np.max(np.abs(e[last]))), "ok")


def twin_sweep(axis: str, bandwidths: Sequence[float], controller: dict, *, actuator: str = "first_order",
               workers: int = 2, **kw) -> list[TwinPoint]:
    """Run every bandwidth of ``bandwidths`` for ``axis`` on one Batch of ``workers`` threads; points in order."""
    from twin.config.scenario import parse_scenario
    from twin.sim.batch import run_batch

    raws = [check_scenario(axis, w, controller, actuator=actuator, **kw) for w in bandwidths]
    results = run_batch([parse_scenario(r, r["name"]) for r in raws], nthread=max(1, workers))
    points = []
    for w, res in zip(bandwidths, results):
        if isinstance(res, BaseException):
            raise res
        points.append(twin_point(res, axis, w))
    return points


def zero_crossing(points: Sequence[TwinPoint]) -> float | None:
    """The largest bandwidth at which the fitted growth rate changes from >= 0 (below) to < 0
    (above), interpolated linearly in log bandwidth; None without such a change. A point
    whose error left the linear regime at once (no fit, large amplitude) counts as growing."""
    pts = sorted(points, key=lambda p: p.bandwidth_rad_s)

    def rate(p: TwinPoint) -> float | None:
        if p.growth_rate_1_s is not None:
            return p.growth_rate_1_s
        return math.inf if p.status != "ok" or p.final_amplitude_rad > 0.02 else None

    best = None
    for a, b in zip(pts, pts[1:]):
        ra, rb = rate(a), rate(b)
        if ra is None or rb is None or not (ra >= 0 > rb):
            continue
        la, lb = math.log(a.bandwidth_rad_s), math.log(b.bandwidth_rad_s)
        frac = 0.0 if math.isinf(ra) else ra / (ra - rb)
        best = math.exp(la + frac * (lb - la))
    return best
