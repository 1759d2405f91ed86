"""Fly a four-wing MAV scenario's trials and write their outputs: the Python API behind ``aero2-twin run``.

Outputs in DIR, written into a staging folder that replaces DIR whole when complete
(twin/core/files.py): ``log.mcap`` (trial 0; ``log_<i>.mcap`` for trial i; written as the
flight goes, :class:`twin.io.fwmav_log.FwmavLogWriter`, and fsynced when it ends: a run killed
outright leaves ``.DIR.partial-PID/log.mcap`` readable up to its last written block), ``metrics.json``
(``status``, ``error``, and per trial its status, perturbation factors, seconds flown and
:meth:`twin.sim.fwmav_run.FlightResult.metrics` from ``min(METRICS_SKIP_S, seconds flown / 2)``)
and ``scenario.yaml``.

* **Signals keep what flew.** A signal (SIGINT, SIGTERM, ... : twin/sim/interrupts.py) during
  a flight stops it: that trial's log holds the ticks flown, the trials after it are not
  flown, and the outputs are written with status ``interrupted`` (its error names the signal
  and the time reached, as the Aero 2's run does). A signal while the outputs are written
  does not cut them: they are completed, with status ``interrupted``. A signal before the
  first tick leaves nothing written (the staging folder is removed, DIR is left as it was).
* **A failed trial** (non-finite state) keeps its log up to that tick with status ``failed``;
  the next trials still fly; the study's status is then ``failed``.
"""

from __future__ import annotations

import json
import os
import signal
from dataclasses import dataclass
from pathlib import Path

import yaml

from twin.config.fwmav_scenario import FwmavScenario
from twin.core.files import Earlier, staged_folder, write_atomic
from twin.io.fwmav_log import FwmavLogWriter
from twin.pipeline.fwmav_compare import METRICS_SKIP_S
from twin.sim import interrupts
from twin.sim.fwmav_run import Flight, FlightResult, design_model

__all__ = ["FwmavRunOutput", "run_fwmav_scenario", "trial_metrics", "log_name"]


@dataclass
class FwmavRunOutput:
    """What :func:`run_fwmav_scenario` wrote: ``metrics`` (metrics.json's content), the folder,
    and the earlier output it replaced (None: none)."""

    metrics: dict
    out_dir: Path
    earlier: Earlier | None

    @property
    def status(self) -> str:
        return self.metrics["status"]

    @property
    def error(self) -> str | None:
        return self.metrics["error"]


def log_name(trial: int) -> str:
    """The log file of a trial: ``log.mcap`` for trial 0, ``log_<i>.mcap`` for the others."""
    return "log.mcap" if trial == 0 else f"log_{trial}.mcap"


def trial_metrics(r: FlightResult) -> dict:
    """A trial's entry of metrics.json: its status, error, factors, seconds flown and metrics
    (over ``t >= min(METRICS_SKIP_S, seconds flown / 2)``; none when it flew no tick)."""
    entry = {"trial": r.trial, "status": r.status, "error": r.error, "factors": list(r.factors),
             "simulated_s": r.simulated_s}
    if len(r.data):
        entry.update(r.metrics(skip_s=min(METRICS_SKIP_S, r.simulated_s / 2)))
    return entry


def run_fwmav_scenario(sc: FwmavScenario, out_dir: str | Path) -> FwmavRunOutput:
    """Fly every trial of ``sc`` (seeds ``seed + i``) and write the outputs into ``out_dir``
    (module docstring). Raises KeyboardInterrupt, writing nothing, when a signal comes before
    the first tick."""
    text = yaml.safe_dump(sc.model_dump(), sort_keys=False)
    with staged_folder(out_dir) as stage:  # checked before the flights
        designs = design_model()
        trials: list[dict] = []
        status, error = "ok", None
        try:
            for i in range(sc.trials):
                flight = Flight(sc, trial=i, designs=designs)
                with open(stage.path / log_name(i), "wb") as stream:
                    writer = FwmavLogWriter(stream, flight.columns, scenario_yaml=text)
                    r = flight.run(keep_partial=True, on_rows=writer.write)
                    if r.status == "interrupted" and not len(r.data):  # stopped before its first tick
                        raise KeyboardInterrupt
                    with interrupts.held(redeliver=False) as hold:  # the log's last rows and summary
                        writer.write(r.data[flight.fed:])
                        writer.finish()
                        os.fsync(stream.fileno())
                        trials.append(trial_metrics(r))
                if r.status == "interrupted":
                    status, error = "interrupted", r.error + (f" of trial {i}" if sc.trials > 1 else "")
                    break
                if r.status == "failed" and status == "ok":
                    status, error = "failed", f"trial {i}: {r.error}"
                if hold.signum is not None:
                    status, error = _late(hold.signum, i, sc.trials)
                    break
        except KeyboardInterrupt:  # between two flights, or before a flight's first tick
            (stage.path / log_name(len(trials))).unlink(missing_ok=True)  # a log of no tick
            if not trials:
                raise  # nothing flown: nothing written
            status, error = _late(interrupts.last_signal() or signal.SIGINT, len(trials) - 1, sc.trials)
        with interrupts.held(redeliver=False) as hold:  # a signal now: outputs completed, "interrupted"
            write_atomic(stage.path / "scenario.yaml", text)
            if hold.signum is not None and status == "ok":
                status, error = _late(hold.signum, sc.trials - 1, sc.trials)
            metrics = {"scenario": sc.name, "status": status, "error": error, "trials": trials}
            write_atomic(stage.path / "metrics.json", json.dumps(metrics, indent=2))
            stage.commit()
    return FwmavRunOutput(metrics, Path(out_dir), stage.earlier)


def _late(signum: int, trial: int, n: int) -> tuple[str, str]:
    """The status and error of a run whose signal came after trial ``trial``'s flight ended."""
    name = signal.Signals(signum).name
    if trial == n - 1:
        return "interrupted", f"{name} while the outputs were written (the flights had finished)"
    return "interrupted", f"interrupted by {name} after trial {trial} of {n} (the trials after it were not flown)"
