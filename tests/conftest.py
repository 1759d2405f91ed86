"""Shared fixtures: scenario builders and the shipped scenario folder."""

from __future__ import annotations

import os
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
