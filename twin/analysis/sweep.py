"""Parameter sweeps: a base scenario plus axes -> many runs -> DIR/results.csv.

Sweep file (YAML; unknown keys are errors)::

    name: sweep_sta3_robustness
    base: sta3_tracking.yaml        # a scenario file, relative to this file (or `scenario: {...}`)
    set: {duration: 30.0}           # optional overrides of the base, key.path: value
    grid:                           # every combination, in file order (last axis fastest)
      controller.pitch.k1,controller.yaw.k1: [0.25, 0.5, 1.0]   # one axis, several keys
      plant.motor_lag: [0.10, 0.155, 0.20]
    random:                         # optional draws per run, reproducible from `seed`
      seed: 7
      axes:
        plant.overrides.Dp: {uniform: [0.0018, 0.0022]}
        plant.overrides.Jp: {normal: [0.0232, 0.0010]}     # mean, standard deviation
    trials: 2                       # runs per grid point; trial t uses scenario seed + t

Key paths are those of ``aero2-twin run --set`` (list items by index:
``disturbances.0.amplitude``). The run list is deterministic: run ``i`` draws its random
values from ``numpy.random.default_rng([seed, i])``, so it does not depend on the
backend, the worker count or which runs were already done.

Backends (every one gives the same results table):

* ``batch``: one process, ``mujoco.batch.Batch`` on N threads with the compiled
  callback (:mod:`twin.sim.batch`); the default when every run's law has a compiled form.
* ``local``: a process pool of N workers, one run per task with the scenario's own
  ``controller.backend``; the callback is set and cleared inside each task.
* ``ray``: the same tasks as Ray remote functions; ``address`` joins a cluster, none
  starts a local one with N CPUs (shut down when the sweep ends, on errors and Ctrl-C
  too). Optional extra: ``pip install 'aero2-twin[cluster]'``.

Outputs in DIR: ``runs/<id>/metrics.json`` per run (its parameters, status, error, wall
time and every metric; with ``logs`` also log.mcap and scenario.yaml), ``results.csv``
(one row per run), ``sweep.json`` (what the run list was made from). Each file is
written atomically; results.csv is rebuilt from the metrics.json files, so after Ctrl-C
DIR holds exactly the runs that finished. Every run's scenario is validated when the file
is loaded (``aero2-twin validate`` too): a key path the scenario does not know, or a value
written in the file (``grid``, ``set``) that it refuses, is a one-line
:class:`~twin.config.errors.ScenarioError` naming the sweep file and the axis before anything runs;
a random draw out of range fails only its own run (unless every draw does), recorded like
the failures below. A run that fails once running (a
model that cannot be built, non-finite state) is recorded with status ``failed`` and its
error; ``resume`` skips every run already recorded and runs only the missing ones.

The ``--plot`` map takes numeric axes (ticks in increasing order) and categorical ones
(``plant.stiffness: [gravity, spring]``: one tick per value, in file order).
"""

from __future__ import annotations

import concurrent.futures as cf
import copy
import csv
import hashlib
import io
import json
import math
import multiprocessing
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import numpy as np
import yaml
from pydantic import Discriminator, Field, Tag, ValidationError, model_validator

from twin.config.strict import StrictModel
from twin.config.errors import KeyedError, ScenarioError
from twin.config.yaml_load import file_kind
from twin.io.files import write_atomic
from twin.config.scenario import apply_set, load_yaml, parse_scenario, validation_error

__all__ = ["SweepSpec", "SweepRun", "load_sweep", "run_sweep", "SweepSummary", "plot_rmse_map",
           "execute_run", "BACKENDS", "RAY_MISSING"]

Backend = Literal["batch", "local", "ray"]
BACKENDS = ("batch", "local", "ray")
RAY_MISSING = ("the ray backend needs Ray, an optional extra: pip install 'aero2-twin[cluster]' "
               "(or pip install 'ray>=2.9')")
LEAD_COLUMNS = ("run", "trial", "seed")
TAIL_COLUMNS = ("status", "error", "wall_s", "simulated_s")
MAX_RUNS = 10_000  # runs of one sweep file


class _Uniform(StrictModel):
    uniform: list[float] = Field(min_length=2, max_length=2)

    @model_validator(mode="after")
    def _ordered(self) -> "_Uniform":
        if self.uniform[1] < self.uniform[0]:
            raise KeyedError("uniform", f"expected [low, high] with low <= high, got {self.uniform}")
        return self


