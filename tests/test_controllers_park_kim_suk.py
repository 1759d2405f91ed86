"""Park, Kim & Suk's laws: observers on the analytic model, the barrier gain, and
every shipped law stabilising the nominal twin and tracking a step on both axes within +-24 V."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import expm

from conftest import ROOT, SCENARIOS
from controllers.adaptive_sta import AdaptiveStaAxis, AdaptiveStaGains
from controllers.linear_model import aero2_linear_model
from controllers.pi_observer import POLE_SETS, AxisObserver, AxisObserverPair, axis_poles
from controllers.smc_barrier import BarrierGain
from twin.config.compare_spec import load_compare
from twin.pipeline.run import run_scenario
from twin.config.scenario import parse_scenario

TABLE1 = dict(Jp=0.0232, Jy=0.0238, Dp=0.0020, Dy=0.0019, Ksp=0.0074,
              Kpp=0.0032, Kpy=0.0014, Kyp=-0.0032, Kyy=0.0061, Dt=0.1674)
MODEL = aero2_linear_model(**TABLE1)
R2D = 180.0 / math.pi


def test_the_new_controller_modules_import_no_mujoco():
    code = ("import sys, controllers.pd, controllers.smc_barrier, controllers.sta, controllers.adaptive_sta,"
            " controllers.pi_observer, controllers.pi_observer_smc, controllers.axis_law;"
            "print('mujoco' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


@pytest.mark.parametrize("name", sorted(POLE_SETS))
@pytest.mark.parametrize("integral", [True, False])
def test_named_pole_sets_place_the_per_axis_observer_eigenvalues(name, integral):
    poles = axis_poles(name, integral=integral)
    assert len(poles) == (3 if integral else 2)
    a0, a1 = -TABLE1["Ksp"] / TABLE1["Jp"], -TABLE1["Dp"] / TABLE1["Jp"]
    obs = AxisObserver(a0, a1, poles, integral=integral, period=0.001)
    A = np.array([[0.0, 1.0, 0.0], [a0, a1, 1.0], [0.0, 0.0, 0.0]])[:obs.n, :obs.n]   # eq. (40)
    C = np.eye(1, obs.n)
    eig = np.sort(np.linalg.eigvals(A - obs.L[:, None] @ C).real)
    np.testing.assert_allclose(eig, sorted(poles), rtol=1e-8)


def _plant_with_bias(u_cmd, bias, x0, duration=20.0, T=0.001):
    """Exact ZOH run of eq. (4) with input u_cmd + bias; P and PI observers fed u_cmd only."""
    M = np.zeros((6, 6))
    M[:4, :4], M[:4, 4:] = MODEL.A, MODEL.B
    E = expm(M * T)
    Ad, Bd = E[:4, :4], E[:4, 4:]
    p_obs = AxisObserverPair(MODEL, "fast", integral=False, period=T)
    pi_obs = AxisObserverPair(MODEL, "fast", integral=True, period=T)
    x = np.array(x0, dtype=float)
    for _ in range(int(duration / T)):
        for obs in (p_obs, pi_obs):
            obs.step(u_cmd[0], u_cmd[1], x[0], x[1])
        x = Ad @ x + Bd @ (np.asarray(u_cmd) + bias)
    return x, p_obs, pi_obs


def test_pi_observer_integral_state_removes_the_offset_a_constant_input_bias_leaves_in_the_p_observer():
    bias = np.array([0.5, -0.3])  # V, unknown to both observers
    # the plant rests at the equilibrium of the total input (no yaw acceleration: Kyp Vp + Kyy Vy = 0)
    total = np.array([1.5, 1.5 * 0.0032 / 0.0061])
    theta_eq = (MODEL.input_block @ total)[0] / (TABLE1["Ksp"] / TABLE1["Jp"])
    x, p_obs, pi_obs = _plant_with_bias(tuple(total - bias), bias, (theta_eq, 0.0, 0.0, 0.0))
    assert abs(x[2]) < 1e-9 and abs(x[3]) < 1e-9
    p_err = np.abs(np.asarray(p_obs.x) - x)
    pi_err = np.abs(np.asarray(pi_obs.x) - x)
    assert p_err[2] > 1e-3 and p_err[0] > 1e-5       # the P observer keeps a rate and angle offset
    assert pi_err.max() < 1e-6                       # the PI observer's does not
    np.testing.assert_allclose(pi_obs.h_volts(), -bias, atol=1e-5)   # h = -B^-1 dhat cancels the bias (eq. 42)


def test_barrier_gain_switches_phase_when_s_first_reaches_half_eps_and_stays_finite():
    eps, T = 0.1, 0.001
    g = BarrierGain(eps, m_bar=1.0, m0=0.05, m_scale=1.0, m_max=0.5, adapt="s_rate")
    s_values = np.concatenate([np.linspace(0.3, 0.0, 301), np.linspace(0.0, 0.3, 301), [5.0, 0.09]])
    phases, gains, ma = [], [], []
    for s in s_values:
        gains.append(g.value(s))
        phases.append(g.phase)
        g.advance(T, frozen=False)
        ma.append(g.Ma)
    phases = np.array(phases)
    k = int(np.argmax(phases == 1))
    assert abs(s_values[k]) <= eps / 2 < abs(s_values[k - 1])   # the first time |s| <= eps/2
    assert np.all(phases[k:] == 1)                              # and it never goes back
    # phase a: Ma' = m_bar |s'| (integrated), from m0
    np.testing.assert_allclose(ma[k - 1], 0.05 + 1.0 * (0.3 - s_values[k - 1]), rtol=1e-9)
    # phase b: Mb = |s| / (eps - |s|), capped at m_max outside the band; always finite
    for s, m in zip(s_values[k:], gains[k:]):
        want = 0.5 if abs(s) >= eps else min(abs(s) / (eps - abs(s)), 0.5)
        assert m == pytest.approx(want) and math.isfinite(m)


def test_adaptive_sta_gain_grows_outside_the_band_and_shrinks_inside_it():
    g = AdaptiveStaGains(lam=1.5, mu=0.2, alpha0=0.5, alpha_min=0.3, alpha_max=2.0, omega1=1.0, gamma1=2.0,
                         eps_b=0.1, lambda_b=0.01)
    law = AdaptiveStaAxis(g)
    law.output(1.0, 0.0)          # |s| = 1.5 > mu
    law.advance(0.1, frozen=False)
    assert law.alpha == pytest.approx(0.5 + 0.1)
    assert law.beta == pytest.approx(2 * 0.1 * law.alpha + 0.01 + 4 * 0.01)
    for _ in range(100):          # |s| = 0 < mu: alpha decreases to alpha_min, not below
        law.output(0.0, 0.0)
        law.advance(0.1, frozen=False)
    assert law.alpha == pytest.approx(0.3, abs=0.11) and law.alpha >= 0.3 - 1e-12


def _shipped_controllers():
    spec = load_compare(SCENARIOS / "compare_seed001.yaml")   # not relative: collected from any folder
    se = load_compare(SCENARIOS / "self_excitation.yaml")
    out = {k: v.controller.model_dump(mode="json") for k, v in spec.scenarios.items()}
    out.update({f"self_excitation.{k}": v.controller.model_dump(mode="json") for k, v in se.scenarios.items()})
    for name in ("nominal", "very_fast"):
        out[f"proposed.{name}"] = {**out["proposed"], "poles": name}
    return out


SHIPPED = _shipped_controllers()


def test_the_shipped_study_files_validate_from_any_working_directory(tmp_path):
    """The compare files name their scenarios' parts by paths of their own (nothing relative to
    the caller's folder): `validate` from an unrelated folder accepts them."""
    for name in ("compare_seed001.yaml", "self_excitation.yaml"):
        res = subprocess.run([sys.executable, "-m", "twin", "validate", str(SCENARIOS / name), "--quiet"],
                             cwd=tmp_path, capture_output=True, text=True,
                             env={**os.environ, "PYTHONPATH": str(ROOT)})
        assert res.returncode == 0, res.stderr[-2000:]
        assert "valid compare file" in res.stdout + res.stderr


