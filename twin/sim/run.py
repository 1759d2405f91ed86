"""Run a scenario and write its outputs: DIR/log.mcap, DIR/metrics.json, DIR/scenario.yaml.

The Python API behind ``aero2-twin run``. Every file is written atomically (temporary
name, then rename), so a folder never holds a half-written file; a run that fails
(non-finite state) or is interrupted still writes what it recorded, with its status.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from twin.io.files import write_atomic
from twin.io.log import write_log
from twin.analysis.metrics import compute_metrics
from twin.sim.runtime import Driver, RunResult, Simulation
from twin.config.scenario import Scenario, scenario_to_yaml

__all__ = ["RunOutput", "make_simulation", "run_scenario", "write_outputs"]


@dataclass
class RunOutput:
    result: RunResult
    metrics: dict
    out_dir: Path | None


def metrics_of(result: RunResult, log_write_s: float | None = None) -> dict:
    """metrics.json content of a run (plus status, timing)."""
    sc = result.scenario
    metrics = compute_metrics(
        result.recording, v_max=sc.plant.resolved_params().v_max,
        settle_window=sc.metrics.settle_window, sliding_names=result.sliding_names,
        sliding_epsilon=list(sc.controller.sliding_epsilon),
        change_times={"pitch": sc.reference.pitch.profile().change_times(sc.duration),
                      "yaw": sc.reference.yaw.profile().change_times(sc.duration)},
        duration=sc.duration)
    simulated = result.recording.n * sc.control_period
    metrics.update({
        "scenario": sc.name, "status": result.status, "error": result.error,
        "simulated_s": simulated, "wall_s": result.wall_s,
        "realtime_factor": simulated / result.wall_s if result.wall_s > 0 else None,
    })
    if log_write_s is not None:
        metrics["log_write_s"] = log_write_s
    return metrics


def write_outputs(result: RunResult, out_dir: str | Path) -> dict:
    """Write log.mcap, scenario.yaml and metrics.json of ``result`` into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sc = result.scenario
    text = scenario_to_yaml(sc)
    write_atomic(out / "scenario.yaml", text)
    every = sc.ticks_per_log
    t0 = time.perf_counter()
    write_log(out / "log.mcap", result.recording, every=every, scenario_yaml=text,
              status=result.status, error=result.error)
    log_s = time.perf_counter() - t0
    metrics = metrics_of(result, log_s)
    write_atomic(out / "metrics.json", json.dumps(metrics, indent=2))
    return metrics


def make_simulation(scenario: Scenario):
    """The Simulation of ``controller.backend``: Python (twin.sim.runtime) or compiled (twin.sim.compiled)."""
    if getattr(scenario.controller, "backend", "python") == "compiled":
        from twin.sim.compiled import CompiledSimulation

        return CompiledSimulation(scenario)
    return Simulation(scenario)


def run_scenario(scenario: Scenario, out_dir: str | Path | None = None, *, driver: Driver = "callback",
                 progress: Callable[[float], None] | None = None) -> RunOutput:
    """Simulate ``scenario``; write the outputs when ``out_dir`` is given."""
    result = make_simulation(scenario).run(driver=driver, progress=progress)
    if out_dir is None:
        return RunOutput(result, metrics_of(result), None)
    return RunOutput(result, write_outputs(result, out_dir), Path(out_dir))
