"""Sizing a run before it starts: control ticks, physics steps, memory and log bytes.

A scenario whose run cannot fit is refused at validation (one line, exit 2) rather than
crashing or running for days once started:

* physics steps (``duration / timestep``) above :data:`MAX_STEPS` (about an hour of
  wall time at 2-4 us per step);
* memory above half of what the machine has available now (``MemAvailable``): the
  recording keeps every control tick in memory (at most :data:`BYTES_PER_TICK`, an upper
  estimate: about 60 float64 columns plus the noise streams) and the log is encoded from it
  in memory (:data:`LOG_MEMORY_PER_MESSAGE` per message).

:func:`log_bytes` is the expected size of ``log.mcap`` on disk, which the output-folder
check compares with the free space.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from twin.core.errors import ScenarioError

__all__ = ["RunSize", "run_size", "check_size", "available_memory", "log_bytes", "MAX_STEPS", "BYTES_PER_TICK"]

MAX_STEPS = 1_000_000_000
BYTES_PER_TICK = 1024
LOG_BYTES_PER_MESSAGE = 120  # zstd-compressed JSON message of one topic (measured: 40-60)
LOG_TOPICS = 8
LOG_MEMORY_PER_MESSAGE = 800  # bytes while the log is encoded (measured peak: about 280 B per message)


@dataclass(frozen=True)
class RunSize:
    ticks: int           # control ticks recorded
    steps: int           # mj_step calls
    memory_bytes: int    # the recording and the log encoded from it (upper estimate)
    log_bytes: int       # log.mcap on disk (estimate)


def run_size(scenario) -> RunSize:
    """The size of ``scenario``'s run (a validated :class:`~twin.config.scenario.Scenario`)."""
    ticks = scenario.n_ticks
    steps = ticks * scenario.steps_per_tick
    messages = -(-ticks // scenario.ticks_per_log) * LOG_TOPICS
    return RunSize(ticks, steps, ticks * BYTES_PER_TICK + messages * LOG_MEMORY_PER_MESSAGE,
                   messages * LOG_BYTES_PER_MESSAGE)


def log_bytes(scenario) -> int:
    return run_size(scenario).log_bytes


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation now (Linux ``MemAvailable``), or None."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def check_size(scenario, source: str = "<scenario>") -> RunSize:
    """Refuse (ScenarioError naming ``duration``) a run above :data:`MAX_STEPS` physics steps
    or above half the available memory; return its size."""
    size = run_size(scenario)
    if size.steps > MAX_STEPS:
        raise ScenarioError(source, "duration", (
            f"the run needs {size.steps:.3g} physics steps (duration {scenario.duration:g} s / timestep "
            f"{scenario.physics.timestep:g} s); expected at most {MAX_STEPS:.0e} (about an hour of wall time)"))
    free = available_memory()
    if free is not None and size.memory_bytes > free // 2:
        raise ScenarioError(source, "duration", (
            f"the run records {size.ticks:.3g} control ticks, about {size.memory_bytes / 1e9:.2f} GB; "
            f"expected at most half the memory available now ({free / 1e9:.2f} GB)"))
    return size