@pytest.mark.parametrize("label", sorted(SHIPPED))
def test_each_shipped_law_stabilises_the_nominal_twin_and_tracks_a_step_on_both_axes(label):
    raw = {"name": f"step_{label}", "duration": 15.0, "seed": 0,
           "reference": {"pitch": {"type": "step", "final_deg": 10.0, "time": 0.5},
                         "yaw": {"type": "step", "final_deg": 20.0, "time": 0.5}},
           "controller": SHIPPED[label], "metrics": {"settle_window": 0.5}}
    out = run_scenario(parse_scenario(raw))
    rec = out.result.recording
    assert out.result.status == "ok"
    last = rec["t"] >= 12.0
    for axis in ("pitch", "yaw"):
        err = np.abs(rec[f"state.{axis}"] - rec[f"ref.{axis}"])[last] * R2D
        assert err.max() < 0.5, f"{label}: {axis} error {err.max():.3f} deg in the last 3 s"
    for motor in ("front", "back"):
        saturated = np.mean(np.abs(rec[f"u_applied.{motor}"]) >= 24.0 - 1e-9)
        assert saturated < 0.05, f"{label}: {motor} saturated {100 * saturated:.1f} % of the run"
        assert np.abs(rec[f"u_cmd.{motor}"][last]).max() < 24.0, f"{label}: {motor} still saturated"
