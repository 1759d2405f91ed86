"""Run a scenario and write its outputs: DIR/log.mcap, DIR/metrics.json, DIR/scenario.yaml.

The Python API behind ``aero2-twin run``.

* **Folders are replaced whole.** The outputs are written into a hidden staging folder
  on the file system of ``DIR`` which replaces ``DIR`` when they are complete
  (twin/core/files.py): running the same command twice just gives the newer run, never a
  mix of two runs; a folder the twin did not mark as its own is refused. The folder is
  checked (writable, free space for the expected log) before the simulation starts.
* **Every file is written atomically** (temporary name, fsync, rename), except the log of
  :func:`run_scenario`, which is **written as the run goes** into the staging folder (each
  simulated second as it is done, twin/io/log_stream.py) and fsynced at the end: a run killed
  outright (SIGKILL, power loss) leaves ``.DIR.partial-PID/log.mcap``, which
  :func:`twin.io.log.read` opens up to its last complete second (status ``incomplete``).
* **Flat memory.** A run with an output folder records in blocks of :data:`BLOCK_S`
  simulated seconds (twin/sim/recording.py): each second's rows go to the log and to the
  online metrics (:class:`twin.analysis.metrics.OnlineMetrics`) as they are simulated, and
  the block's memory is reused, so memory does not grow with the run's length. The
  result's recording then holds the last block only (the whole run when it is no longer
  than a block); ``whole_recording=True`` keeps every tick in memory, and the log holds
  the run at the log rate (:func:`twin.io.log.read`).
* **Signals keep what ran.** A run interrupted by SIGINT, SIGTERM, SIGHUP, ... (see
  twin/sim/interrupts.py) or that failed (non-finite state) still writes what it
  recorded, with its status (``interrupted`` / ``failed``). A signal arriving while the
  outputs are written does not cut them: they are completed with status ``interrupted``.
"""

from __future__ import annotations

import json
import math
import os
import signal
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from twin.core.files import Earlier, staged_folder, write_atomic
from twin.io.log import write_log
from twin.io.log_stream import LogWriter, Sink, channel_specs
from twin.io.mcap_bulk import ChannelSpec
from twin.analysis.metrics import OnlineMetrics, compute_metrics
from twin.sim import interrupts
from twin.sim.backends import make_simulation
from twin.sim.runtime import Driver, RunResult
from twin.config.sizing import log_bytes
from twin.config.scenario import Scenario, scenario_to_yaml

__all__ = ["RunOutput", "run_scenario", "write_outputs", "metrics_of", "online_metrics",
           "finite_json", "BLOCK_S"]

BLOCK_S = 10.0
"""Simulated seconds per recording block of a run with an output folder (about 3 MB at 1 kHz)."""


@dataclass
class RunOutput:
    result: RunResult
    metrics: dict
    out_dir: Path | None
    earlier: Earlier | None = None
    """The earlier output that ``out_dir`` replaced (None: none)."""


