"""The four-wing MAV's figures of Park, Kim & Suk (2025) on the twin: Figs. 5, 6, 7, 8-9.

* Fig. 5, prediction: the sliding motion ``s_hat = F x_hat = 0`` (``F = [0, 1, lam]`` on
  ``[u, q, theta]``) of the pitch axis with the paper's PI observer (angle and rate
  measured, eqs. 20-21) and the servo ``G_z`` at bandwidth w in front of the plant. Its
  stability, conditions (i)-(ii) of eqs. (29), (37)-(39), is read from the invariant zeros
  of the closed path ``nu_cmd -> s_hat`` (plant, actuator, observer): those are the roots
  of (39) less copies of the observer's and the actuator's own (stable) poles, so the
  largest real part crosses zero at the same bandwidth (the cross-check of
  :func:`twin.analysis.stability.zero_dynamics`, here for a multi-output observer).
  :func:`twin.analysis.stability.critical_bandwidth` finds the crossing.
* Fig. 5, twin: hover flights, the pitch started ``offset_deg`` off, no noise, no flapping
  wobble, no notch, with the servo bandwidth swept; the growth rate of the pitch error
  (:func:`twin.analysis.stability_check.growth_rate`) crosses zero at the twin's boundary
  (:func:`twin.analysis.stability_check.zero_crossing`).
* Fig. 6: the barrier SMC with no observer, a P observer and the PI observer, the notch on.
* Fig. 7: the proposed law with the three pole sets: the oscillation of pitch and pitch
  rate, its frequency and the mean distance |s| to the manifold after the take-off
  transient, and how much of the time the wing-root deflection sits at its limit. A cycle
  that saturates the input is a square wave of angular acceleration (a relay cycle): its
  rate is a triangle of amplitude a/(4f) and its angle a/(32 f^2), so the amplitude falls
  with the square of the frequency (:func:`relay_cycle`).
* Figs. 8-9: the four laws over the trials of a flight scenario: RMSE and effort.

Figs. 6-9 leave out the first :data:`TAKEOFF_S` of each flight and need :data:`WINDOW_S`
after it; :func:`figure_problem` says, before anything flies, why a scenario cannot give a
figure (too short, or Fig. 5 / Fig. 7 without the observer they study).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.linalg import eigvals
from scipy.signal import periodogram

from controllers.pi_observer_mimo import observer_gains, set_poles
from twin.analysis.stability import actuator_ss, critical_bandwidth
from twin.analysis.stability_check import TwinPoint, growth_rate, zero_crossing
from twin.config.fwmav_scenario import FwmavScenario, derive
from twin.plant.fwmav.control import LAWS, AxisDesign
from twin.sim.fwmav_run import FlightResult, design_model, fly, fly_trials

__all__ = ["TAKEOFF_S", "WINDOW_S", "figure_problem", "sliding_zeros", "fig5_prediction", "fig5_twin_sweep", "oscillation", "relay_cycle", "fig6_observers",
           "fig7_poles", "fig89_comparison", "PAPER_FIG7_ANGLE_DEG", "PAPER_FIG7_RATE_DEG_S"]

TAKEOFF_S = 2.0
"""Figs. 6-9: the first seconds of a flight (the take-off) are left out of the figures' numbers."""
WINDOW_S = 2.0
"""Figs. 6-9: the least flight after :data:`TAKEOFF_S` (s): one cycle of 0.5 Hz, the lowest
frequency of the oscillation's band (:func:`oscillation`)."""
PAPER_FIG7_ANGLE_DEG = 10.0
"""Fig. 7: the very fast set's pitch angle oscillates within +-10 deg ..."""
PAPER_FIG7_RATE_DEG_S = 150.0
"""... and its pitch rate within +-150 deg/s."""


def _observer(sc: FwmavScenario) -> str:
    """The state source the scenario's law flies with (AttitudeController's default: pi for the proposed law)."""
    return sc.controller.observer or ("pi" if sc.controller.law == "pi_observer_smc" else "none")


