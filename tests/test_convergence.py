"""Sliding-variable convergence of the tuned 3-STA on the twin.

Claim, for scenarios/sta3_tracking.yaml (the paper's squares) and sta3_smoothed.yaml (the
same with rate-limited edges): under disturbances (14), with the default 0.155 s motor
lag and the encoders' quantization, after each reference change |phi| falls below
epsilon = 0.03 rad/s within the stated time (3 s after a square step; 6 s after the start
of a smoothed edge, which itself lasts 2.5-4 s) and stays below it until the next change,
on both axes, with every command inside +-24 V.
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import SCENARIOS
from twin.analysis.metrics import reaching_times
from twin.pipeline.run import run_scenario
from twin.config.scenario import load_scenario, parse_scenario

REACH_WITHIN_S = {"sta3_tracking.yaml": 3.0, "sta3_smoothed.yaml": 6.0}
_runs: dict = {}


def _run(name: str):
    if name not in _runs:
        sc = load_scenario(SCENARIOS / name)
        _runs[name] = (sc, run_scenario(sc))
    return _runs[name]


@pytest.mark.parametrize("name", sorted(REACH_WITHIN_S))
@pytest.mark.parametrize("axis", ["pitch", "yaw"])
def test_sta3_sliding_variable_reaches_the_band_after_each_reference_change_and_stays(name, axis):
    sc, out = _run(name)
    assert out.result.status == "ok"
    rec = out.result.recording
    eps = sc.controller.sliding_epsilon[0 if axis == "pitch" else 1]
    assert eps == 0.03
    changes = getattr(sc.reference, axis).profile().change_times(sc.duration)
    assert len(changes) >= 4
    items = reaching_times(rec["t"], rec[f"ctrl.phi.{axis}"], eps, changes, sc.duration)
    assert len(items) == len(changes)
    for item in items:
        assert item["stays"], f"{axis}: |phi| not back in the band before the next change after {item['change_s']} s"
        assert item["settled_time_s"] <= REACH_WITHIN_S[name], item
    # every change throws phi out of the band, so the check is not vacuous
    assert all(item["settled_time_s"] > 0 for item in items[1:])


@pytest.mark.parametrize("name", sorted(REACH_WITHIN_S))
def test_sta3_tracking_stays_within_the_amplifier_limits(name):
    _sc, out = _run(name)
    rec = out.result.recording
    assert np.max(np.abs(rec["u_cmd.front"])) < 24.0
    assert np.max(np.abs(rec["u_cmd.back"])) < 24.0


def test_after_each_square_step_the_angles_settle_within_one_degree():
    """Sliding on phi = 0 brings z1 to zero in finite time: within 4 s (pitch, 30 deg steps)
    and 5.5 s (yaw, 60 deg steps) the error stays under 1 deg until the next step."""
    sc, out = _run("sta3_tracking.yaml")
    rec = out.result.recording
    t = rec["t"]
    for axis, limit in (("pitch", 4.0), ("yaw", 5.5)):
        err = np.degrees(np.abs(rec[f"state.{axis}"] - rec[f"ref.{axis}"]))
        bounds = getattr(sc.reference, axis).profile().change_times(sc.duration) + [sc.duration]
        for c, nxt in zip(bounds, bounds[1:]):
            window = (t >= c + limit) & (t < nxt)
            assert np.max(err[window]) < 1.0, (axis, c)


def test_the_observer_error_converges_from_a_wrong_initial_estimate_on_the_twin():
    sc, _ = _run("sta3_tracking.yaml")
    raw = sc.model_dump(mode="json")
    raw["duration"] = 4.0
    raw["metrics"]["settle_window"] = 1.0
    raw["controller"]["initial_estimate"] = [0.2, -0.3, 0.5, -0.5]
    rec = run_scenario(parse_scenario(raw)).result.recording
    err = np.abs(rec["ctrl.xhat.pitch"] - rec["state.pitch"]) + np.abs(rec["ctrl.xhat.yaw"] - rec["state.yaw"])
    assert err[0] == pytest.approx(0.5)
    assert np.max(err[rec["t"] > 1.0]) < 0.005  # within a few encoder counts after 1 s


def test_the_paper_gains_saturate_the_table1_plant(scenarios_dir):
    """Table 2's gains ask far more than +-24 V of the Table 1 plant (reported in docs/robustness-and-signals.md)."""
    out = run_scenario(load_scenario(scenarios_dir / "fellag2024_paper.yaml", sets=["duration=10"]))
    assert out.metrics["saturation_fraction"]["front"] > 0.5
