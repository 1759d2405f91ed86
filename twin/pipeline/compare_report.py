"""The outputs of a comparison from its trial summaries: comparison.json/.csv, boxplots.png, errors.png.

* ``comparison.json``: ``status`` (``complete``, or ``interrupted``: a signal stopped the
  study, ``error`` names it and how many trials had finished), per controller, mean and
  standard deviation (sample, ddof = 1; null for one trial, where it is undefined) over
  the trials that finished of every METRIC_KEYS value, plus every trial's values, its
  uncertainty draw and status;
* ``comparison.csv``: the same means and deviations, one row per controller;
* ``boxplots.png``: RMSE per axis and control effort per controller (as Park, Kim & Suk Fig. 9);
* ``errors.png``: mean +- 1 std over trials of the tracking error in time (as Fig. 8).

An interrupted study (:func:`run_until_signal`) keeps the trials that finished: the
folders of the others are removed and the outputs above describe the finished ones.
"""

from __future__ import annotations

import csv
import io
import json
import shutil
import signal
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from twin.pipeline.compare_trials import METRIC_KEYS
from twin.config.compare_spec import CompareSpec
from twin.core.files import write_atomic
from twin.sim import interrupts

__all__ = ["summary_of", "write_report", "mean_std", "comparison_csv", "write_plots", "AERO2_BOXES",
           "run_until_signal"]

AERO2_BOXES = (("rmse_deg.pitch", "pitch RMSE (deg)"), ("rmse_deg.yaw", "yaw RMSE (deg)"),
               ("control_effort_pooled", "control effort (V)"))
"""The Aero 2 study's box plots: (metric key, title) per panel."""

_TRIAL_KEYS = ("trial", "seed", "status", "error", "values", "uncertainty", "dummy_mass_azimuth_deg")


def mean_std(xs: list[float]) -> dict[str, float | None]:
    """Mean and sample standard deviation (ddof = 1) of ``xs``; None where undefined (the mean
    of none, the deviation of fewer than two)."""
    if not xs:
        return {"mean": None, "std": None}
    a = np.asarray(xs, dtype=float)
    return {"mean": float(a.mean()), "std": float(a.std(ddof=1)) if a.size > 1 else None}


def run_until_signal(run_all: Callable[[], None], results: list[dict], total: int) -> str | None:
    """``run_all()``: the study's trials, each finished one appended to ``results``. None when
    they all ran; after a signal (KeyboardInterrupt) stopped them, the study's error: the
    signal and how many of the ``total`` trials had finished. A signal before any trial
    finished goes on to the caller: there is nothing to keep."""
    try:
        run_all()
    except KeyboardInterrupt:
        if not results:
            raise
        name = signal.Signals(interrupts.last_signal() or signal.SIGINT).name
        return f"interrupted by {name}: {len(results)} of {total} trials finished"
    return None


def summary_of(spec: CompareSpec, results: list[dict]) -> dict[str, Any]:
    """comparison.json's content from the trial summaries (in label, trial order)."""
    labels = list(spec.scenarios)
    summary: dict[str, Any] = {"name": spec.name, "description": spec.description, "source": spec.source,
                               "trials": spec.trials, "base_seed": spec.scenarios[labels[0]].seed,
                               "metric_keys": list(METRIC_KEYS), "controllers": {}}
    for label in labels:
        mine = [r for r in results if r["label"] == label]
        ok = [r for r in mine if r["status"] == "ok"]
        summary["controllers"][label] = {
            "type": spec.scenarios[label].controller.type,
            "n_ok": len(ok), "n_failed": len(mine) - len(ok),
            "metrics": {k: mean_std([r["values"][k] for r in ok if r["values"][k] is not None]) for k in METRIC_KEYS},
            "trials": [{k: r[k] for k in _TRIAL_KEYS} for r in mine],
        }
    return summary


def comparison_csv(summary: dict, metric_keys, *, kind: str) -> str:
    """comparison.csv of a study's ``summary``: a row per controller (its label, its ``kind``
    field, trial counts, then mean and std of each of ``metric_keys``; empty where undefined)."""
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["controller", kind, "n_ok", "n_failed"] + [f"{k}_{s}" for k in metric_keys for s in ("mean", "std")])
    for label, c in summary["controllers"].items():
        w.writerow([label, c[kind], c["n_ok"], c["n_failed"]] +
                   ["" if c["metrics"][k][s] is None else f"{c['metrics'][k][s]:.6g}"
                    for k in metric_keys for s in ("mean", "std")])
    return buf.getvalue()