def figure_problem(sc: FwmavScenario, figure: str) -> tuple[str, str] | None:
    """Why ``sc`` cannot give ``figure`` (``5``, ``6``, ``7`` or ``89``): (scenario key, what is expected);
    None when it can. Fig. 5 predicts the proposed law with its PI observer (its flights take
    the scenario's law and are 6 s long whatever its duration); Fig. 7 flies the observer's three
    pole sets; Figs. 6-9 need :data:`WINDOW_S` of flight after :data:`TAKEOFF_S`."""
    law, observer = sc.controller.law, _observer(sc)
    if figure == "5" and (law, observer) != ("pi_observer_smc", "pi"):
        key = "controller.law" if law != "pi_observer_smc" else "controller.observer"
        return key, (f"expected the proposed law pi_observer_smc with observer pi for figure 5 (eq. 39 predicts its "
                     f"sliding motion), got law {law} with observer {observer}")
    if figure == "7" and observer == "none":
        return "controller.observer", (f"expected p or pi for figure 7 (it flies the observer's pole sets), got law {law} "
                                       "with no observer")
    least = TAKEOFF_S + WINDOW_S
    if figure in ("6", "7", "89") and sc.duration < least:
        return "duration", (f"expected at least {least:g} s for figure {figure} ({TAKEOFF_S:g} s of take-off left "
                            f"out, then {WINDOW_S:g} s), got {sc.duration:g} s")
    return None


def sliding_zeros(design: AxisDesign, *, lam: float, poles: str | Sequence[float], bandwidth_rad_s: float,
                  zeta: float = 0.5, integral: bool = True) -> np.ndarray:
    """Invariant zeros (1/s) of ``nu_cmd -> s_hat`` with the servo at ``bandwidth_rad_s`` (module docstring)."""
    A, B, C = design.A, design.B, design.C
    n = A.shape[0]
    p = set_poles(poles, n, integral=integral) if isinstance(poles, str) else tuple(poles)
    Lp, Li = observer_gains(A, B, C, p, integral=integral)
    Az, Bz, Cz = actuator_ss("second_order", bandwidth_rad_s, zeta)
    nz = Az.shape[0]
    o = n + nz
    N = o + n + 1
    M = np.zeros((N, N))
    M[:n, :n], M[:n, n:o], M[n:o, n:o] = A, B @ Cz, Az
    M[o:o + n, o:o + n] = A - Lp @ C
    M[o:o + n, :n] = Lp @ C
    M[o:o + n, o + n:] = -B
    M[o + n:, :n] = -Li @ C
    M[o + n:, o:o + n] = Li @ C
    Bc = np.zeros((N, 1))
    Bc[n:o], Bc[o:o + n] = Bz, B
    Cc = np.zeros((1, N))
    Cc[0, o + n - 2:o + n] = (1.0, lam)              # s_hat = q_hat + lam theta_hat
    P = np.block([[M, Bc], [Cc, np.zeros((1, 1))]])
    Q = np.zeros((N + 1, N + 1))
    Q[:N, :N] = np.eye(N)
    z = eigvals(P, Q)
    return z[np.isfinite(z) & (np.abs(z) < 1e6)]


def fig5_prediction(*, lam: float = 5.0, sets: Sequence[str] = ("nominal", "fast", "very_fast"),
                    lo: float = 5.0, hi: float = 500.0, zeta: float = 0.5) -> dict[str, float | None]:
    """The critical servo bandwidth (rad/s) of each pole set on the nominal pitch axis."""
    pitch = design_model()[0]
    out = {}
    for name in sets:
        out[name] = critical_bandwidth(
            lambda w: float(np.max(sliding_zeros(pitch, lam=lam, poles=name, bandwidth_rad_s=w, zeta=zeta).real)),
            lo, hi)
    return out


def fig5_twin_sweep(sc: FwmavScenario, bandwidths: Sequence[float], *, offset_deg: float = 2.0,
                    duration: float = 6.0) -> tuple[list[TwinPoint], float | None]:
    """Twin hover flights over ``bandwidths`` (module docstring); (points, crossing rad/s)."""
    base = derive(sc, {"duration": duration, "plant.flapping": False, "plant.actuators.notch": False,
                       "plant.estimate.angle_noise_deg": 0.0, "plant.estimate.rate_noise_deg_s": 0.0,
                       "plant.estimate.latency_s": 0.0, "plant.dummy_mass.enabled": False,
                       "start": [0.0, 0.0, 1.0]})
    designs = design_model()
    points = []
    for w in bandwidths:
        run = derive(base, {"plant.actuators.servo_omega": float(w)})
        try:
            r = fly(run, designs=designs, pitch_offset_rad=math.radians(offset_deg))
            e = r["att.pitch"] - r["ref.pitch"]
            last = r["t"] >= r["t"][-1] - 1.0
            points.append(TwinPoint(float(w), growth_rate(r["t"], e, window=1.0),
                                    float(np.max(np.abs(e[last]))), "ok"))
        except FloatingPointError:
            points.append(TwinPoint(float(w), None, math.inf, "diverged"))
    return points, zero_crossing(points)


