"""Repeated-trial comparison of control laws (seed 001's study): ``aero2-twin compare FILE``.

A compare file names a base scenario and the controllers to compare::

    name: compare_seed001
    description: ...
    base: compare_seed001_base.yaml     # a scenario file (relative to this file) or an inline mapping;
                                        # its `controller` key, if any, is replaced
    trials: 8                           # default 8; --trials overrides
    spectrum: {min_hz: 0.5, max_hz: 50} # band searched for the error's dominant frequency
    controllers:                        # label -> a scenario `controller` section
      pd: {type: pd, pitch: {kp: 2.25, kd: 3.0}, yaw: {kp: 2.25, kd: 3.0}}
      proposed: {type: pi_observer_smc, poles: fast}

Trial ``i`` of every controller runs the base scenario with ``seed = base seed + i``, so
the uncertainty draw, the noise and the dummy mass's initial swing differ between trials
and are the same for every controller within a trial (common random numbers). Each
trial runs in a worker process (``mjcb_control`` is process-global), ``--workers`` at once,
on the Simulation of each controller's ``backend`` (``python`` or ``compiled``). A trial
that fails (a law that cannot be built, non-finite state, a worker that dies) is recorded
with status ``failed`` and its error, and the others go on; the statistics are over the
trials that finished. Ctrl-C stops the workers and raises KeyboardInterrupt.

Outputs in DIR (each written atomically):

* ``runs/<label>/trial_<i>/``: log.mcap, metrics.json, scenario.yaml of every run (a trial
  that raised: metrics.json with its status and error only);
* ``comparison.json``: per controller, mean and standard deviation (sample, ddof = 1;
  0 for one trial) over the trials that finished of ``rmse_deg.{pitch,yaw}``,
  ``control_effort``, ``max_abs_voltage.{front,back}``, ``saturation_fraction.{front,back}``,
  ``chattering.{front,back}`` and ``dominant_frequency_hz.{pitch,yaw}`` (the peak of the
  tracking error's Hann-windowed, detrended amplitude spectrum over t >= settle_window,
  within the spectrum band), plus every trial's values, its uncertainty draw and status;
* ``comparison.csv``: the same means and deviations, one row per controller;
* ``boxplots.png``: RMSE per axis and control effort per controller (as seed 001 Fig. 9);
* ``errors.png``: mean +- 1 std over trials of the tracking error in time (as Fig. 8).

Bad input (file, key path, expectation) raises :class:`~twin.config.errors.ScenarioError`
before anything is written.
"""

from __future__ import annotations

import concurrent.futures as cf
import csv
import io
import json
import math
import multiprocessing
import os
import re
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import Field, PositiveFloat, PositiveInt, ValidationError, model_validator

from twin.config.strict import StrictModel
from twin.config.errors import ScenarioError
from twin.io.files import write_atomic
from twin.config.scenario import Scenario, _KeyedError, load_yaml, parse_scenario, validation_error
from twin.config.yaml_load import file_kind

__all__ = ["CompareSpec", "load_compare", "run_compare", "METRIC_KEYS", "dominant_frequency"]

R2D = 180.0 / math.pi
METRIC_KEYS = ("rmse_deg.pitch", "rmse_deg.yaw", "control_effort", "max_abs_voltage.front",
               "max_abs_voltage.back", "saturation_fraction.front", "saturation_fraction.back",
               "chattering.front", "chattering.back", "dominant_frequency_hz.pitch",
               "dominant_frequency_hz.yaw")
_LABEL = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


class SpectrumConfig(StrictModel):
    min_hz: PositiveFloat = 0.5
    max_hz: PositiveFloat = 50.0

    @model_validator(mode="after")
    def _check(self) -> "SpectrumConfig":
        if self.max_hz <= self.min_hz:
            raise _KeyedError("max_hz", "expected more than min_hz")
        return self