class _Normal(StrictModel):
    normal: list[float] = Field(min_length=2, max_length=2)

    @model_validator(mode="after")
    def _std(self) -> "_Normal":
        if self.normal[1] < 0:
            raise KeyedError("normal", f"expected [mean, std] with std >= 0, got {self.normal}")
        return self


def _distribution(value: Any) -> str | None:
    for name in ("uniform", "normal"):
        if isinstance(value, dict) and name in value or isinstance(value, (_Uniform, _Normal)) \
                and hasattr(value, name):
            return f"_{name}"  # a tag that is no key of the file: dropped from error key paths
    return None


_Distribution = Annotated[
    Union[Annotated[_Uniform, Tag("_uniform")], Annotated[_Normal, Tag("_normal")]],
    Discriminator(_distribution, custom_error_type="distribution",
                  custom_error_message="expected {uniform: [low, high]} or {normal: [mean, std]}"),
]


class _Random(StrictModel):
    seed: int = Field(default=0, ge=0)
    axes: dict[str, _Distribution] = Field(default_factory=dict)


class SweepSpec(StrictModel):
    """A validated sweep file (see the module docstring)."""

    name: str
    description: str = ""
    base: str | None = None
    scenario: dict[str, Any] | None = None
    set: dict[str, Any] = Field(default_factory=dict)
    grid: dict[str, list[Any]] = Field(default_factory=dict)
    random: _Random | None = None
    trials: int = Field(default=1, ge=1)


@dataclass(frozen=True)
class SweepRun:
    """One run of the list: its index, parameter values (by column) and scenario mapping."""

    index: int
    trial: int
    seed: int
    params: dict[str, Any]
    raw: dict[str, Any] = field(repr=False)

    @property
    def id(self) -> str:
        return f"{self.index:05d}"


def _assign(raw: dict, key: str, value: Any, source: str) -> dict:
    text = yaml.safe_dump(value, default_flow_style=True).strip()
    if text.endswith("\n..."):
        text = text[:-4].strip()
    out = raw
    for k in key.split(","):
        out = apply_set(out, f"{k.strip()}={text}", source)
    return out


def load_sweep(path: str | Path) -> tuple[SweepSpec, list[SweepRun]]:
    """Validate a sweep file and expand it into its deterministic run list."""
    path = Path(path)
    source = str(path)
    raw = load_yaml(path)
    if not isinstance(raw, dict):
        raise ScenarioError(source, "", "expected a mapping of sweep keys at the top level")
    if file_kind(raw) in ("scenario", "compare"):
        raise ScenarioError(source, "", f"expected a sweep file; this looks like a {file_kind(raw)} file "
                                        f"(run it with: aero2-twin {'run' if file_kind(raw) == 'scenario' else 'compare'} {source})")
    try:
        spec = SweepSpec.model_validate(raw)
    except ValidationError as err:
        raise validation_error(err, raw, source) from None
    if (spec.base is None) == (spec.scenario is None):
        raise ScenarioError(source, "base", "expected exactly one of base (a scenario file) or scenario (inline)")
    if spec.base is not None:
        base_source, base_prefix = str(path.parent / spec.base), ""
        base = load_yaml(path.parent / spec.base)
        if not isinstance(base, dict):
            raise ScenarioError(base_source, "", "expected a scenario mapping")
    else:
        base_source, base_prefix = source, "scenario."
        base = copy.deepcopy(spec.scenario)
    for key, value in spec.set.items():
        base = _assign(base, key, value, source)
    for key, values in spec.grid.items():
        if not values:
            raise ScenarioError(source, f"grid.{key}", "expected a non-empty list of values")
    base_seed = base.get("seed", 0)
    if not isinstance(base_seed, int) or base_seed < 0:
        raise ScenarioError(source, "seed", "expected a non-negative integer seed in the base scenario")
    n_runs = math.prod(len(v) for v in spec.grid.values()) * spec.trials  # counted before expanding
    if n_runs > MAX_RUNS:
        raise ScenarioError(source, "grid", f"the sweep has {n_runs:.3g} runs (grid x trials); expected at "
                                            f"most {MAX_RUNS} (validating each takes about a millisecond)")
    grid_keys = list(spec.grid)
    combos = [dict(zip(grid_keys, c)) for c in _product([spec.grid[k] for k in grid_keys])]
    runs: list[SweepRun] = []
    for combo in combos:
        for trial in range(spec.trials):
            i = len(runs)
            params = dict(combo)
            if spec.random is not None:
                rng = np.random.default_rng([spec.random.seed, i])
                for key, dist in spec.random.axes.items():
                    if isinstance(dist, _Uniform):
                        params[key] = float(rng.uniform(*dist.uniform))
                    else:
                        params[key] = float(rng.normal(*dist.normal))
            run_raw = base
            for key, value in params.items():
                run_raw = _assign(run_raw, key, value, source)
            seed = base_seed + trial
            run_raw = {**run_raw, "seed": seed, "name": f"{base.get('name', spec.name)}_{i:05d}"}
            runs.append(SweepRun(i, trial, seed, params, run_raw))
    axes = ([f"random.axes.{k}" for k in (spec.random.axes if spec.random else {})][::-1]
            + [f"grid.{k}" for k in spec.grid][::-1] + [f"set.{k}" for k in spec.set][::-1])
    drawn_errors = []
    for run in runs:  # every run's scenario: a key path or a written value it refuses is an error here
        try:
            parse_scenario(run.raw, source)
        except ScenarioError as err:
            named = _axis_error(err, axes, run, source, base_source, base_prefix)
            if not named.key.startswith("random.axes."):
                raise named from None
            drawn_errors.append(named)  # a random draw out of range fails only its own run...
    if drawn_errors and len(drawn_errors) == len(runs):
        raise drawn_errors[0]  # ...unless no draw at all is valid: then the axis itself is wrong
    return spec, runs


