"""Sliding-variable convergence of the tuned 3-STA on the twin (scenarios/sta3_tracking.yaml).

Claim: under disturbances (14), with the default 0.155 s motor lag and the encoders'
quantization, after each reference change |phi| falls below epsilon = 0.03 rad/s within
6 s and stays below it until the next change, on both axes, within +-24 V.
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import SCENARIOS
from twin.metrics import reaching_times
from twin.run import run_scenario
from twin.scenario import load_scenario

REACH_WITHIN_S = 6.0


@pytest.fixture(scope="module")
def tracking():
    sc = load_scenario(SCENARIOS / "sta3_tracking.yaml")
    return sc, run_scenario(sc)


@pytest.mark.parametrize("axis", ["pitch", "yaw"])
def test_sta3_sliding_variable_reaches_the_band_after_each_reference_change_and_stays(tracking, axis):
    sc, out = tracking
    assert out.result.status == "ok"
    rec = out.result.recording
    eps = sc.controller.sliding_epsilon[0 if axis == "pitch" else 1]
    assert eps == 0.03
    profile = getattr(sc.reference, axis).profile()
    changes = profile.change_times(sc.duration)
    assert len(changes) >= 4
    items = reaching_times(rec["t"], rec[f"ctrl.phi.{axis}"], eps, changes, sc.duration)
    for item in items:
        assert item["stays"], f"{axis}: |phi| not back in the band before the next change after {item['change_s']} s"
        assert item["reaching_time_s"] <= REACH_WITHIN_S, item
    # the band is left during each edge, so the check is not vacuous
    assert np.max(np.abs(rec[f"ctrl.phi.{axis}"])) > eps


def test_sta3_tracking_stays_within_the_amplifier_limits(tracking):
    _sc, out = tracking
    rec = out.result.recording
    assert np.max(np.abs(rec["u_cmd.front"])) < 24.0
    assert np.max(np.abs(rec["u_cmd.back"])) < 24.0


def test_the_observer_error_converges_from_a_wrong_initial_estimate_on_the_twin(tracking):
    sc, _ = tracking
    from twin.scenario import parse_scenario
    raw = sc.model_dump(mode="json")
    raw["duration"] = 4.0
    raw["metrics"]["settle_window"] = 1.0
    raw["controller"]["initial_estimate"] = [0.2, -0.3, 0.5, -0.5]
    rec = run_scenario(parse_scenario(raw)).result.recording
    err = np.abs(rec["ctrl.xhat.pitch"] - rec["state.pitch"]) + np.abs(rec["ctrl.xhat.yaw"] - rec["state.yaw"])
    assert err[0] == pytest.approx(0.5)
    assert np.max(err[rec["t"] > 1.0]) < 0.005  # within a few encoder counts after 1 s


def test_the_paper_gains_saturate_the_table1_plant(scenarios_dir):
    """Table 2's gains ask far more than +-24 V of the Table 1 plant (reported in the README)."""
    out = run_scenario(load_scenario(scenarios_dir / "fellag2024_paper.yaml", sets=["duration=10"]))
    assert out.metrics["saturation_fraction"]["front"] > 0.5