class CompareFile(StrictModel):
    name: str
    description: str = ""
    base: str | dict[str, Any]
    trials: PositiveInt = 8
    spectrum: SpectrumConfig = Field(default_factory=SpectrumConfig)
    controllers: dict[str, dict[str, Any]] = Field(min_length=1)

    @model_validator(mode="after")
    def _check(self) -> "CompareFile":
        for label in self.controllers:
            if not _LABEL.match(label):
                raise _KeyedError(f"controllers.{label}",
                                  "expected a label of letters, digits, '_', '.', '-' (it names a folder)")
        return self


@dataclass(frozen=True)
class CompareSpec:
    """A validated compare file: one scenario per controller label (seed = the base seed)."""

    name: str
    description: str
    trials: int
    scenarios: dict[str, Scenario]
    spectrum: SpectrumConfig
    source: str


def load_compare(path: str | Path, *, trials: int | None = None) -> CompareSpec:
    """Read and validate a compare file and its base scenario (raises ScenarioError)."""
    source = str(path)
    raw = load_yaml(path)
    if not isinstance(raw, dict):
        raise ScenarioError(source, "", "expected a mapping of compare keys at the top level")
    if file_kind(raw) in ("scenario", "sweep"):
        raise ScenarioError(source, "", f"expected a compare file; this looks like a {file_kind(raw)} file "
                                        f"(run it with: aero2-twin {'run' if file_kind(raw) == 'scenario' else 'sweep'} {source})")
    try:
        spec = CompareFile.model_validate(raw)
    except ValidationError as err:
        raise validation_error(err, raw, source) from None
    if trials is not None and trials < 1:
        raise ScenarioError(source, "--trials", f"expected a positive number of trials, got {trials}")
    if isinstance(spec.base, str):
        base_path = Path(path).parent / spec.base
        base_raw = load_yaml(base_path)
        base_source, prefix = str(base_path), ""
        if not isinstance(base_raw, dict):
            raise ScenarioError(base_source, "", "expected a mapping of scenario keys at the top level")
    else:
        base_raw, base_source, prefix = spec.base, source, "base."
    scenarios = {}
    for label, ctrl in spec.controllers.items():
        merged = {**base_raw, "controller": ctrl}
        try:
            scenarios[label] = parse_scenario(merged, base_source)  # builds it too (compiled form included)
        except ScenarioError as err:
            if err.key == "controller" or err.key.startswith("controller."):
                raise ScenarioError(source, f"controllers.{label}{err.key[len('controller'):]}",
                                    err.expected) from None
            raise ScenarioError(err.source, f"{prefix}{err.key}" if err.key else prefix.rstrip("."),
                                err.expected) from None
    return CompareSpec(spec.name, spec.description, trials or spec.trials, scenarios, spec.spectrum, source)


def dominant_frequency(t: np.ndarray, e: np.ndarray, min_hz: float, max_hz: float) -> float | None:
    """Frequency (Hz) of the largest peak of e's detrended, Hann-windowed amplitude spectrum in the band."""
    from scipy.signal import detrend

    if len(e) < 16 or not np.all(np.isfinite(e)):
        return None
    dt = float(t[1] - t[0])
    x = detrend(e) * np.hanning(len(e))
    spec = np.abs(np.fft.rfft(x))
    f = np.fft.rfftfreq(len(e), dt)
    band = (f >= min_hz) & (f <= max_hz)
    if not band.any():
        return None
    return float(f[band][int(np.argmax(spec[band]))])


def _failed_trial(task: dict, error: str) -> dict:
    return {"label": task["label"], "trial": task["trial"], "seed": task["scenario"].get("seed"),
            "status": "failed", "error": error, "values": dict.fromkeys(METRIC_KEYS),
            "uncertainty": None, "dummy_mass_azimuth_deg": None, "series": None}


def _error_line(err: BaseException) -> str:
    return (f"{type(err).__name__}: {err}".splitlines() or [type(err).__name__])[0]


