"""The trials of a comparison: run them, write each run's outputs, summarise each one.

Trial ``i`` of every controller runs the base scenario with ``seed = base seed + i``, so
the uncertainty draw, the noise and the dummy mass's initial swing differ between trials
and are the same for every controller within a trial (common random numbers).

Execution (:func:`run_trials`), on the worker pool of :mod:`twin.sim.pool`:

* every scenario goes to the batch (:func:`twin.pipeline.batchable.batchable`): shards
  of trials on ``mujoco.batch`` in the workers (:func:`twin.sim.pool.run_batch_shards`),
  each worker writing its trials' logs, so stepping and log writing are both spread;
* otherwise one trial per task, each on its controller's ``backend`` Simulation.

Each trial's folder gets metrics.json and scenario.yaml, and its log.mcap only when the
trial's ``logs`` is set (``aero2-twin compare --logs``): the log is about a third of a
trial's work, and the study's outputs (comparison.json/.csv, the figures) need none.

A trial that fails (a law that cannot be built, non-finite state, a worker that dies)
is a summary with status ``failed`` and its error (its folder gets a metrics.json with
both); the others go on.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from twin.config.scenario import Scenario
from twin.core.files import write_atomic
from twin.sim import interrupts
from twin.plant.dummy_mass import DummyMass
from twin.plant.uncertainty import draw_factors
from twin.config.scenario import scenario_to_yaml
from twin.pipeline.run import metrics_of, write_outputs  # imported before the workers fork
from twin.sim.backends import make_simulation
from twin.sim.pool import error_line, run_batch_shards, run_pool, warm_up

__all__ = ["Trial", "METRIC_KEYS", "detrend_linear", "dominant_frequency", "write_trial_files", "run_trial", "run_trials", "summarise"]

R2D = 180.0 / math.pi
METRIC_KEYS = ("rmse_deg.pitch", "rmse_deg.yaw", "control_effort.front", "control_effort.back",
               "control_effort_pooled", "max_abs_voltage.front",
               "max_abs_voltage.back", "saturation_fraction.front", "saturation_fraction.back",
               "chattering.front", "chattering.back", "dominant_frequency_hz.pitch",
               "dominant_frequency_hz.yaw")

OnSummary = Callable[[dict], None]


@dataclass(frozen=True)
class Trial:
    """One run of the study: controller label, trial index, its scenario (seed set), output
    folder, the spectrum band (Hz) of its dominant frequency, and whether its log.mcap is written."""

    label: str
    trial: int
    scenario: Scenario
    out_dir: str
    min_hz: float
    max_hz: float
    logs: bool = True


def detrend_linear(e: np.ndarray) -> np.ndarray:
    """``e`` less its least-squares line (``scipy.signal.detrend(e)``'s fit: the columns
    ``k / n`` (k = 1 ... n) and ones), without importing scipy.signal (a second per worker)."""
    n = len(e)
    A = np.ones((n, 2))
    A[:, 0] = np.arange(1, n + 1, dtype=float) / n
    coef = np.linalg.lstsq(A, e, rcond=None)[0]
    return e - A @ coef


def dominant_frequency(t: np.ndarray, e: np.ndarray, min_hz: float, max_hz: float) -> float | None:
    """Frequency (Hz) of the largest peak of e's detrended, Hann-windowed amplitude spectrum in the band."""
    if len(e) < 16 or not np.all(np.isfinite(e)):
        return None
    dt = float(t[1] - t[0])
    x = detrend_linear(e) * np.hanning(len(e))
    spec = np.abs(np.fft.rfft(x))
    f = np.fft.rfftfreq(len(e), dt)
    band = (f >= min_hz) & (f <= max_hz)
    if not band.any():
        return None
    return float(f[band][int(np.argmax(spec[band]))])


def failed_summary(trial: Trial, error: str) -> dict:
    """The summary of a trial that did not finish; its folder gets a metrics.json saying why."""
    try:
        out = Path(trial.out_dir)
        out.mkdir(parents=True, exist_ok=True)
        write_atomic(out / "metrics.json", json.dumps(
            {"scenario": trial.scenario.name, "status": "failed", "error": error}, indent=2))
    except OSError:
        pass
    return {"label": trial.label, "trial": trial.trial, "seed": trial.scenario.seed, "status": "failed",
            "error": error, "values": dict.fromkeys(METRIC_KEYS), "uncertainty": None,
            "dummy_mass_azimuth_deg": None, "series": None}


