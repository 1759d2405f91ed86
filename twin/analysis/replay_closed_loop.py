"""Closed-loop replay of a closed-loop record: the scenario's controller on the twin against the recorded reference.

Open-loop replay of a closed-loop run drifts (yaw integrates every error), so a record of
a controller holding the rig is validated by running the same controller on the twin, in
closed loop, and comparing the two closed-loop responses:

* the scenario (its YAML) gives the controller, its rate, sensors and disturbances;
* ``--params`` gives the plant (its rotor model too; the scenario's plant overrides are
  dropped, since the parameter set is what is judged);
* the twin starts from the record's initial state (twin/io/measured.py ``initial``) and
  runs the record's duration;
* the reference is the record's ``ref_pitch`` / ``ref_yaw`` columns, played as ``waypoints``
  with ``interpolation: hold``: each sample holds from its time to the next (a zero-order
  hold, as a logger records; each start is moved :data:`HOLD_LEAD` of a sample interval
  earlier so that a tick at a sample's time reads that sample despite rounding), with
  rate and acceleration zero (a recorded reference carries values only: a controller's
  reference feed-forward is absent where the original reference moved smoothly). An axis
  the record has no reference for keeps the scenario's own; replay.json says which in
  ``reference_source``.

The figures (``replay.json`` key ``closed_loop``): ``rmse_rad`` of the twin's encoder
angles against the recorded angles, ``rmse_volts`` of the twin's applied voltages against
the recorded ones, over the record's samples (angles interpolated, voltages held).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from twin.analysis.replay_measured import fit_stats
from twin.analysis.segments import Diverged
from twin.config.scenario import Scenario, load_scenario, parse_scenario
from twin.core.errors import ScenarioError
from twin.io.measured import Measurement
from twin.plant.params import PARAMETER_SETS, resolve_params

__all__ = ["ClosedLoopRun", "HOLD_LEAD", "closed_loop_scenario", "reference_points_deg", "run_closed_loop"]

R2D = 180.0 / np.pi
HOLD_LEAD = 1e-3
"""Fraction of a sample interval by which a held reference sample starts before its time."""


@dataclass(frozen=True)
class ClosedLoopRun:
    """The twin's closed-loop response at the record's sample times (rad, V) and its figures."""

    t: np.ndarray
    channels: dict[str, np.ndarray]  # pitch, yaw (rad), front_V, back_V (V)
    summary: dict


def reference_points_deg(t: np.ndarray, r: np.ndarray) -> list[list[float]]:
    """``[time s, angle deg]`` held waypoints of the sampled reference ``r`` (rad): sample k
    from its time (less :data:`HOLD_LEAD` of the interval before it; the first from 0), only
    where the value changes, and the last sample (a waypoint table has two points at least)."""
    starts = np.concatenate(([0.0], t[1:] - HOLD_LEAD * np.diff(t)))
    keep = np.ones(len(t), bool)
    keep[1:] = r[1:] != r[:-1]
    keep[-1] = True
    return [[float(a), float(b) * R2D] for a, b in zip(starts[keep], r[keep])]


def closed_loop_scenario(m: Measurement, scenario_path: str | Path, params_arg: str) -> tuple[Scenario, dict]:
    """The scenario the closed-loop replay runs (see the module docstring) and
    ``reference_source``: axis -> ``"record"`` or ``"scenario"``.

    Raises:
        ScenarioError: a scenario or parameter set that cannot be used (one line).
    """
    base = load_scenario(scenario_path)
    try:
        _, rotor = resolve_params(params_arg)
    except ValueError as err:
        raise ScenarioError("--params", "", str(err)) from None
    raw = base.model_dump(mode="json")
    raw["duration"] = m.duration + base.control_period
    raw["plant"] = {**raw["plant"], "rotor": rotor, "overrides": {},
                    "params": params_arg if params_arg in PARAMETER_SETS else str(Path(params_arg).resolve()),
                    "initial": {"pitch_deg": m.initial("pitch") * R2D, "yaw_deg": m.initial("yaw") * R2D,
                                "pitch_rate_deg_s": m.initial("pitch_rate") * R2D,
                                "yaw_rate_deg_s": m.initial("yaw_rate") * R2D}}
    source = {}
    for axis in ("pitch", "yaw"):
        ref = m.references.get(f"ref_{axis}")
        source[axis] = "scenario" if ref is None else "record"
        if ref is not None:
            raw["reference"][axis] = {"type": "waypoints", "points_deg": reference_points_deg(m.t, ref),
                                       "interpolation": "hold"}
    return parse_scenario(raw, f"{scenario_path} (closed-loop replay of {m.source})"), source


def _at_samples(rec_t: np.ndarray, x: np.ndarray, t: np.ndarray, hold: bool) -> np.ndarray:
    """``x`` (sampled at the ticks ``rec_t``) at the times ``t``: held (voltages) or interpolated (angles)."""
    if hold:
        return x[np.clip(np.searchsorted(rec_t, t + 1e-9, side="right") - 1, 0, len(x) - 1)]
    return np.interp(t, rec_t, x)


def run_closed_loop(m: Measurement, scenario: Scenario, scenario_arg: str, reference_source: dict) -> ClosedLoopRun:
    """Run ``scenario`` (from :func:`closed_loop_scenario`) and compare it with ``m``.

    Raises:
        Diverged: the twin's run failed (non-finite state); nothing is written.
    """
    from twin.sim.backends import make_simulation

    t0 = time.perf_counter()
    result = make_simulation(scenario).run()
    wall = time.perf_counter() - t0
    rec = result.recording
    if result.status != "ok":
        reached = float(rec["t"][-1]) if rec.n else 0.0
        raise Diverged(f"{scenario_arg} (closed loop): {result.error or result.status}", reached)
    rec_t = rec["t"]
    channels = {"pitch": _at_samples(rec_t, rec["meas.pitch"], m.t, False),
                "yaw": _at_samples(rec_t, rec["meas.yaw"], m.t, False),
                "front_V": _at_samples(rec_t, rec["u_applied.front"], m.t, True),
                "back_V": _at_samples(rec_t, rec["u_applied.back"], m.t, True)}
    recorded_v = {"front": m.front_V, "back": m.back_V}
    summary = {
        "scenario": str(scenario_arg),
        "controller": scenario.controller.type,
        "reference_source": reference_source,
        "rmse_rad": {a: fit_stats(m.channels[a], channels[a])["rmse"] for a in ("pitch", "yaw") if a in m.channels},
        "rmse_volts": {k: fit_stats(v, channels[f"{k}_V"])["rmse"] for k, v in recorded_v.items()},
        "simulate_s": wall,
    }
    return ClosedLoopRun(m.t, channels, summary)
