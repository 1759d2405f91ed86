"""One sweep run's record: ``runs/<id>/metrics.json`` (parameters, status, error, wall time, metrics).

A record is written atomically as soon as its run ends, so a sweep folder always holds
exactly the runs that finished (what ``--resume`` and ``results.csv`` read back).
"""

from __future__ import annotations

import json
from pathlib import Path

from twin.config.sweep_runs import SweepRun
from twin.core.files import write_atomic
from twin.pipeline.run import metrics_of, write_outputs

__all__ = ["record", "finish", "failed"]

_RUN_KEYS = ("scenario", "status", "error", "wall_s", "realtime_factor", "log_write_s", "simulated_s")
"""Keys of a run's metrics that the record holds at its top level (or not at all)."""


def record(run: SweepRun, status: str, error: str | None, wall_s: float, metrics: dict | None,
           simulated_s: float) -> dict:
    return {"sweep": {"run": run.index, "id": run.id, "trial": run.trial, "seed": run.seed,
                      "params": run.params},
            "status": status, "error": error, "wall_s": wall_s, "simulated_s": simulated_s,
            "metrics": metrics}


def _write(rec: dict, run: SweepRun, out_dir: Path | None) -> dict:
    if out_dir is not None:
        run_dir = out_dir / "runs" / run.id
        run_dir.mkdir(parents=True, exist_ok=True)
        write_atomic(run_dir / "metrics.json", json.dumps(rec, indent=2))
    return rec


def finish(run: SweepRun, result, out_dir: Path | None, logs: bool) -> dict:
    """The record of a finished RunResult, written into ``out_dir`` (an interrupted run:
    returned, not written, so that ``--resume`` runs it again). With ``logs`` the run's
    log.mcap and scenario.yaml are written beside it."""
    if result.status == "interrupted":
        return record(run, "interrupted", result.error, result.wall_s, None, 0.0)
    metrics = None
    if result.recording.n >= 2:
        if logs and out_dir is not None:
            metrics = write_outputs(result, out_dir / "runs" / run.id)
        else:
            metrics = metrics_of(result)
        for k in _RUN_KEYS:
            metrics.pop(k, None)
    simulated = result.recording.n * result.scenario.control_period
    return _write(record(run, result.status, result.error, result.wall_s, metrics, simulated), run, out_dir)


def failed(run: SweepRun, error: str, out_dir: Path | None) -> dict:
    """The record of a run that could not run (``error``: one line), written into ``out_dir``."""
    return _write(record(run, "failed", error, 0.0, None, 0.0), run, out_dir)
