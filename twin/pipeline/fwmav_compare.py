"""``aero2-twin compare FILE`` with a four-wing MAV base scenario: N seeded trials per law.

Trial ``i`` of every controller flies the base scenario with seed ``seed + i``
(:func:`twin.sim.fwmav_run.fly`): the same +-20 % draw, noise and dummy-mass swing for
every law within a trial. Outputs in DIR (each written atomically):

* ``runs/<label>/trial_<i>/log.mcap`` and ``metrics.json`` (a trial that raised:
  ``metrics.json`` with its status and error only, the others go on);
* ``comparison.json``: per controller its law, the number of trials that finished and
  failed, mean and standard deviation (ddof = 1) of every :data:`METRIC_KEYS` value over
  the finished trials, and every trial's values and perturbation factors;
* ``comparison.csv``: the means and deviations, one row per controller.

The metrics (:meth:`twin.sim.fwmav_run.FlightResult.metrics`) leave out the first
:data:`METRICS_SKIP_S` of a flight (the take-off), at most half of it. The trials run one
after the other in this process.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

from twin.config.fwmav_compare_spec import FwmavCompareSpec
from twin.core.files import write_atomic
from twin.io.fwmav_log import write_fwmav_log
from twin.pipeline.compare_report import comparison_csv, mean_std
from twin.sim.fwmav_run import design_model, fly

__all__ = ["METRIC_KEYS", "METRICS_SKIP_S", "run_fwmav_compare"]

METRICS_SKIP_S = 2.0
"""The metrics leave out the first seconds of a flight (the take-off), at most half of it."""
METRIC_KEYS = ("rmse_roll_deg", "rmse_pitch_deg", "effort_roll", "effort_pitch", "max_roll_deg", "max_pitch_deg")


def _trial(sc, label: str, i: int, designs, out: Path) -> dict:
    folder = out / "runs" / label / f"trial_{i}"
    folder.mkdir(parents=True, exist_ok=True)
    try:
        r = fly(sc, trial=i, designs=designs)
        write_fwmav_log(folder / "log.mcap", r.columns, r.data,
                        scenario_yaml=yaml.safe_dump(sc.model_dump(), sort_keys=False))
        m = r.metrics(skip_s=min(METRICS_SKIP_S, sc.duration / 2))
        res = {"label": label, "trial": i, "status": "ok", "error": None, "factors": list(r.factors),
               "values": {k: m[k] for k in METRIC_KEYS}}
    except Exception as err:  # noqa: BLE001 - a failing trial is recorded, the study goes on
        res = {"label": label, "trial": i, "status": "failed", "error": f"{type(err).__name__}: {err}",
               "factors": None, "values": dict.fromkeys(METRIC_KEYS)}
    write_atomic(folder / "metrics.json", json.dumps(res, indent=2))
    return res


def run_fwmav_compare(spec: FwmavCompareSpec, out_dir: str | Path, *,
                      progress: Callable[[dict], None] | None = None) -> dict[str, Any]:
    """Fly every controller's trials and write the outputs (module docstring); returns comparison.json's content."""
    out = Path(out_dir)
    designs = design_model()
    summary: dict[str, Any] = {"name": spec.name, "description": spec.description, "source": spec.source,
                               "vehicle": "fwmav", "trials": spec.trials, "metric_keys": list(METRIC_KEYS),
                               "controllers": {}}
    for label, sc in spec.scenarios.items():
        results = []
        for i in range(spec.trials):
            results.append(_trial(sc, label, i, designs, out))
            if progress:
                progress(results[-1])
        ok = [r for r in results if r["status"] == "ok"]
        summary["controllers"][label] = {
            "law": sc.controller.law, "n_ok": len(ok), "n_failed": len(results) - len(ok),
            "metrics": {k: mean_std([r["values"][k] for r in ok]) for k in METRIC_KEYS},
            "trials": [{k: r[k] for k in ("trial", "status", "error", "factors", "values")} for r in results]}
    write_atomic(out / "comparison.json", json.dumps(summary, indent=2))
    write_atomic(out / "comparison.csv", comparison_csv(summary, METRIC_KEYS, kind="law"))
    return summary
