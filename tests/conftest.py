"""Shared fixtures: scenario builders and the shipped scenario folder."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

# off-screen rendering without a display (Mesa's EGL), as .ci/run sets it: before any test imports mujoco
os.environ.setdefault("MUJOCO_GL", "egl")

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"

EQ14 = [
    {"type": "sinusoid", "axis": "pitch", "channel": "voltage", "amplitude": 0.2, "omega_rad_s": 1.0, "offset": 0.5},
    {"type": "sinusoid", "axis": "yaw", "channel": "voltage", "amplitude": 0.2, "omega_rad_s": 1.0, "offset": -1.0},
]


def small_scenario(**overrides) -> dict:
    """A short sta3 scenario (dict) with the tuned gains; keys replaced by ``overrides``."""
    raw = {
        "name": "small",
        "duration": 3.0,
        "seed": 1,
        "reference": {"pitch": {"type": "step", "final_deg": 5.0, "time": 0.5},
                      "yaw": {"type": "step", "final_deg": -10.0, "time": 0.5}},
        "disturbances": list(EQ14),
        "controller": {"type": "sta3", "pitch": {"k1": 0.5, "k2": 0.5, "k3": 0.05},
                       "yaw": {"k1": 0.5, "k2": 0.5, "k3": 0.05}},
        "metrics": {"settle_window": 0.5},
    }
    raw.update(overrides)
    return raw


@pytest.fixture
def scenarios_dir() -> Path:
    return SCENARIOS


def process_group(pid: int) -> list[str]:
    """The live (not zombie) processes of the process group ``pid``: "stat args" lines."""
    ps = subprocess.run(["ps", "-ww", "-o", "stat=,args=", "-g", str(pid)], capture_output=True, text=True)
    return [line.strip() for line in ps.stdout.splitlines() if line.strip() and not line.strip().startswith("Z")]


def ctrl_c_with_workers(args: list[str], command: str, *, after_s: float, start_timeout: float):
    """Start ``python -m twin ARGS`` in its own process group, wait until the command and its 2
    workers run (``command`` in their arguments), wait ``after_s``, send SIGINT to the whole
    group as a terminal's Ctrl-C does; (exit status, stderr, the group's processes still alive
    after up to 10 s)."""
    proc = subprocess.Popen([sys.executable, "-m", "twin", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    deadline = time.monotonic() + start_timeout
    while sum(f" {command} " in line for line in process_group(proc.pid)) < 3:  # the command and its 2 workers
        assert time.monotonic() < deadline and proc.poll() is None, "the two workers did not start"
        time.sleep(0.02)
    time.sleep(after_s)
    os.killpg(proc.pid, signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    for _ in range(20):  # no worker left running in the group (zombies wait to be reaped)
        if not (alive := process_group(proc.pid)):
            break
        time.sleep(0.5)
    return proc.returncode, err, alive
