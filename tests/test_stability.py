"""Park, Kim & Suk's sliding-mode stability analysis (eqs. 29, 36-39) on plants with closed-form answers, and on the twin."""

from __future__ import annotations

import math

import numpy as np
import pytest

from twin.analysis import stability as st
from twin.analysis.stability_check import growth_rate, twin_sweep, zero_crossing
from twin.analysis.stability_report import law_section
from twin.plant.params import get_params

DOUBLE_INTEGRATOR = st.AxisModel("double_integrator", 0.0, 0.0)
AERO2_PITCH, AERO2_YAW = st.axis_models(get_params("fellag2024").linear_model())


def _assert_same_roots(got, want, tol: float) -> None:
    """Equal as multisets of complex numbers (sorted by rounded real part, then imaginary part)."""
    def key(r):
        return (round(float(np.real(r)), 5), float(np.imag(r)))
    got, want = sorted(np.asarray(got), key=key), sorted(np.asarray(want), key=key)
    assert len(got) == len(want)
    np.testing.assert_allclose(np.array(got), np.array(want), rtol=tol, atol=tol)


def _closed_form_critical(lam: float, l1: float, l2: float) -> float:
    """Double integrator, P observer (l1, l2), first-order actuator w/(p + w): the sliding motion's
    characteristic polynomial is p^4 + (S + w) p^3 + S w p^2 + Q w p + R w with S = l1 + lam,
    Q = l1 lam + l2, R = l2 lam (derived by hand from eqs. 17-26); Routh-Hurwitz a1 a2 a3 =
    a3^2 + a1^2 a4 gives (S Q - R) w^2 + (S^2 Q - Q^2 - 2 S R) w - R S^2 = 0."""
    S, Q, R = l1 + lam, l1 * lam + l2, l2 * lam
    a, b, c = S * Q - R, S * S * Q - Q * Q - 2 * S * R, -R * S * S
    return (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)


def test_ideal_actuator_gives_the_separation_principle():
    """As G_z -> 1 the zero dynamics (and so the roots of (39), which also carry one exact copy
    of the observer poles from G_xi's denominator) tend to -lam and the observer poles."""
    lam, poles = 1.5, (-1.0, -9.0, -10.0)
    want = np.sort([-lam, *poles])
    errors = []
    for w in (1e3, 1e4, 1e5):
        kw = dict(lam=lam, poles=poles, integral=True, actuator="first_order", bandwidth_rad_s=w)
        z = st.zero_dynamics(DOUBLE_INTEGRATOR, **kw)
        slow = np.sort(z.real[np.abs(z) < 0.5 * w])
        errors.append(float(np.max(np.abs(slow - want))))
        a = st.analyze(DOUBLE_INTEGRATOR, **kw)
        assert a.minimum_phase and a.stable
    assert errors[0] > errors[1] > errors[2] and errors[2] < 0.02


@pytest.mark.parametrize("poles", [(-9.0, -10.0), (-15.0, -16.0), (-3.0, -4.0)])
def test_critical_bandwidth_of_a_double_integrator_matches_routh_hurwitz(poles):
    lam = 1.5
    l1, l2 = -(poles[0] + poles[1]), poles[0] * poles[1]
    want = _closed_form_critical(lam, l1, l2)

    def max_real(w: float) -> float:
        return st.analyze(DOUBLE_INTEGRATOR, lam=lam, poles=poles, integral=False, actuator="first_order",
                          bandwidth_rad_s=w).max_real

    got = st.critical_bandwidth(max_real, 0.01, 1000.0)
    assert got == pytest.approx(want, rel=1e-6)
    w = 2.0 * want
    S, Q, R = l1 + lam, l1 * lam + l2, l2 * lam
    closed = np.roots([1.0, S + w, S * w, Q * w, R * w])
    z = st.zero_dynamics(DOUBLE_INTEGRATOR, lam=lam, poles=poles, integral=False, actuator="first_order",
                         bandwidth_rad_s=w)
    _assert_same_roots(z, closed, 1e-7)


def test_roots_of_39_are_the_zero_dynamics_plus_the_observer_poles_on_the_aero2():
    poles = (-1.0, -15.0, -16.0)
    for w in (2.0, 6.45, 40.0):
        for axis in (AERO2_PITCH, AERO2_YAW):
            kw = dict(lam=1.5, poles=poles, integral=True, actuator="second_order", bandwidth_rad_s=w)
            roots = st.analyze(axis, **kw).poles
            want = np.concatenate([st.zero_dynamics(axis, **kw), poles])
            _assert_same_roots(roots, want, 1e-6)