def write_report(summary: dict, results: list[dict], out: Path, *, error: str | None = None,
                 metric_keys: Sequence[str] = METRIC_KEYS, kind: str = "type",
                 boxes: tuple[tuple[str, str], ...] = AERO2_BOXES, axes: tuple[str, ...] = ("pitch", "yaw")) -> None:
    """Write comparison.json (``summary`` with its ``status`` and ``error``: an interrupted
    study's, see :func:`run_until_signal`), comparison.csv, boxplots.png and errors.png into
    ``out``; an interrupted study's unfinished trials lose their folders first. A signal
    meanwhile does not cut the files (it is noted: :func:`twin.sim.interrupts.last_signal`)."""
    summary.update(status="complete" if error is None else "interrupted", error=error)
    with interrupts.held(redeliver=False):
        if error is not None:
            _drop_unfinished(out, results)
        out.mkdir(parents=True, exist_ok=True)
        write_atomic(out / "comparison.json", json.dumps(summary, indent=2).encode())
        write_atomic(out / "comparison.csv", comparison_csv(summary, metric_keys, kind=kind).encode())
        write_plots(results, list(summary["controllers"]), out, boxes=boxes, axes=axes)


def _drop_unfinished(out: Path, results: list[dict]) -> None:
    """Remove ``out/runs/<label>/trial_<i>`` of every trial not in ``results`` (stopped midway),
    and the label folders left empty."""
    done = {(r["label"], f"trial_{r['trial']}") for r in results}
    for folder in sorted((out / "runs").glob("*/trial_*")):
        if (folder.parent.name, folder.name) not in done:
            shutil.rmtree(folder, ignore_errors=True)
    for label in (out / "runs").glob("*"):
        if label.is_dir() and not any(label.iterdir()):
            label.rmdir()


def _png(fig) -> bytes:
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()


def write_plots(results: list[dict], labels: list[str], out: Path, *, boxes: tuple[tuple[str, str], ...],
                axes: tuple[str, ...]) -> None:
    """boxplots.png (one panel per (metric key, title) of ``boxes``, a box per controller, over
    its finished trials' ``values``) and errors.png (per name of ``axes``, the mean +- 1 std
    over trials of each controller's ``series[axis]``, deg, against ``series["t"]``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, panels = plt.subplots(1, len(boxes), figsize=(4.3 * len(boxes), 4.2), squeeze=False)
    for ax, (key, title) in zip(panels[0], boxes):
        data = [[r["values"][key] for r in results if r["label"] == lb and r["status"] == "ok"
                 and r["values"][key] is not None] for lb in labels]
        ax.boxplot([d if d else [np.nan] for d in data])
        ax.set_xticks(range(1, len(labels) + 1), labels, rotation=30, ha="right")
        ax.set_title(title)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    write_atomic(out / "boxplots.png", _png(fig))

    fig, rows = plt.subplots(len(axes), 1, figsize=(11, 3.25 * len(axes)), sharex=True, squeeze=False)
    for ax, axis in zip(rows[:, 0], axes):
        for lb in labels:
            runs = [r["series"] for r in results if r["label"] == lb and r["status"] == "ok"]
            if not runs:
                continue
            n = min(len(s["t"]) for s in runs)
            t = np.asarray(runs[0]["t"][:n])
            e = np.asarray([s[axis][:n] for s in runs])
            mean, std = e.mean(axis=0), e.std(axis=0)
            line, = ax.plot(t, mean, lw=1.0, label=lb)
            ax.fill_between(t, mean - std, mean + std, color=line.get_color(), alpha=0.2, lw=0)
        ax.set_ylabel(f"{axis} error (deg)")
        ax.grid(alpha=0.3)
    rows[0, 0].legend(loc="upper right", fontsize=8, ncol=3)
    rows[-1, 0].set_xlabel("t (s)")
    fig.suptitle("tracking error: mean +- 1 std over trials")
    fig.tight_layout()
    write_atomic(out / "errors.png", _png(fig))
