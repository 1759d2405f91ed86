"""The four-wing MAV's actuators, laws and flights (Park, Kim & Suk 2025, Sections III.D-V)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers.adaptive_sta import AdaptiveStaAxis
from controllers.pd import PDAxis
from controllers.pi_observer_mimo import MimoObserver, set_poles
from controllers.smc_barrier import BarrierSMCAxis
from twin.analysis.fwmav_figures import fig5_prediction, oscillation
from twin.core.errors import ScenarioError
from twin.config.fwmav_scenario import derive, load_fwmav_scenario, parse_fwmav_scenario
from twin.plant.fwmav.actuators import Motor, Notch, Servo
from twin.plant.fwmav.control import AttitudeController
from twin.sim.fwmav_run import design_model, fly

SCEN = "scenarios/fwmav_{}.yaml"


@pytest.fixture(scope="module")
def designs():
    return design_model()


def test_the_servo_is_second_order_at_50_54_rad_s_and_zeta_0_5():
    w, z, dt = 50.54, 0.5, 0.001
    servo = Servo(w, z, dt)
    t = np.arange(1, 301) * dt
    y = np.array([servo.step(1.0) for _ in t])
    wd = w * math.sqrt(1 - z * z)
    exact = 1 - np.exp(-z * w * t) * (np.cos(wd * t) + z / math.sqrt(1 - z * z) * np.sin(wd * t))
    np.testing.assert_allclose(y, exact, atol=1e-9)


def test_the_motor_waits_its_0_028_s_delay_then_lags_first_order():
    motor = Motor(0.02, 0.028, 0.001)
    y = np.array([motor.step(1.0) for _ in range(100)])
    assert np.all(y[:28] == 0.0) and y[28] > 0.0
    assert y[28 + 20 - 1] == pytest.approx(1 - math.exp(-1.0), rel=1e-9)


def test_the_notch_removes_the_flapping_frequency_and_passes_slow_inputs():
    dt = 0.002
    for f_hz, gain in ((12.5, 0.0), (0.5, 1.0)):
        notch = Notch(12.5, 4.0, dt)
        y = [notch.step(math.sin(2 * math.pi * f_hz * k * dt)) for k in range(6000)]
        assert max(np.abs(y[3000:])) == pytest.approx(gain, abs=0.01)


def test_the_laws_are_the_aero2_law_code_with_the_papers_observer(designs):
    kinds = {"pi_observer_smc": BarrierSMCAxis, "smc_barrier": BarrierSMCAxis, "adaptive_sta": AdaptiveStaAxis,
             "pd": PDAxis}
    for law, cls in kinds.items():
        ctl = AttitudeController(designs, law, period=0.002)
        assert all(type(axis.law) is cls for axis in ctl.axes), law
        assert all((axis.observer is not None) == (law == "pi_observer_smc") for axis in ctl.axes)
    ctl = AttitudeController(designs, "pi_observer_smc", poles="nominal", period=0.002)
    assert isinstance(ctl.axes[0].observer, MimoObserver)
    # the axis' output is the shared law's: v = -lam e' - M sign(s), over the cancelled model
    axis = ctl.axes[1]
    twin_law = BarrierSMCAxis(axis.law.g)
    nu = axis.update(0.0, 0.0, math.radians(2.0))
    v = twin_law.output(-math.radians(2.0), 0.0)
    assert nu == pytest.approx(v / axis.design.b)


def test_the_pi_observer_places_the_papers_pole_sets(designs):
    pitch, roll = designs
    for name in ("nominal", "fast", "very_fast"):
        obs = MimoObserver(pitch.A, pitch.B, pitch.C, name, integral=True, period=0.002)
        Ap = np.block([[pitch.A, pitch.B], [np.zeros((1, 4))]])
        Cp = np.hstack([pitch.C, np.zeros((2, 1))])
        L = np.vstack([obs.Lp, obs.Li])
        eig = np.sort(np.linalg.eigvals(Ap - L @ Cp).real)
        np.testing.assert_allclose(eig, np.sort(set_poles(name, 3, integral=True)), atol=1e-6)
    assert set_poles("nominal", 2, integral=True) == (-1.0, -9.0, -10.0)   # roll [p, phi]: the repeat dropped


def test_eq_39_puts_the_nominal_sets_critical_servo_bandwidth_within_15_percent_of_30_rad_s():
    crit = fig5_prediction()
    assert crit["nominal"] == pytest.approx(30.0, rel=0.15)
    assert crit["nominal"] < crit["fast"] < 50.54 < crit["very_fast"]   # the flown set stable, the very fast not


def test_the_proposed_law_takes_off_and_holds_the_hover():
    r = fly(derive(load_fwmav_scenario(SCEN.format("hover")), {"duration": 12.0}))
    late = r["t"] >= 8.0
    assert np.max(np.abs(r["pos.z"][late] - 1.0)) < 0.05
    assert np.max(np.hypot(r["pos.x"][late], r["pos.y"][late])) < 0.05
    m = r.metrics(skip_s=2.0)
    assert m["rmse_pitch_deg"] < 0.5 and m["rmse_roll_deg"] < 0.5


def test_fig6_the_smc_without_an_observer_self_excites_and_the_p_and_pi_observers_do_not():
    sc = load_fwmav_scenario(SCEN.format("fig6_observer"))
    amp = {obs: oscillation(fly(derive(sc, {"controller.observer": obs, "duration": 8.0})), "pitch")
           for obs in ("none", "p", "pi")}
    assert amp["none"]["rate_amp_deg_s"] > 15.0
    for obs in ("p", "pi"):
        assert amp["none"]["rate_amp_deg_s"] > 3.0 * amp[obs]["rate_amp_deg_s"], amp
        assert amp["none"]["mean_abs_s"] > 5.0 * amp[obs]["mean_abs_s"], amp


def test_a_bad_fwmav_scenario_is_one_line_naming_file_and_key():
    with pytest.raises(ScenarioError) as err:
        parse_fwmav_scenario({"duration": 5, "plant": {"vehicle": "fwmav", "dummy_mass": {"mas": 0.01}},
                              "controller": {"law": "pd"}}, "s.yaml")
    assert str(err.value) == "s.yaml: plant.dummy_mass.mas: unknown key"
    with pytest.raises(ScenarioError, match="controller.rate_hz"):
        parse_fwmav_scenario({"duration": 5, "plant": {"vehicle": "fwmav"},
                              "controller": {"law": "pd", "rate_hz": 300}}, "s.yaml")


def test_fig5_the_twin_oscillates_below_the_critical_bandwidth_and_settles_above_it():
    from twin.analysis.fwmav_figures import fig5_twin_sweep

    points, crossing = fig5_twin_sweep(load_fwmav_scenario(SCEN.format("fig5_bandwidth")), [24.0, 35.0])
    low, high = points
    assert low.final_amplitude_rad > 0.02            # a sustained oscillation of the sliding motion
    assert high.growth_rate_1_s is not None and high.growth_rate_1_s < 0 and high.final_amplitude_rad < 1e-3
    assert crossing is not None and 24.0 < crossing < 35.0


def test_fig7_the_very_fast_set_runs_a_saturated_relay_cycle_and_the_fast_set_stays_off_the_limit():
    from twin.analysis.fwmav_figures import fig7_poles, relay_cycle

    out = fig7_poles(load_fwmav_scenario(SCEN.format("fig7_poles")))
    vf, fast = out["very_fast"], out["fast"]
    assert fast["saturated_fraction"] == 0.0 and vf["saturated_fraction"] > 0.1
    assert vf["rate_amp_deg_s"] > 5.0 * fast["rate_amp_deg_s"]
    # a square wave of acceleration: the angle amplitude follows from the rate amplitude and the frequency
    relay = relay_cycle(math.radians(vf["rate_amp_deg_s"]), vf["frequency_hz"])
    assert relay["angle_amp_deg"] == pytest.approx(vf["angle_amp_deg"], rel=0.3)
    assert out["paper_relay"]["angle_amp_deg"] == pytest.approx(10.0)