def _worker_init() -> None:
    """Pool workers leave Ctrl-C to the parent, which stops them (no tracebacks from them)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _trial(task: dict) -> dict:
    """Worker: run one trial, write its outputs, return its summary (runs in a child process).

    An exception (a law that cannot be built, a model that does not compile, ...) is
    recorded as a failed trial: its folder gets a metrics.json with status and error.
    """
    import mujoco

    try:
        return _run_trial(task)
    except Exception as err:  # noqa: BLE001 - a failing trial is recorded, the study goes on
        res = _failed_trial(task, _error_line(err))
        try:
            out = Path(task["out_dir"])
            out.mkdir(parents=True, exist_ok=True)
            write_atomic(out / "metrics.json", json.dumps(
                {"scenario": task["scenario"].get("name"), "status": "failed", "error": res["error"]}, indent=2))
        except OSError:
            pass
        return res
    finally:
        mujoco.set_mjcb_control(None)  # a reused worker starts clean


def _run_trial(task: dict) -> dict:
    from twin.sim.run import make_simulation, write_outputs

    scenario = parse_scenario(task["scenario"], task["label"])
    sim = make_simulation(scenario)  # controller.backend: python or compiled
    result = sim.run()
    metrics = write_outputs(result, task["out_dir"])
    rec = result.recording
    t = rec["t"]
    after = t >= scenario.metrics.settle_window
    values: dict[str, float | None] = {}
    for key in METRIC_KEYS:
        group, _, sub = key.partition(".")
        if group == "dominant_frequency_hz":
            e = (rec[f"state.{sub}"] - rec[f"ref.{sub}"])[after] * R2D
            values[key] = dominant_frequency(t[after], e, task["min_hz"], task["max_hz"])
        else:
            v = metrics[group][sub] if sub else metrics[group]
            values[key] = None if v is None else float(v)
    every = max(1, int(round(scenario.controller.rate / scenario.log.rate)))
    series = {"t": t[::every].tolist(),
              "pitch": ((rec["state.pitch"] - rec["ref.pitch"]) * R2D)[::every].tolist(),
              "yaw": ((rec["state.yaw"] - rec["ref.yaw"]) * R2D)[::every].tolist()}
    uncertainty = getattr(sim, "uncertainty_factors", None)
    if uncertainty is None:  # the compiled Simulation: the same draw as twin.sim.runtime makes
        from twin.plant.uncertainty import draw_factors

        unc = scenario.plant.uncertainty
        uncertainty = draw_factors(unc, scenario.seed) if unc else {}
    dummy = getattr(sim, "dummy_mass", None)
    return {"label": task["label"], "trial": task["trial"], "seed": scenario.seed, "status": result.status,
            "error": result.error, "values": values, "uncertainty": uncertainty,
            "dummy_mass_azimuth_deg": math.degrees(dummy.azimuth) if dummy else None,
            "series": series}


def _stats(xs: list[float]) -> dict[str, float | None]:
    if not xs:
        return {"mean": None, "std": None}
    a = np.asarray(xs, dtype=float)
    return {"mean": float(a.mean()), "std": float(a.std(ddof=1)) if a.size > 1 else 0.0}


def _run_trials(tasks: list[dict], n_workers: int, progress: Callable[[dict], None] | None) -> list[dict]:
    """Every task's summary; a worker that dies is a failed trial. On Ctrl-C (or any error
    here) the workers are stopped before the exception goes on."""
    import signal

    results: list[dict] = []
    ctx = multiprocessing.get_context("spawn")
    pool = cf.ProcessPoolExecutor(max_workers=n_workers, mp_context=ctx, initializer=_worker_init)
    try:
        # the workers start with SIGINT ignored (kept across exec, so also while they import);
        # the pool spawns them in submit()
        old = signal.getsignal(signal.SIGINT)
        mask = threading.current_thread() is threading.main_thread() and old is not None
        if mask:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            futures = {pool.submit(_trial, task): task for task in tasks}
        finally:
            if mask:
                signal.signal(signal.SIGINT, old)
        for fut in cf.as_completed(futures):
            try:
                res = fut.result()
            except Exception as err:  # noqa: BLE001 - the worker process died: record and go on
                res = _failed_trial(futures[fut], _error_line(err))
            results.append(res)
            if progress:
                progress(res)
        pool.shutdown(wait=True)
    except BaseException:
        procs = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in procs:  # a running trial cannot be cancelled: stop its worker
            proc.terminate()
        for proc in procs:
            proc.join(timeout=5)
        raise
    return results


def run_compare(spec: CompareSpec, out_dir: str | Path, *, workers: int | None = None,
                progress: Callable[[dict], None] | None = None) -> dict:
    """Run every controller's trials in worker processes and write the outputs (module docstring)."""
    out = Path(out_dir)
    labels = list(spec.scenarios)
    tasks = []
    for label in labels:
        sc = spec.scenarios[label]
        base = sc.model_dump(mode="json")
        for i in range(spec.trials):
            run_dir = out / "runs" / label / f"trial_{i}"
            tasks.append({"label": label, "trial": i, "scenario": {**base, "seed": sc.seed + i},
                          "out_dir": str(run_dir), "min_hz": spec.spectrum.min_hz, "max_hz": spec.spectrum.max_hz})
    for task in tasks:
        Path(task["out_dir"]).mkdir(parents=True, exist_ok=True)
    n_workers = max(1, min(workers or (os.cpu_count() or 1), len(tasks)))
    results = _run_trials(tasks, n_workers, progress)
    results.sort(key=lambda r: (labels.index(r["label"]), r["trial"]))

    summary: dict[str, Any] = {"name": spec.name, "description": spec.description, "source": spec.source,
                               "trials": spec.trials, "base_seed": spec.scenarios[labels[0]].seed,
                               "metric_keys": list(METRIC_KEYS), "controllers": {}}
    for label in labels:
        mine = [r for r in results if r["label"] == label]
        ok = [r for r in mine if r["status"] == "ok"]
        summary["controllers"][label] = {
            "type": spec.scenarios[label].controller.type,
            "n_ok": len(ok), "n_failed": len(mine) - len(ok),
            "metrics": {k: _stats([r["values"][k] for r in ok if r["values"][k] is not None]) for k in METRIC_KEYS},
            "trials": [{k: r[k] for k in ("trial", "seed", "status", "error", "values", "uncertainty",
                                          "dummy_mass_azimuth_deg")} for r in mine],
        }
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "comparison.json", json.dumps(summary, indent=2).encode())
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["controller", "type", "n_ok", "n_failed"] + [f"{k}_{s}" for k in METRIC_KEYS for s in ("mean", "std")])
    for label, c in summary["controllers"].items():
        w.writerow([label, c["type"], c["n_ok"], c["n_failed"]] +
                   ["" if c["metrics"][k][s] is None else f"{c['metrics'][k][s]:.6g}"
                    for k in METRIC_KEYS for s in ("mean", "std")])
    write_atomic(out / "comparison.csv", buf.getvalue().encode())
    _plots(results, labels, out)
    return summary


def _plots(results: list[dict], labels: list[str], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2))
    for ax, key, title in zip(axes, ("rmse_deg.pitch", "rmse_deg.yaw", "control_effort"),
                              ("pitch RMSE (deg)", "yaw RMSE (deg)", "control effort (V)")):
        data = [[r["values"][key] for r in results if r["label"] == lb and r["status"] == "ok"
                 and r["values"][key] is not None] for lb in labels]
        ax.boxplot([d if d else [np.nan] for d in data])
        ax.set_xticks(range(1, len(labels) + 1), labels, rotation=30, ha="right")
        ax.set_title(title)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    write_atomic(out / "boxplots.png", buf.getvalue())

    fig, axes = plt.subplots(2, 1, figsize=(11, 6.5), sharex=True)
    for ax, axis in zip(axes, ("pitch", "yaw")):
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
    axes[0].legend(loc="upper right", fontsize=8, ncol=3)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle("tracking error: mean +- 1 std over trials")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    write_atomic(out / "errors.png", buf.getvalue())