def write_trial_files(trial: Trial, result) -> dict:
    """metrics.json and scenario.yaml of a finished run in its folder, and log.mcap with
    ``trial.logs`` (:func:`twin.pipeline.run.write_outputs`); the metrics. Without the log,
    a SIGINT/SIGTERM arriving meanwhile waits until both files are complete."""
    if trial.logs:
        return write_outputs(result, trial.out_dir)
    out = Path(trial.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with interrupts.held():
        write_atomic(out / "scenario.yaml", scenario_to_yaml(result.scenario))
        metrics = metrics_of(result)
        write_atomic(out / "metrics.json", json.dumps(metrics, indent=2, allow_nan=False))
    return metrics


def summarise(trial: Trial, result) -> dict:
    """Write the run's files (:func:`write_trial_files`) and summarise it: the METRIC_KEYS
    values, the uncertainty draw, the dummy mass's azimuth and the tracking error at the
    log rate (for the error plot)."""
    scenario = trial.scenario
    metrics = write_trial_files(trial, result)
    rec = result.recording
    t = rec["t"]
    after = t >= scenario.metrics.settle_window
    values: dict[str, float | None] = {}
    for key in METRIC_KEYS:
        group, _, sub = key.partition(".")
        if group == "dominant_frequency_hz":
            e = (rec[f"state.{sub}"] - rec[f"ref.{sub}"])[after] * R2D
            values[key] = dominant_frequency(t[after], e, trial.min_hz, trial.max_hz)
        else:
            v = metrics[group][sub] if sub else metrics[group]
            values[key] = None if v is None else float(v)
    every = scenario.ticks_per_log
    series = {"t": t[::every].tolist(),
              "pitch": ((rec["state.pitch"] - rec["ref.pitch"]) * R2D)[::every].tolist(),
              "yaw": ((rec["state.yaw"] - rec["ref.yaw"]) * R2D)[::every].tolist()}
    plant = scenario.plant
    dummy = DummyMass(plant.dummy_mass, result.model, scenario.seed) if plant.dummy_mass is not None else None
    return {"label": trial.label, "trial": trial.trial, "seed": scenario.seed, "status": result.status,
            "error": result.error, "values": values,
            "uncertainty": draw_factors(plant.uncertainty, scenario.seed) if plant.uncertainty else {},
            "dummy_mass_azimuth_deg": math.degrees(dummy.azimuth) if dummy else None, "series": series}


def run_trial(trial: Trial) -> dict:
    """Worker task: run one trial on its controller's backend Simulation, write, summarise."""
    try:
        return summarise(trial, make_simulation(trial.scenario).run())
    except Exception as err:  # noqa: BLE001 - a failing trial is recorded, the study goes on
        return failed_summary(trial, error_line(err))


def _handle(trial: Trial, res) -> dict:
    """Worker, batch shards: write and summarise one trial's result."""
    return failed_summary(trial, error_line(res)) if isinstance(res, BaseException) else summarise(trial, res)


def run_trials(trials: list[Trial], workers: int, on_summary: OnSummary, *, batch: bool) -> None:
    """Run every trial on ``workers`` processes; ``on_summary`` gets each trial's summary
    (in this process) as it arrives. ``batch``: on mujoco.batch shards (see the module
    docstring). Ctrl-C stops the workers and raises KeyboardInterrupt."""
    if not batch:
        warm_up(t.scenario for t in trials)  # inherited by the forked workers
        run_pool(run_trial, trials, workers, on_result=on_summary,
                 on_crash=lambda trial, err: on_summary(failed_summary(trial, error_line(err))))
        return
    run_batch_shards(_handle, [(t, t.scenario) for t in trials], workers, on_result=on_summary,
                     on_crash=lambda trial, err: on_summary(failed_summary(trial, error_line(err))))