def finite_json(value):
    """``value`` with every non-finite float replaced by None (JSON has no NaN/Infinity)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_json(v) for v in value]
    return value


def _metric_settings(sc: Scenario, sliding_names: tuple[str, ...]) -> dict:
    return dict(v_max=sc.plant.resolved_params().v_max, settle_window=sc.metrics.settle_window,
                sliding_names=sliding_names, sliding_epsilon=list(sc.controller.sliding_epsilon),
                change_times={"pitch": sc.reference.pitch.profile().change_times(sc.duration),
                              "yaw": sc.reference.yaw.profile().change_times(sc.duration)},
                duration=sc.duration)


def online_metrics(scenario: Scenario, sim) -> OnlineMetrics:
    """The online metrics of a run of ``sim`` (a Simulation of ``scenario``), to be fed its rows."""
    return OnlineMetrics(sim.recording.columns, **_metric_settings(scenario, sim.law.sliding_names))


def metrics_of(result: RunResult, log_write_s: float | None = None, online: OnlineMetrics | None = None) -> dict:
    """metrics.json content of a run (plus status, timing, MuJoCo's warnings); non-finite
    values are null. ``online``: the metrics fed the run's rows as it went (else they are
    computed from the whole recording)."""
    sc = result.scenario
    metrics = online.result() if online is not None else compute_metrics(
        result.recording, **_metric_settings(sc, result.sliding_names))
    simulated = result.recording.n * sc.control_period
    metrics.update({
        "scenario": sc.name, "status": result.status, "error": result.error,
        "warnings": getattr(result, "warnings", None),
        "simulated_s": simulated, "wall_s": result.wall_s,
        "realtime_factor": simulated / result.wall_s if result.wall_s > 0 else None,
    })
    if log_write_s is not None:
        metrics["log_write_s"] = log_write_s
    return finite_json(metrics)


def write_outputs(result: RunResult, out_dir: str | Path) -> dict:
    """Write log.mcap, scenario.yaml and metrics.json of a finished ``result`` into ``out_dir``
    (the batch backends' runs: the log is encoded from the recording in blocks).

    SIGINT/SIGTERM are held meanwhile: one arriving marks the run ``interrupted`` (the log
    is then written again with that status) and is raised again once the files are
    complete (see :func:`twin.sim.interrupts.held`)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sc = result.scenario

    def log(text: str) -> None:
        write_log(out / "log.mcap", result.recording, every=sc.ticks_per_log, scenario_yaml=text,
                  status=result.status, error=result.error, model=result.model, period=sc.control_period,
                  log_rate_hz=sc.log.rate)

    return _write_outputs(result, out, log, log)


def _write_outputs(result: RunResult, out: Path, finish_log: Callable[[str], None],
                   refinish_log: Callable[[str], None], log_s: float = 0.0,
                   online: OnlineMetrics | None = None, scenario_yaml: str | None = None) -> dict:
    """scenario.yaml, the end of the log (``finish_log(scenario_yaml)``) and metrics.json, with
    SIGINT/SIGTERM held: a signal marks the run ``interrupted``, the log's status is then
    written again (``refinish_log``), and the signal is raised again afterwards."""
    with interrupts.held() as hold:

        def signalled() -> bool:
            """A signal has come since the run ended: the run is ``interrupted`` from now on."""
            if hold.signum is None or result.status != "ok":
                return False
            result.status = "interrupted"
            result.error = (f"{signal.Signals(hold.signum).name} while the outputs were written "
                            "(the simulation had finished)")
            return True

        text = scenario_to_yaml(result.scenario) if scenario_yaml is None else scenario_yaml
        write_atomic(out / "scenario.yaml", text)
        t0 = time.perf_counter()
        signalled()
        finish_log(text)
        log_s += time.perf_counter() - t0
        if signalled():  # during the log write: written again with the status
            refinish_log(text)
        metrics = metrics_of(result, log_s, online)
        write_atomic(out / "metrics.json", json.dumps(metrics, indent=2, allow_nan=False))
    return metrics


def _name_interrupt(result: RunResult) -> None:
    """The error of an interrupted run names the signal and the simulated time reached."""
    if result.status == "interrupted":
        result.error = interrupts.interrupted_at(result.recording.n * result.scenario.control_period,
                                                 result.scenario.duration)


def run_scenario(scenario: Scenario, out_dir: str | Path | None = None, *, driver: Driver = "callback",
                 progress: Callable[[float], None] | None = None,
                 before_run: Callable[[], None] | None = None,
                 open_sinks: Callable[[Sequence[ChannelSpec]], Sequence[Sink]] | None = None,
                 whole_recording: bool = False) -> RunOutput:
    """Simulate ``scenario``; write the outputs when ``out_dir`` is given (the folder is
    checked first and replaced whole at the end, see the module docstring). ``before_run`` is
    called after the folder check, right before the simulation (the CLI loads the tick there).
    The log is written as the run goes, each simulated second as it is done (and handed to
    the sinks that ``open_sinks(channel specs)`` returns: the live stream): a run killed
    outright leaves it in the staging folder (``.DIR.partial-PID/log.mcap``), readable up to
    its last second. With ``out_dir`` the run records in blocks of :data:`BLOCK_S` (flat
    memory: ``result.recording`` holds the last block) unless ``whole_recording``."""
    if out_dir is None:
        if before_run:
            before_run()
        result = make_simulation(scenario).run(driver=driver, progress=progress)
        _name_interrupt(result)
        return RunOutput(result, metrics_of(result), None)
    with staged_folder(out_dir, needed_bytes=log_bytes(scenario)) as stage:  # checked before the run
        if before_run:
            before_run()
        sim = make_simulation(scenario, block_s=None if whole_recording else BLOCK_S)
        sinks = open_sinks(channel_specs(sim.recording.columns, scene=True)) if open_sinks else ()
        online = online_metrics(scenario, sim)
        text = scenario_to_yaml(scenario)
        with open(stage.path / "log.mcap", "wb") as stream:  # written as the run goes
            writer = LogWriter(stream, sim.recording.columns, every=scenario.ticks_per_log,
                               period=scenario.control_period, scenario_yaml=text,
                               model=sim.model, log_rate_hz=scenario.log.rate, sinks=sinks)
            logging_s = [0.0]

            def on_rows(rows) -> None:
                t0 = time.perf_counter()
                writer.write(rows)
                logging_s[0] += time.perf_counter() - t0
                online.update(rows)

            result = sim.run(driver=driver, progress=progress, on_rows=on_rows)
            _name_interrupt(result)
            with interrupts.held(redeliver=False):  # a signal now: outputs completed, "interrupted"
                metrics = _write_outputs(result, stage.path, lambda _text: writer.finish(result.status, result.error),
                                         lambda _text: writer.refinish(result.status, result.error), logging_s[0],
                                         online, text)
                os.fsync(stream.fileno())
            stage.commit()
    return RunOutput(result, metrics, Path(out_dir), stage.earlier)