def _axis_error(err: ScenarioError, axes: list[str], run: SweepRun, source: str, base_source: str,
                base_prefix: str) -> ScenarioError:
    """``err`` (of one run's scenario) as one line naming the sweep axis that set the key
    (last assignment first), else the run's values, else the base scenario."""
    key = err.key

    def paths(axis: str) -> list[str]:
        return [p.strip() for p in axis.split(".", 2 if axis.startswith("random.") else 1)[-1].split(",")]

    for below in (True, False):  # the key set by an axis (or below it), then a key above an axis
        for axis in axes:
            for p in paths(axis):
                if (below and (key == p or key.startswith(p + "."))) or (not below and p.startswith(key + ".")):
                    return ScenarioError(source, axis, err.expected if key == p else f"{key}: {err.expected}")
    if run.params:
        values = ", ".join(f"{k} = {v!r}" for k, v in run.params.items())
        return ScenarioError(source, key, f"{err.expected} (run {run.id}: {values})")
    return ScenarioError(base_source, f"{base_prefix}{key}" if key else base_prefix.rstrip("."), err.expected)


def _product(lists: list[list[Any]]) -> list[tuple]:
    out: list[tuple] = [()]
    for values in lists:
        out = [c + (v,) for c in out for v in values]
    return out


def fingerprint(runs: Sequence[SweepRun]) -> str:
    text = json.dumps([r.raw for r in runs], sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# ---- one run -------------------------------------------------------------------------

def _record(run: SweepRun, status: str, error: str | None, wall_s: float, metrics: dict | None,
            simulated_s: float) -> dict:
    return {"sweep": {"run": run.index, "id": run.id, "trial": run.trial, "seed": run.seed,
                      "params": run.params},
            "status": status, "error": error, "wall_s": wall_s, "simulated_s": simulated_s,
            "metrics": metrics}


def _finish(run: SweepRun, result, out_dir: Path | None, logs: bool) -> dict:
    """metrics.json record of a finished RunResult (written unless interrupted)."""
    from twin.sim.run import metrics_of, write_outputs

    if result.status == "interrupted":
        return _record(run, "interrupted", result.error, result.wall_s, None, 0.0)
    metrics = None
    run_dir = out_dir / "runs" / run.id if out_dir is not None else None
    if result.recording.n >= 2:
        if logs and run_dir is not None:
            run_dir.mkdir(parents=True, exist_ok=True)
            metrics = write_outputs(result, run_dir)
        else:
            metrics = metrics_of(result)
        for k in ("scenario", "status", "error", "wall_s", "realtime_factor", "log_write_s", "simulated_s"):
            metrics.pop(k, None)
    simulated = result.recording.n * result.scenario.control_period
    rec = _record(run, result.status, result.error, result.wall_s, metrics, simulated)
    if run_dir is not None:
        run_dir.mkdir(parents=True, exist_ok=True)
        write_atomic(run_dir / "metrics.json", json.dumps(rec, indent=2))
    return rec


def _failed(run: SweepRun, err: BaseException, out_dir: Path | None) -> dict:
    rec = _record(run, "failed", f"{type(err).__name__}: {err}".splitlines()[0], 0.0, None, 0.0)
    if out_dir is not None:
        run_dir = out_dir / "runs" / run.id
        run_dir.mkdir(parents=True, exist_ok=True)
        write_atomic(run_dir / "metrics.json", json.dumps(rec, indent=2))
    return rec


_WORKER_CACHE: dict = {}
_BLAS_LIMITED = [False]


def single_threaded_blas() -> None:
    """Limit the OpenBLAS builds loaded by numpy and scipy to one thread (once per process).

    A law's set-up calls LAPACK on 4x4 matrices (pole placement, expm); OpenBLAS threads
    then spin-wait on the other cores and steal them from the workers stepping physics
    (measured here: two ``local`` workers at half speed each). Best effort, via ctypes.
    """
    if _BLAS_LIMITED[0]:
        return
    _BLAS_LIMITED[0] = True
    import ctypes

    try:
        with open("/proc/self/maps") as f:
            libs = {line.split()[-1] for line in f if "openblas" in line.lower() and line.split()[-1].startswith("/")}
    except OSError:  # pragma: no cover - not Linux
        return
    for path in libs:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for name in ("openblas_set_num_threads", "scipy_openblas_set_num_threads",
                     "openblas_set_num_threads64_", "scipy_openblas_set_num_threads64_"):
            fn = getattr(lib, name, None)
            if fn is not None:
                fn(1)


def execute_run(run: SweepRun, out_dir: str | None, logs: bool = False) -> dict:
    """One task of the ``local`` and ``ray`` backends: validate, simulate, record.

    The control callback is installed by the Simulation for the run and cleared at the
    end of the task, so a reused worker process starts every task clean.
    """
    import mujoco

    from twin.sim.run import make_simulation

    out = Path(out_dir) if out_dir is not None else None
    single_threaded_blas()
    try:
        scenario = parse_scenario(run.raw, f"run {run.id}")
        if scenario.controller.backend == "compiled":
            from twin.sim.compiled import CompiledSimulation

            if len(_WORKER_CACHE) > 64:
                _WORKER_CACHE.clear()
            # a reused worker keeps the models and law numbers of earlier tasks (read-only)
            sim = CompiledSimulation(scenario, source=f"run {run.id}", model_cache=_WORKER_CACHE)
        else:
            sim = make_simulation(scenario)
        result = sim.run()
        return _finish(run, result, out, logs)
    except KeyboardInterrupt:
        return _record(run, "interrupted", "interrupted by the user", 0.0, None, 0.0)
    except Exception as err:  # noqa: BLE001 - a failing run is recorded, the sweep goes on
        return _failed(run, err, out)
    finally:
        mujoco.set_mjcb_control(None)


# ---- the results table ---------------------------------------------------------------

def _flatten(prefix: str, value: Any, out: dict) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}" if prefix else str(k), v, out)
    elif isinstance(value, list):
        if prefix.startswith("reaching_time_s."):
            held = [r["settled_time_s"] for r in value if r.get("stays")]
            out[f"{prefix}.held_fraction"] = len(held) / len(value) if value else None
            out[f"{prefix}.max"] = max(held) if held else None
        else:
            out[prefix] = json.dumps(value)
    else:
        out[prefix] = value


