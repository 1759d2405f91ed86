"""``aero2-twin compare FILE`` with a four-wing MAV base scenario: N seeded trials per law.

Trial ``i`` of every controller flies the base scenario with seed ``seed + i``
(:func:`twin.sim.fwmav_run.fly`): the same +-20 % draw, noise and dummy-mass swing for
every law within a trial. The trials run on the worker pool of :mod:`twin.sim.pool`
(``workers`` processes, one flight per task; each worker writes its flights' files).
Outputs in DIR (each written atomically):

* ``runs/<label>/trial_<i>/log.mcap`` and ``metrics.json`` (a trial that raised, or whose
  worker died: ``metrics.json`` with its status and error only, the others go on);
* ``comparison.json``: per controller its law, the number of trials that finished and
  failed, mean and standard deviation (ddof = 1) of every :data:`METRIC_KEYS` value over
  the finished trials, and every trial's values and perturbation factors;
* ``comparison.csv``: the means and deviations, one row per controller;
* ``boxplots.png`` (RMSE and effort per axis, as Park, Kim & Suk Fig. 9) and ``errors.png``
  (roll and pitch tracking error, mean +- 1 std over the trials, as Fig. 8), drawn by
  :func:`twin.pipeline.compare_report.write_plots`.

The metrics (:meth:`twin.sim.fwmav_run.FlightResult.metrics`) leave out the first
:data:`METRICS_SKIP_S` of a flight (the take-off), at most half of it. A signal stops the
workers and keeps the finished trials, as the Aero 2's compare does
(:func:`twin.pipeline.compare_report.run_until_signal`: ``status: interrupted``).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from twin.config.fwmav_compare_spec import FwmavCompareSpec
from twin.config.fwmav_scenario import FwmavScenario
from twin.core.files import write_atomic
from twin.io.fwmav_log import write_fwmav_log
from twin.pipeline.compare_report import mean_std, run_until_signal, write_report
from twin.sim.fwmav_run import design_model, fly
from twin.sim.pool import default_workers, error_line, run_pool

__all__ = ["METRIC_KEYS", "METRICS_SKIP_S", "BOXES", "SERIES_HZ", "run_fwmav_compare"]

METRICS_SKIP_S = 2.0
"""The metrics leave out the first seconds of a flight (the take-off), at most half of it."""
METRIC_KEYS = ("rmse_roll_deg", "rmse_pitch_deg", "effort_roll", "effort_pitch", "max_roll_deg", "max_pitch_deg")
BOXES = (("rmse_roll_deg", "roll RMSE (deg)"), ("rmse_pitch_deg", "pitch RMSE (deg)"),
         ("effort_roll", "roll control effort"), ("effort_pitch", "pitch control effort"))
"""boxplots.png: (metric key, title) per panel."""
SERIES_HZ = 50.0
"""Rate (Hz) of the tracking-error series kept per trial for errors.png."""


def _folder(out: Path, label: str, i: int) -> Path:
    return out / "runs" / label / f"trial_{i}"


def _failed(label: str, i: int, error: str, out: Path) -> dict:
    """A trial that did not finish; its folder gets a metrics.json saying why."""
    res = {"label": label, "trial": i, "status": "failed", "error": error, "factors": None,
           "values": dict.fromkeys(METRIC_KEYS), "series": None}
    try:
        folder = _folder(out, label, i)
        folder.mkdir(parents=True, exist_ok=True)
        write_atomic(folder / "metrics.json", json.dumps({k: v for k, v in res.items() if k != "series"}, indent=2))
    except OSError:
        pass
    return res


def _trial(task: tuple[FwmavScenario, str, int, Any, Path]) -> dict:
    """Worker task: fly trial ``i`` of ``sc``, write its log.mcap and metrics.json, summarise it."""
    sc, label, i, designs, out = task
    try:
        r = fly(sc, trial=i, designs=designs)
        folder = _folder(out, label, i)
        folder.mkdir(parents=True, exist_ok=True)
        write_fwmav_log(folder / "log.mcap", r.columns, r.data,
                        scenario_yaml=yaml.safe_dump(sc.model_dump(), sort_keys=False))
        m = r.metrics(skip_s=min(METRICS_SKIP_S, sc.duration / 2))
        res = {"label": label, "trial": i, "status": "ok", "error": None, "factors": list(r.factors),
               "values": {k: m[k] for k in METRIC_KEYS}}
        write_atomic(folder / "metrics.json", json.dumps(res, indent=2))
    except Exception as err:  # noqa: BLE001 - a failing trial is recorded, the study goes on
        return _failed(label, i, error_line(err), out)
    every = max(1, int(round(sc.controller.rate_hz / SERIES_HZ)))
    t = r["t"][::every]
    res["series"] = {"t": t.tolist(), **{axis: np.degrees(r[f"att.{axis}"] - r[f"ref.{axis}"])[::every].tolist()
                                         for axis in ("roll", "pitch")}}
    return res


def _warm_up(spec: FwmavCompareSpec) -> None:
    """Load the compiled callback here (numba's disk cache), before the workers fork, if a law flies compiled."""
    if any(sc.controller.backend == "compiled" for sc in spec.scenarios.values()):
        from twin.sim.fwmav_compiled import callback_pointer

        callback_pointer()


def run_fwmav_compare(spec: FwmavCompareSpec, out_dir: str | Path, *, workers: int | None = None,
                      progress: Callable[[dict], None] | None = None) -> dict[str, Any]:
    """Fly every controller's trials on ``workers`` processes (default: the CPUs) and write the
    outputs (module docstring); returns comparison.json's content (its ``status``: ``complete``
    or ``interrupted``)."""
    out = Path(out_dir)
    designs = design_model()
    tasks = [(sc, label, i, designs, out) for label, sc in spec.scenarios.items() for i in range(spec.trials)]
    results: list[dict] = []

    def on_result(res: dict) -> None:
        results.append(res)
        if progress:
            progress(res)

    _warm_up(spec)
    error = run_until_signal(
        lambda: run_pool(_trial, tasks, max(1, min(workers or default_workers(), len(tasks))), on_result=on_result,
                         on_crash=lambda task, err: on_result(_failed(task[1], task[2], error_line(err), out))),
        results, len(tasks))
    labels = list(spec.scenarios)
    results.sort(key=lambda r: (labels.index(r["label"]), r["trial"]))
    summary: dict[str, Any] = {"name": spec.name, "description": spec.description, "source": spec.source,
                               "vehicle": "fwmav", "trials": spec.trials, "metric_keys": list(METRIC_KEYS),
                               "controllers": {}}
    for label, sc in spec.scenarios.items():
        mine = [r for r in results if r["label"] == label]
        ok = [r for r in mine if r["status"] == "ok"]
        summary["controllers"][label] = {
            "law": sc.controller.law, "n_ok": len(ok), "n_failed": len(mine) - len(ok),
            "metrics": {k: mean_std([r["values"][k] for r in ok]) for k in METRIC_KEYS},
            "trials": [{k: r[k] for k in ("trial", "status", "error", "factors", "values")} for r in mine]}
    write_report(summary, results, out, error=error, metric_keys=METRIC_KEYS, kind="law", boxes=BOXES,
                 axes=("roll", "pitch"))
    return summary
