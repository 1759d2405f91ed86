"""``aero2-twin sweep`` of a four-wing MAV base scenario (``plant.vehicle: fwmav``): one run's record.

The sweep machinery is the Aero 2's (:mod:`twin.pipeline.sweep`: the file, the run list,
``--resume``, ``results.csv``, the ``local`` and ``ray`` executors); this module flies one
MAV run and writes its record, ``runs/<id>/metrics.json`` (:func:`twin.pipeline.sweep_records.record`).
A run flies one flight (:func:`twin.sim.fwmav_run.fly`, trial 0 of its scenario, whose seed is
the base seed + the sweep's trial) on its ``controller.backend``. Its metrics, from
:data:`twin.pipeline.fwmav_compare.METRICS_SKIP_S` on (at most half the flight):

* ``rmse_deg.{roll,pitch}``: tracking RMSE (deg);
* ``effort.{roll,pitch}``: the root of the sum of the squared inputs times the tick (s^0.5);
* ``max_abs_deg.{roll,pitch}``: the largest |angle| (deg);
* ``factors.{drag_x,cop,moment}``: the flight's perturbation factors.

With ``logs`` the run's ``log.mcap`` and ``scenario.yaml`` are written beside it. The
``batch`` executor does not take MAV runs (``mujoco.batch`` runs the Aero 2's callback).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import yaml

from twin.config.fwmav_scenario import FwmavScenario
from twin.config.sweep_runs import SweepRun
from twin.core.files import write_atomic
from twin.pipeline.fwmav_compare import METRICS_SKIP_S
from twin.pipeline.sweep_records import failed, record
from twin.sim.fwmav_run import FlightResult, fly
from twin.sim.pool import error_line

__all__ = ["is_fwmav_run", "execute_fwmav_run", "sweep_metrics"]


def is_fwmav_run(run: SweepRun) -> bool:
    """Whether the run's scenario is the MAV's."""
    return isinstance(run.scenario, FwmavScenario)


def sweep_metrics(result: FlightResult) -> dict[str, dict[str, float]]:
    """A flight's metrics as a sweep record holds them (module docstring)."""
    m = result.metrics(skip_s=min(METRICS_SKIP_S, result.scenario.duration / 2))
    return {"rmse_deg": {a: m[f"rmse_{a}_deg"] for a in ("roll", "pitch")},
            "effort": {a: m[f"effort_{a}"] for a in ("roll", "pitch")},
            "max_abs_deg": {a: m[f"max_{a}_deg"] for a in ("roll", "pitch")},
            "factors": dict(zip(("drag_x", "cop", "moment"), result.factors))}


def execute_fwmav_run(run: SweepRun, out_dir: str | None, logs: bool = False) -> dict:
    """Fly one MAV run and write its record into ``out_dir`` (module docstring); a flight that
    raises is recorded ``failed`` with its error line."""
    from twin.io.fwmav_log import write_fwmav_log

    out = Path(out_dir) if out_dir is not None else None
    sc = run.scenario
    t0 = time.perf_counter()
    try:
        result = fly(sc)
        metrics = sweep_metrics(result)
        if logs and out is not None:
            folder = out / "runs" / run.id
            folder.mkdir(parents=True, exist_ok=True)
            text = yaml.safe_dump(sc.model_dump(), sort_keys=False)
            write_fwmav_log(folder / "log.mcap", result.columns, result.data, scenario_yaml=text)
            write_atomic(folder / "scenario.yaml", text)
    except Exception as err:  # noqa: BLE001 - a failing run is recorded, the sweep goes on
        return failed(run, error_line(err), out)
    rec = record(run, "ok", None, time.perf_counter() - t0, metrics, len(result.data) / sc.controller.rate_hz)
    if out is not None:
        folder = out / "runs" / run.id
        folder.mkdir(parents=True, exist_ok=True)
        write_atomic(folder / "metrics.json", json.dumps(rec, indent=2))
    return rec