def table_rows(records: Sequence[dict]) -> tuple[list[str], list[dict]]:
    """(columns, rows) of results.csv from metrics.json records, ordered by run."""
    rows, param_cols, metric_cols = [], [], []
    for rec in sorted(records, key=lambda r: r["sweep"]["run"]):
        s = rec["sweep"]
        row = {"run": s["run"], "trial": s["trial"], "seed": s["seed"]}
        for k, v in s["params"].items():
            row[k] = v
            if k not in param_cols:
                param_cols.append(k)
        for k in TAIL_COLUMNS:
            row[k] = rec[k]
        flat: dict = {}
        _flatten("", rec.get("metrics") or {}, flat)
        for k, v in flat.items():
            row[k] = v
            if k not in metric_cols:
                metric_cols.append(k)
        rows.append(row)
    return list(LEAD_COLUMNS) + param_cols + list(TAIL_COLUMNS) + metric_cols, rows


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, dict)):
        return json.dumps(v)
    return str(v)


def write_table(out_dir: Path, records: Sequence[dict]) -> Path:
    columns, rows = table_rows(records)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for row in rows:
        w.writerow([_cell(row.get(c)) for c in columns])
    path = out_dir / "results.csv"
    write_atomic(path, buf.getvalue())
    return path


def read_table(path: str | Path) -> tuple[list[str], list[dict[str, str]]]:
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        return list(reader.fieldnames or []), list(reader)