def oscillation(r: FlightResult, axis: str = "pitch", *, skip_s: float = TAKEOFF_S) -> dict[str, float]:
    """Half peak-to-peak of the angle (deg) and rate (deg/s) about their means, the mean |s| (rad/s)
    and the angle's dominant frequency (Hz: the periodogram's peak within 0.5-20 Hz, linear trend
    removed), over ``t >= skip_s``."""
    keep = r["t"] >= skip_s
    rate = {"pitch": "rate.q", "roll": "rate.p"}[axis]
    a = np.degrees(r[f"att.{axis}"][keep])
    w = np.degrees(r[rate][keep])
    f, power = periodogram(a, fs=r.scenario.controller.rate_hz, detrend="linear")
    band = (f >= 0.5) & (f <= 20.0)
    return {"angle_amp_deg": float((a.max() - a.min()) / 2), "rate_amp_deg_s": float((w.max() - w.min()) / 2),
            "mean_abs_s": float(np.mean(np.abs(r[f"s.{axis}"][keep]))),
            "frequency_hz": float(f[band][np.argmax(power[band])]) if band.any() else math.nan}


def relay_cycle(rate_amp_rad_s: float, frequency_hz: float) -> dict[str, float]:
    """The square-wave (bang-bang) limit cycle of a double integrator with that rate amplitude and
    frequency: the angular acceleration it switches between (``4 f w``, rad/s^2: the rate is a
    triangle of amplitude a T / 4) and the angle amplitude it gives (``a / (32 f^2)``, deg)."""
    accel = 4.0 * frequency_hz * rate_amp_rad_s
    return {"accel_rad_s2": accel, "angle_amp_deg": math.degrees(accel / (32.0 * frequency_hz ** 2))}


def fig6_observers(sc: FwmavScenario) -> dict[str, dict[str, float]]:
    """The barrier SMC with observer none / p / pi (the proposed band and pole set of ``sc``)."""
    out = {}
    for obs in ("none", "p", "pi"):
        r = fly(derive(sc, {"controller.law": "smc_barrier", "controller.observer": obs}))
        out[obs] = {**oscillation(r, "pitch"), **{f"roll_{k}": v for k, v in oscillation(r, "roll").items()},
                    **r.metrics(skip_s=TAKEOFF_S)}
    return out


def fig7_poles(sc: FwmavScenario) -> dict[str, dict[str, float]]:
    """The proposed law with each pole set: oscillation and distance to the manifold (:func:`oscillation`),
    the fraction of ticks with the wing-root deflection at its limit (``saturated_fraction``: |act.e| >= 0.99)
    and, for a cycle that saturates, the acceleration of the relay cycle of that rate amplitude and
    frequency (``relay_accel_rad_s2``), and the paper's amplitudes read as a square-wave cycle (``paper_relay``: :func:`relay_cycle` at
    +-150 deg/s and the frequency that gives +-10 deg with it)."""
    out: dict[str, dict[str, float]] = {}
    for name in ("nominal", "fast", "very_fast"):
        r = fly(derive(sc, {"controller.poles": name}))
        keep = r["t"] >= TAKEOFF_S
        osc = oscillation(r, "pitch")
        saturated = float(np.mean(np.abs(r["act.e"][keep]) >= 0.99))
        relay = relay_cycle(math.radians(osc["rate_amp_deg_s"]), osc["frequency_hz"]) if saturated > 0 else None
        out[name] = {**osc, "saturated_fraction": saturated,
                     "relay_accel_rad_s2": relay["accel_rad_s2"] if relay else None}
    rate, angle = math.radians(PAPER_FIG7_RATE_DEG_S), math.radians(PAPER_FIG7_ANGLE_DEG)
    out["paper_relay"] = {"frequency_hz": rate / (8.0 * angle), **relay_cycle(rate, rate / (8.0 * angle))}
    return out


def fig89_comparison(sc: FwmavScenario, laws: Sequence[str] = LAWS) -> dict[str, dict[str, list[float]]]:
    """Per law, the per-trial RMSE (deg) and effort of both axes over ``sc.trials`` trials."""
    out = {}
    for law in laws:
        rows = [r.metrics(skip_s=TAKEOFF_S) for r in fly_trials(derive(sc, {"controller.law": law}))]
        out[law] = {k: [row[k] for row in rows] for k in ("rmse_roll_deg", "rmse_pitch_deg", "effort_roll",
                                                          "effort_pitch")}
    return out
