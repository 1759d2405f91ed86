"""Parameter sweeps: a base scenario plus axes -> many runs -> DIR/results.csv (``aero2-twin sweep``).

The pieces, one job each:

* the file and its run list: :mod:`twin.config.sweep_spec`, :mod:`twin.config.sweep_runs`;
* where the runs execute (``batch``, ``local``, ``ray``): :mod:`twin.pipeline.sweep_executors`;
* one run's ``runs/<id>/metrics.json``: :mod:`twin.pipeline.sweep_records`;
* the output folder across invocations (``--resume``): :mod:`twin.pipeline.sweep_resume`;
* ``results.csv``: :mod:`twin.pipeline.sweep_table`; the ``--plot`` map: :mod:`twin.pipeline.sweep_plot`.

Outputs in DIR: ``runs/<id>/metrics.json`` per run (its parameters, status, error, wall
time and every metric; with ``logs`` also log.mcap and scenario.yaml), ``results.csv``
(one row per run), ``sweep.json`` (what the run list was made from). Each file is
written atomically; results.csv is rebuilt from the metrics.json files, so after Ctrl-C
DIR holds exactly the runs that finished. A run that fails once running (a model that
cannot be built, non-finite state) is recorded with status ``failed`` and its error;
``resume`` skips every run already recorded and runs only the missing ones.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from twin.pipeline.fwmav_sweep import is_fwmav_run
from twin.pipeline.sweep_executors import EXECUTORS, Executor, compilable, run_on
from twin.pipeline.sweep_resume import open_folder, scan_records
from twin.pipeline.sweep_table import write_table
from twin.core.errors import ScenarioError
from twin.config.sweep_runs import SweepRun
from twin.config.sweep_spec import ControllerBackend, SweepSpec, load_sweep
from twin.sim.pool import default_workers, single_threaded_blas

__all__ = ["run_sweep", "SweepSummary", "default_executor"]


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
    executor: str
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
        """Batch executor: runs end together per Batch, so show the simulated fraction too."""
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


def default_executor(runs: Sequence[SweepRun]) -> Executor:
    """``batch`` when the runs can go there (:mod:`twin.pipeline.batchable`), else ``local``."""
    return "batch" if compilable(runs) else "local"


def run_sweep(path: str | Path, out_dir: str | Path, *, executor: Executor | None = None,
              backend: ControllerBackend | None = None, workers: int | None = None, address: str | None = None,
              resume: bool = False, logs: bool = False, progress: bool = True,
              loaded: tuple[SweepSpec, list[SweepRun]] | None = None) -> SweepSummary:
    """Run (or resume) the sweep of ``path`` into ``out_dir``; see the module docstring.

    ``backend`` sets every run's ``controller.backend``; ``loaded`` is what
    ``load_sweep(path, backend=backend)`` returned, if the caller has it already.
    """
    single_threaded_blas()  # the batch executor builds laws here (LAPACK), and spin-waiting threads steal cores
    spec, runs = loaded if loaded is not None else load_sweep(path, backend=backend)
    source = str(path)
    out = Path(out_dir)
    if executor is None:
        executor = default_executor(runs)
    if executor not in EXECUTORS:
        raise ScenarioError(source, "--executor", f"expected one of {', '.join(EXECUTORS)}, got {executor!r}")
    if executor == "batch" and any(is_fwmav_run(r) for r in runs):
        raise ScenarioError(source, "--executor", "batch runs only the Aero 2 (mujoco.batch of its compiled "
                            "callback); the four-wing MAV's runs go to --executor local or ray")
    if executor == "batch" and not compilable(runs):
        raise ScenarioError(source, "--executor", "batch runs the compiled callback only, and some run has no "
                            "compiled form or asks for backend python (use --executor local)")
    workers = workers or default_workers()
    open_folder(out, runs, name=spec.name, source=source, resume=resume)
    records: dict[int, dict] = scan_records(out, runs) if resume else {}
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
            run_on(executor, todo, out, logs=logs, workers=workers, address=address, on_record=on_record,
                   progress=bar.simulated)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        wall = time.perf_counter() - t0
        bar.close()
        # the table is exactly the metrics.json files on disk (workers are stopped by now)
        table = write_table(out, list(scan_records(out, runs).values()))
    return SweepSummary(len(runs), len(new), skipped, sum(r["status"] == "ok" for r in new),
                        sum(r["status"] == "failed" for r in new), interrupted, wall,
                        sum(r["simulated_s"] for r in new), executor, workers, table)
