"""Observer and 3-STA on the analytic linear model (eqs. 3-4), without MuJoCo."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.linalg import expm

from controllers.linear_model import aero2_linear_model
from controllers.luenberger import LuenbergerObserver, discretize_observer, observer_gain
from controllers.sta3 import Sta3Controller, Sta3Gains
from controllers.voltage_map import VoltageMap

TABLE1 = dict(Jp=0.0232, Jy=0.0238, Dp=0.0020, Dy=0.0019, Ksp=0.0074,
              Kpp=0.0032, Kpy=0.0014, Kyp=-0.0032, Kyy=0.0061, Dt=0.1674)
MODEL = aero2_linear_model(**TABLE1)
POLES = [-20.0, -21.0, -22.0, -23.0]


def test_controllers_package_imports_no_mujoco():
    code = ("import sys, controllers.sta3, controllers.luenberger, controllers.voltage_map;"
            "print('mujoco' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_observer_gain_places_the_poles_of_a_minus_lc():
    L = observer_gain(MODEL, POLES)
    eig = np.sort(np.linalg.eigvals(MODEL.A - L @ MODEL.C).real)
    np.testing.assert_allclose(eig, sorted(POLES), rtol=1e-8)


def test_observer_discretisation_is_the_exact_zoh_solution():
    L = observer_gain(MODEL, POLES)
    T = 0.001
    Ad, Bd, Ld = discretize_observer(MODEL, L, T)
    F = MODEL.A - L @ MODEL.C
    np.testing.assert_allclose(Ad, expm(F * T), rtol=1e-12)
    # Bd = integral_0^T expm(F s) ds B, checked by fine quadrature
    s = np.linspace(0, T, 2001)
    integral = np.trapezoid([expm(F * si) for si in s], s, axis=0)
    np.testing.assert_allclose(Bd, integral @ MODEL.B, rtol=1e-6, atol=1e-14)
    np.testing.assert_allclose(Ld, integral @ L, rtol=1e-6, atol=1e-12)


def _simulate_linear(controller, T, duration, ref, x0=(0, 0, 0, 0), disturbance=lambda t: (0.0, 0.0)):
    """Exact ZOH simulation of eq. (4) with +-24 V saturation; returns times, states, controller signals."""
    n = int(round(duration / T))
    M = np.zeros((6, 6))
    M[:4, :4] = MODEL.A
    M[:4, 4:] = MODEL.B
    E = expm(M * T)
    Ad, Bd = E[:4, :4], E[:4, 4:]
    x = np.array(x0, dtype=float)
    xs, sig = [], []
    for k in range(n):
        t = k * T
        u = np.array(controller.update(t, (float(x[0]), float(x[1])), ref(t)))
        u = np.clip(u + np.array(disturbance(t)), -24, 24)
        xs.append(x.copy())
        sig.append(controller.signals())
        x = Ad @ x + Bd @ u
    return np.arange(n) * T, np.array(xs), np.array(sig)


def _zoh(T):
    M = np.zeros((6, 6))
    M[:4, :4] = MODEL.A
    M[:4, 4:] = MODEL.B
    E = expm(M * T)
    return E[:4, :4], E[:4, 4:]


def test_observer_error_converges_from_a_wrong_initial_estimate():
    """At rest the error decays at the placed poles; on a moving plant it falls to the
    small residual a sampled observer keeps (the measurement is held over each period)."""
    T = 0.001
    Ad, Bd = _zoh(T)
    for u_of_t, x0, factor in (
        (lambda t: (0.0, 0.0), (0.0, 0.3, 0.0, 0.0), 1e-9),            # equilibrium: psi = 0.3 rad
        (lambda t: (3.0 * math.sin(t), -2.0), (0.0, 0.0, 0.0, 0.0), 1e-3),  # moving
    ):
        obs = LuenbergerObserver(MODEL, POLES, T, x0=(0.3, -0.4, 1.0, -1.0))
        x = np.array(x0)
        err = []
        for k in range(1500):
            u = u_of_t(k * T)
            err.append(np.linalg.norm(np.array(obs.x) - x))
            obs.step(u[0], u[1], float(x[0]), float(x[1]))
            x = Ad @ x + Bd @ np.array(u)
        assert err[0] > 1.0
        assert err[-1] < factor * err[0]


def test_voltage_map_inverts_the_input_block_and_cancels_known_terms():
    vm = VoltageMap(MODEL)
    x = [0.1, -0.2, 0.3, 0.4]
    u = vm.volts(0.2, -0.1, x)
    acc = MODEL.A[2:] @ np.array(x) + MODEL.B[2:] @ np.array(u)
    np.testing.assert_allclose(acc, [0.2, -0.1], atol=1e-12)


def test_sta3_sliding_variables_reach_zero_in_finite_time_on_the_linear_model():
    """No lag, no quantization: |phi| falls below 1e-3 and stays there under eq. (14). The
    true angles then sit within 0.15 deg of the references: the offset left is the bias
    that the constant part of the voltage disturbance puts into a (proportional)
    Luenberger observer's estimates (phi = 0 on a biased estimate)."""
    T = 0.001
    ctrl = Sta3Controller(MODEL, pitch=Sta3Gains(0.5, 0.5, 0.05), yaw=Sta3Gains(0.5, 0.5, 0.05),
                          observer_poles=POLES, period=T, v_max=24.0)
    ref = lambda t: (math.radians(5), math.radians(-10), 0.0, 0.0, 0.0, 0.0)
    dist = lambda t: (0.2 * math.sin(t) + 0.5, 0.2 * math.sin(t) - 1.0)
    t, xs, sig = _simulate_linear(ctrl, T, 12.0, ref, disturbance=dist)
    phi = np.abs(sig[:, 4:6])
    for axis in (0, 1):
        outside = np.nonzero(phi[:, axis] >= 1e-3)[0]
        assert t[outside[-1]] < 8.0, f"axis {axis}: |phi| still above 1e-3 at {t[outside[-1]]:.2f} s"
    np.testing.assert_allclose(xs[-1, :2], [math.radians(5), math.radians(-10)], atol=math.radians(0.15))


def test_sta3_integral_state_rebuilds_a_constant_disturbance():
    """P converges to minus the disturbance's acceleration (the 'third state' of eq. 12)."""
    T = 0.001
    ctrl = Sta3Controller(MODEL, pitch=Sta3Gains(0.5, 0.5, 0.05), yaw=Sta3Gains(0.5, 0.5, 0.05),
                          observer_poles=POLES, period=T, v_max=24.0)
    ref = lambda t: (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    dv = (1.0, -1.0)
    _, xs, sig = _simulate_linear(ctrl, T, 30.0, ref, disturbance=lambda t: dv)
    disturbance_accel = MODEL.B[2:] @ np.array(dv)
    # the observer absorbs part of the input offset into its estimate; the sum of P and
    # the residual rebuilds the disturbance to within a few percent
    np.testing.assert_allclose(-sig[-1, 6:8], disturbance_accel, rtol=0.1, atol=2e-3)


def test_sta3_freezes_p_while_saturated():
    T = 0.001
    ctrl = Sta3Controller(MODEL, observer_poles=POLES, period=T, v_max=24.0)  # Table 2 gains
    ref = (1.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # a large step: the command saturates at once
    u = ctrl.update(0.0, (0.0, 0.0), ref)
    assert max(abs(u[0]), abs(u[1])) > 24.0
    assert ctrl.P == [0.0, 0.0]


def test_gains_must_be_positive():
    with pytest.raises(ValueError):
        Sta3Gains(-1.0, 1.0, 1.0)