# ---- the sweep -----------------------------------------------------------------------

@dataclass
class SweepSummary:
    n_runs: int
    ran: int
    skipped: int
    ok: int
    failed: int
    interrupted: bool
    wall_s: float
    simulated_s: float
    backend: str
    workers: int
    table: Path | None

    @property
    def throughput(self) -> float:
        """Simulated seconds per wall second of this invocation."""
        return self.simulated_s / self.wall_s if self.wall_s > 0 else float("nan")


class _Progress:
    def __init__(self, total: int, stream=sys.stderr, enabled: bool = True) -> None:
        self.total, self.stream, self.enabled = total, stream, enabled
        self.done = self.failed = 0
        self.t0 = time.perf_counter()
        self._last = 0.0

    def update(self, rec: dict, force: bool = False) -> None:
        self.done += 1
        self.failed += rec["status"] == "failed"
        self.show(force)

    def show(self, force: bool = False) -> None:
        now = time.perf_counter()
        if not self.enabled or (not force and now - self._last < 0.25 and self.done < self.total):
            return
        self._last = now
        el = now - self.t0
        left = el / self.done * (self.total - self.done) if self.done else float("nan")
        width = 24
        fill = int(width * self.done / self.total) if self.total else width
        self.stream.write(f"\r  [{'#' * fill}{'.' * (width - fill)}] {self.done}/{self.total} runs, "
                          f"{self.failed} failed, {el:.1f} s, ~{left:.0f} s left ")
        self.stream.flush()

    def simulated(self, fraction: float) -> None:
        """Batch backend: runs end together per Batch, so show the simulated fraction too."""
        now = time.perf_counter()
        if not self.enabled or now - self._last < 0.25:
            return
        self._last = now
        el = now - self.t0
        left = el / fraction * (1 - fraction) if fraction > 0 else float("nan")
        self.stream.write(f"\r  {self.done}/{self.total} runs, {self.failed} failed, simulated "
                          f"{100 * fraction:.0f} %, {el:.1f} s, ~{left:.0f} s left ")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.total:
            self.show(force=True)
            self.stream.write("\n")


def default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def compilable(runs: Sequence[SweepRun]) -> bool:
    """Whether every (valid) run has a compiled form, i.e. can go to the batch backend."""
    from twin.sim.compiled import check_compilable

    for run in runs:
        try:
            sc = parse_scenario(run.raw)
        except ScenarioError:
            continue  # recorded as failed by any backend
        try:
            check_compilable(sc)
        except ScenarioError:
            return False
    return True