def test_boundary_layer_loop_tends_to_ideal_sliding_as_its_gain_grows():
    kw = dict(lam=1.5, poles=(-1.0, -15.0, -16.0), integral=True, actuator="first_order")
    ideal = st.critical_bandwidth(lambda w: st.analyze(AERO2_PITCH, bandwidth_rad_s=w, **kw).max_real, 0.3, 300)
    gaps = []
    for gain in (20.0, 200.0, 2000.0):
        wb = st.critical_bandwidth(lambda w: float(np.max(st.boundary_layer_poles(
            AERO2_PITCH, gain=gain, h_feedback=True, bandwidth_rad_s=w, **kw).real)), 0.3, 300)
        gaps.append(abs(wb - ideal))
    assert gaps[0] > gaps[1] > gaps[2] and gaps[2] < 0.01 * ideal


def test_growth_rate_of_an_exponential_envelope():
    t = np.arange(0.0, 40.0, 0.001)
    for sigma in (-0.3, 0.05):
        e = 1e-4 * np.exp(sigma * t) * np.sin(2.0 * t)
        assert growth_rate(t, e) == pytest.approx(sigma, abs=0.01)


def test_the_twin_self_excites_below_the_predicted_bandwidth_and_not_above():
    """Two running twins (pitch, PI observer fast set, near-ideal sliding band) at 0.8x and
    1.25x the bandwidth predicted by eq. (39): the error grows below and decays above."""
    poles = (-1.0, -15.0, -16.0)
    wc = st.critical_bandwidth(lambda w: st.analyze(AERO2_PITCH, lam=1.5, poles=poles, integral=True,
                                                    actuator="first_order", bandwidth_rad_s=w).max_real, 0.3, 300)
    section = law_section("pi_observer_smc", "pi", poles, lam=1.5, eps=0.002)
    below, above = twin_sweep("pitch", [0.8 * wc, 1.25 * wc], section, workers=1, duration=24.0)
    assert below.growth_rate_1_s > 0.05 and above.growth_rate_1_s < -0.05
    assert 0.8 * wc < zero_crossing([below, above]) < 1.25 * wc


def test_analyze_stability_cli_json_and_bad_input(tmp_path, capsys):
    import json

    from twin.apps.cli import main

    assert main(["analyze", "stability", "--no-twin", "--json", "--out", str(tmp_path / "a")]) == 0
    report = json.loads(capsys.readouterr().out)
    for axis in ("pitch", "yaw"):
        assert report["axes"][axis]["critical_bandwidth_rad_s"] == pytest.approx(
            st.critical_bandwidth(lambda w: st.analyze(AERO2_PITCH if axis == "pitch" else AERO2_YAW, lam=1.5,
                                                       poles=(-1.0, -15.0, -16.0), integral=True,
                                                       actuator="first_order", bandwidth_rad_s=w).max_real,
                                  0.3, 300.0))
    assert (tmp_path / "a" / "stability.png").stat().st_size > 10000
    assert main(["analyze", "stability", "--no-twin", "--poles", "quick", "--out", str(tmp_path / "b")]) == 2
    assert main(["analyze", "stability", "--no-twin", "--eps", "-1", "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(e.startswith("aero2-twin: error: --") for e in err)
    assert not (tmp_path / "b").exists() and not (tmp_path / "c").exists()


def test_analyze_poles_runs_the_four_sets_on_the_twin():
    from twin.analysis.plots import agg_pyplot
    from twin.analysis.poles import POLE_SET_NAMES, poles_figure, poles_report

    report = poles_report(duration=1.0, workers=1)
    assert list(report["sets"]) == list(POLE_SET_NAMES)
    assert report["sets"]["slow"]["poles"] == [-1.0, -4.0, -5.0]
    traces = [np.asarray(s["pitch"]["e_deg"]) for s in report["sets"].values()]
    assert all(s["status"] == "ok" for s in report["sets"].values()) and len(traces[0]) == 100
    assert traces[0][0] == pytest.approx(5.0, abs=1e-6)       # self_excitation.yaml starts 5 deg off
    assert not np.allclose(traces[0], traces[2])              # the poles change the transient
    fig = poles_figure(report)
    assert len(fig.axes) == 8
    agg_pyplot().close(fig)
