"""Describing-function prediction of the STA / 3-STA limit cycle against closed forms and the twin."""

from __future__ import annotations

import math

import numpy as np
import pytest

from twin.analysis import limit_cycle as lc
from twin.plant.params import get_params

MODEL = get_params("fellag2024").linear_model()


@pytest.mark.parametrize("a,w", [(1e-3, 7.0), (0.05, 1.0), (2.0, 30.0)])
def test_quadrature_describing_function_of_the_sta_matches_its_closed_form(a, w):
    k1, k2 = 0.3, 0.05
    closed = -lc.C_STA * k1 / math.sqrt(a) + 1j * 4 * k2 / (math.pi * a * w)
    assert lc.sta_df(k1, k2)(a, w, None) == pytest.approx(closed, rel=1e-5)


def test_3sta_describing_function_reduces_to_the_sta_on_phi_when_k2_vanishes():
    """With k2 -> 0, phi = z2 and the 3-STA's v(phi) is the STA's: N_3sta(z1) = N_sta(a |r|) r."""
    r = np.array([1.0, 2.0 * np.exp(0.3j)])
    a, w = 0.01, 5.0
    got = lc.sta3_df(0.3, 1e-12, 0.05)(a, w, r)
    want = lc.sta_df(0.3, 0.05)(a * abs(r[1]), w, None) * r[1]
    assert got == pytest.approx(want, rel=1e-3)   # quadrature on 4096 points, switches between them


def test_loop_response_of_the_sta_loop_is_the_closed_form_transfer_function():
    lam, tau, w = 1.5, 0.155, 4.0
    loop = lc.sta_loop(MODEL, lam=lam, tau_m=tau, delay=0.01)
    p = 1j * w
    gz = np.exp(-p * (0.01 + 0.0005)) / (tau * p + 1)
    a0, a1 = MODEL.A[2, 0], MODEL.A[2, 2]
    angle = gz / (p * p - a1 * p - a0 + gz * (a0 + (a1 + lam) * p))
    np.testing.assert_allclose(lc.loop_response(loop, w), [(p + lam) * angle, angle], rtol=1e-10)


def test_harmonic_balance_solutions_satisfy_the_closed_form_balance():
    sols = lc.harmonic_balance(lc.sta_loop(MODEL, lam=1.5, tau_m=0.155), lc.sta_df(0.3, 0.05))
    assert len(sols) == 1 and sols[0].stable
    c = sols[0]
    W = lc.loop_response(lc.sta_loop(MODEL, lam=1.5, tau_m=0.155), c.omega_rad_s)[0]
    N = -lc.C_STA * 0.3 / math.sqrt(c.amplitude) + 1j * 4 * 0.05 / (math.pi * c.amplitude * c.omega_rad_s)
    assert abs(W * N - 1.0) < 1e-5


def test_measure_oscillation_reads_a_sinusoid():
    t = np.arange(0.0, 30.0, 0.001)
    f, a = lc.measure_oscillation(t, 0.3 + 2e-3 * np.sin(2 * math.pi * 1.37 * t + 0.4))
    assert f == pytest.approx(1.37, rel=2e-3) and a == pytest.approx(2e-3, rel=1e-3)


@pytest.mark.parametrize("case", ["sta_lag", "sta3_lag_delay"])
def test_the_twin_oscillates_where_harmonic_balance_says(case):
    """Frequency within 10 %, amplitude within 25 %."""
    pred = max((c for c in lc.predict(case) if c.stable), key=lambda c: c.amplitude)
    twin = lc.twin_oscillation(lc.case_scenario(case, duration=45.0), settle=25.0)
    assert abs(pred.frequency_hz / twin["frequency_hz"] - 1) < 0.10
    assert abs(pred.amplitude / twin["amplitude"] - 1) < 0.25