def run_sweep(path: str | Path, out_dir: str | Path, *, backend: Backend | None = None,
              workers: int | None = None, address: str | None = None, resume: bool = False,
              logs: bool = False, progress: bool = True) -> SweepSummary:
    """Run (or resume) the sweep of ``path`` into ``out_dir``; see the module docstring."""
    spec, runs = load_sweep(path)
    source = str(path)
    out = Path(out_dir)
    import scipy.linalg  # noqa: F401 - load scipy's OpenBLAS now, so that the limit reaches it

    single_threaded_blas()
    if backend is None:
        backend = "batch" if compilable(runs) else "local"
    if backend not in BACKENDS:
        raise ScenarioError(source, "--backend", f"expected one of {', '.join(BACKENDS)}, got {backend!r}")
    workers = workers or default_workers()
    fp = fingerprint(runs)
    manifest = out / "sweep.json"
    if out.exists() and not out.is_dir():
        raise ScenarioError(source, "--out", f"{out} is a file, expected a folder")
    if manifest.exists():
        old = json.loads(manifest.read_text())
        if not resume:
            raise ScenarioError(source, "--out", f"{out} already holds a sweep; pass --resume or another --out")
        if old.get("fingerprint") != fp:
            raise ScenarioError(source, "--resume", f"{out} holds another run list (the sweep file changed)")
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(manifest, json.dumps({"name": spec.name, "file": source, "fingerprint": fp,
                                        "runs": len(runs)}, indent=2))
    for stale in out.glob("runs/*/*.partial"):  # left by a worker killed mid-write
        stale.unlink()
    records: dict[int, dict] = _scan_records(out, runs) if resume else {}
    todo = [r for r in runs if r.index not in records]
    skipped = len(records)
    bar = _Progress(len(todo), enabled=progress)
    new: list[dict] = []
    last_table = [time.perf_counter()]

    def on_record(rec: dict) -> None:
        if rec["status"] == "interrupted":
            return  # not recorded: --resume runs it again
        records[rec["sweep"]["run"]] = rec
        new.append(rec)
        bar.update(rec)
        if time.perf_counter() - last_table[0] > 5.0:
            write_table(out, list(records.values()))
            last_table[0] = time.perf_counter()

    interrupted = False
    t0 = time.perf_counter()
    try:
        if todo:
            if backend == "batch":
                _sweep_batch(todo, out, logs, workers, on_record, bar.simulated)
            elif backend == "local":
                _sweep_local(todo, out, logs, workers, on_record)
            else:
                _sweep_ray(todo, out, logs, workers, address, on_record)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        wall = time.perf_counter() - t0
        bar.close()
        # the table is exactly the metrics.json files on disk (workers are stopped by now)
        table = write_table(out, list(_scan_records(out, runs).values()))
    return SweepSummary(len(runs), len(new), skipped, sum(r["status"] == "ok" for r in new),
                        sum(r["status"] == "failed" for r in new), interrupted, wall,
                        sum(r["simulated_s"] for r in new), backend, workers, table)


def _scan_records(out: Path, runs: Sequence[SweepRun]) -> dict[int, dict]:
    """The metrics.json records in ``out`` that belong to this run list, by run index."""
    records = {}
    for run in runs:
        f = out / "runs" / run.id / "metrics.json"
        if not f.exists():
            continue
        try:
            rec = json.loads(f.read_text())
        except json.JSONDecodeError:
            continue
        if rec.get("sweep", {}).get("params") == json.loads(json.dumps(run.params)):
            records[run.index] = rec
    return records


def _sweep_batch(todo: list[SweepRun], out: Path, logs: bool, nthread: int, on_record,
                 progress: Callable[[float], None] | None = None) -> None:
    from twin.sim.batch import run_batch

    valid: list[tuple[SweepRun, Any]] = []
    for run in todo:
        try:
            valid.append((run, parse_scenario(run.raw, f"run {run.id}")))
        except Exception as err:  # noqa: BLE001
            on_record(_failed(run, err, out))

    def handle(i: int, res) -> None:
        run = valid[i][0]
        if isinstance(res, BaseException):
            on_record(_failed(run, res, out))
        else:
            on_record(_finish(run, res, out, logs))

    if valid:
        run_batch([sc for _, sc in valid], nthread=nthread, on_result=handle, progress=progress, recycle=True)


def _sweep_local(todo: list[SweepRun], out: Path, logs: bool, workers: int, on_record) -> None:
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
    if ctx.get_start_method() == "fork" and any(
            isinstance(run.raw.get("controller"), dict) and run.raw["controller"].get("backend") == "compiled"
            for run in todo):
        from twin.sim.compiled import callback_pointer

        callback_pointer()  # built once here, inherited by the forked workers
    pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx)
    try:
        futures = {pool.submit(execute_run, run, str(out), logs): run for run in todo}
        for fut in cf.as_completed(futures):
            try:
                rec = fut.result()
            except Exception as err:  # noqa: BLE001 - a worker died: record and go on
                rec = _failed(futures[fut], err, out)
            on_record(rec)
        pool.shutdown(wait=True)
    except BaseException:
        procs = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in procs:  # tasks already queued to a worker cannot be cancelled: stop the workers
            proc.terminate()
        for proc in procs:
            proc.join(timeout=5)
        raise


