"""Repeated-trial comparison of control laws (Park, Kim & Suk's study): ``aero2-twin compare FILE``.

The pieces, one job each: the compare file (:mod:`twin.config.compare_spec`), running and
summarising the trials (:mod:`twin.pipeline.compare_trials`), the tables and figures
(:mod:`twin.pipeline.compare_report`).

Outputs in DIR (each written atomically):

* ``runs/<label>/trial_<i>/``: metrics.json and scenario.yaml of every run, and its
  log.mcap with ``logs`` (``--logs``) (a trial that raised: metrics.json with its status
  and error only);
* ``comparison.json`` (also ``executor``: ``batch`` when every controller compiled, else
  ``pool``), ``comparison.csv``, ``boxplots.png``, ``errors.png``
  (:mod:`twin.pipeline.compare_report`): statistics over the trials that finished of
  ``rmse_deg.{pitch,yaw}``, ``control_effort.{front,back}``, ``control_effort_pooled``,
  ``max_abs_voltage.{front,back}``,
  ``saturation_fraction.{front,back}``, ``chattering.{front,back}`` and
  ``dominant_frequency_hz.{pitch,yaw}`` (the peak of the tracking error's Hann-windowed,
  detrended amplitude spectrum over t >= settle_window, within the spectrum band).

A signal (Ctrl-C, SIGTERM, ...) stops the workers; the trials that finished are kept and
the outputs above written from them, with ``status: interrupted`` in comparison.json
(:func:`twin.pipeline.compare_report.run_until_signal`). A signal before any trial
finished raises KeyboardInterrupt.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from twin.pipeline.compare_report import run_until_signal, summary_of, write_report
from twin.pipeline.batchable import batchable
from twin.pipeline.compare_trials import Trial, run_trials
from twin.config.compare_spec import CompareSpec
from twin.sim.pool import default_workers

__all__ = ["run_compare", "trials_of"]


def trials_of(spec: CompareSpec, out: Path, *, logs: bool = False) -> list[Trial]:
    """Every run of the study: trial i of each controller with seed = base seed + i (its
    log.mcap written with ``logs``)."""
    return [Trial(label, i, sc.model_copy(update={"seed": sc.seed + i}), str(out / "runs" / label / f"trial_{i}"),
                  spec.spectrum.min_hz, spec.spectrum.max_hz, logs)
            for label, sc in spec.scenarios.items() for i in range(spec.trials)]


def run_compare(spec: CompareSpec, out_dir: str | Path, *, workers: int | None = None,
                progress: Callable[[dict], None] | None = None, logs: bool = False) -> dict:
    """Run every controller's trials in worker processes and write the outputs (module
    docstring; every trial's log.mcap too with ``logs``); on mujoco.batch when
    :func:`~twin.pipeline.batchable.batchable`. Returns comparison.json's content (its
    ``status``: ``complete`` or ``interrupted``)."""
    out = Path(out_dir)
    trials = trials_of(spec, out, logs=logs)
    for trial in trials:
        Path(trial.out_dir).mkdir(parents=True, exist_ok=True)
    results: list[dict] = []

    def on_summary(res: dict) -> None:
        results.append(res)
        if progress:
            progress(res)

    batch = batchable(spec.scenarios.values())
    error = run_until_signal(lambda: run_trials(trials, max(1, min(workers or default_workers(), len(trials))),
                                                on_summary, batch=batch), results, len(trials))
    labels = list(spec.scenarios)
    results.sort(key=lambda r: (labels.index(r["label"]), r["trial"]))
    summary: dict[str, Any] = {**summary_of(spec, results), "executor": "batch" if batch else "pool"}
    write_report(summary, results, out, error=error)
    return summary