def _sweep_ray(todo: list[SweepRun], out: Path, logs: bool, workers: int, address: str | None,
               on_record) -> None:
    try:
        import ray
    except ImportError:
        raise ScenarioError("--backend ray", "", RAY_MISSING) from None
    started = False  # a local Ray this sweep started: shut down at the end, errors and Ctrl-C included
    if not ray.is_initialized():
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            root = str(Path(__file__).resolve().parents[2])
            path = os.pathsep.join([root] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])
            started = True
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False,
                     runtime_env={"env_vars": {"PYTHONPATH": path}})
    pending: dict = {}
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(execute_run)
        pending = {remote.remote(run, str(out), logs): run for run in todo}
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                run = pending.pop(ref)
                try:
                    rec = ray.get(ref)
                except Exception as err:  # noqa: BLE001 - a task died: record and go on
                    rec = _failed(run, err, out)
                on_record(rec)
    except BaseException:
        for ref in pending:
            try:
                ray.cancel(ref, force=True)
            except Exception:  # noqa: BLE001 - Ray going down: the shutdown below stops the rest
                pass
        raise
    finally:
        if started:
            ray.shutdown()


# ---- the RMSE map --------------------------------------------------------------------

def axis_values(cells: Sequence[str]) -> tuple[list[str], list[str]]:
    """(distinct values, tick labels) of one parameter column: numbers in increasing order
    (labels ``%g``), else categories (``gravity``, ``spring``, ...) in the order they first occur."""
    values = list(dict.fromkeys(cells))

    def number(v: str) -> float | None:
        try:
            f = float(v)
        except ValueError:
            return None
        return f if math.isfinite(f) else None

    nums = [number(v) for v in values]
    if values and all(n is not None for n in nums):
        order = sorted(range(len(values)), key=lambda i: nums[i])
        return [values[i] for i in order], [f"{nums[i]:g}" for i in order]
    return values, [v if v else "(none)" for v in values]


def plot_rmse_map(results_csv: str | Path, out_png: str | Path, *, x: str | None = None,
                  y: str | None = None) -> Path:
    """Heat maps of the pitch and yaw RMSE (deg) over two parameter columns.

    x, y default to the first two parameter columns of the table; runs that differ in the
    other columns (and trials) are averaged; failed runs are left out (grey cells).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    columns, rows = read_table(results_csv)
    params = columns[len(LEAD_COLUMNS):columns.index("status")]
    x = x or (params[0] if params else None)
    y = y or (params[1] if len(params) > 1 else None)
    if x is None:
        raise ValueError("the table has no parameter column to plot against")

    def num(v: str) -> float:
        try:
            return float(v)
        except ValueError:
            return float("nan")

    xs, xlabels = axis_values([r[x] for r in rows])
    ys, ylabels = axis_values([r[y] for r in rows]) if y else ([""], [""])
    xi, yi = {v: j for j, v in enumerate(xs)}, {v: i for i, v in enumerate(ys)}
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    for ax, axis in zip(axes, ("pitch", "yaw")):
        grid = np.full((len(ys), len(xs)), np.nan)
        sums: dict[tuple[int, int], list[float]] = {}
        for r in rows:
            v = num(r.get(f"rmse_deg.{axis}", ""))
            if r["status"] != "ok" or not math.isfinite(v):
                continue
            key = (yi[r[y]] if y else 0, xi[r[x]])
            sums.setdefault(key, []).append(v)
        for (i, j), vals in sums.items():
            grid[i, j] = float(np.mean(vals))
        cmap = plt.get_cmap("viridis").with_extremes(bad="lightgrey")
        im = ax.imshow(np.ma.masked_invalid(grid), origin="lower", aspect="auto", cmap=cmap)
        ax.set_xticks(range(len(xs)), xlabels)
        ax.set_yticks(range(len(ys)), ylabels)
        ax.set_xlabel(x)
        ax.set_ylabel(y or "")
        for (i, j), vals in sums.items():
            ax.text(j, i, f"{np.mean(vals):.2f}", ha="center", va="center", color="w", fontsize=8)
        ax.set_title(f"{axis} RMSE (deg), mean over other axes")
        fig.colorbar(im, ax=ax)
    out_png = Path(out_png)
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    return out_png
