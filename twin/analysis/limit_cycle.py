"""Describing-function prediction of the STA and 3-STA limit cycle under the motor lag (and a delay).

The loop is cut at the law's discontinuous part. Everything else is linear near the
origin and evaluated in the frequency domain at ``p = j w``: the plant per axis (eq. 3 of
Fellag & Belhocine), the common motor lag and delay ``G_z(p) = exp(-p (T_d + T/2)) / (tau_m p + 1)``
in front of it (T/2: the controller's zero-order hold at period T), the voltage map's
cancellation ``-A_lower xhat`` and the law's linear terms, and the observer (the 4-state
Luenberger observer of the 3-STA, eqs. 5-7) or the measured state (no observer)::

    x' = A x + B G_z nu,   xhat' = A xhat + B nu + L C (x - xhat),   nu = -K xhat + E v

The nonlinear part acts on one axis (the other's v = 0):

* STA (controllers/sta.py): input s = xhat_rate + lam xhat_angle,
  ``v = -k1 |s|^(1/2) sign s + w``, ``w' = -k2 sign s``; for ``s = a sin(w t)`` its describing
  function is ``N = -1.1128 k1 / sqrt(a) + j 4 k2 / (pi a w)`` (1.1128 = (4/pi) int_0^(pi/2)
  sin^(3/2));
* 3-STA (controllers/sta3.py, eqs. 11-13): inputs z1 = xhat_angle, z2 = xhat_rate (their
  ratio is fixed by the linear loop at w), ``phi = z2 + k2 |z1|^(2/3) sign z1``,
  ``v = -k1 |phi|^(1/2) sign phi + P``, ``P' = -k3 sign phi``; its describing function is the
  fundamental of v over one period of ``z1 = a sin(w t)``, computed by quadrature.

Harmonic balance ``W(jw) N(a, w) = 1`` (W: v -> the first input) gives the amplitude a
and frequency w of the predicted oscillation (Gelb & Vander Velde; for the STA, Boiko &
Fridman 2005). :func:`measure_oscillation` reads the twin's: the peak of the input's
spectrum over the last part of a run and the amplitude of a least-squares sinusoid at
that frequency.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import fsolve

__all__ = ["LoopModel", "sta_loop", "sta3_loop", "loop_response", "sta_df", "sta3_df", "harmonic_balance", "LimitCycle",
           "measure_oscillation", "CASES", "case_scenario", "predict", "twin_oscillation", "limit_cycle_report",
           "limit_cycle_figure"]

C_STA = 4.0 / math.pi * 0.8740191847640399   # (4/pi) int_0^(pi/2) sin^(3/2) = 1.11284


@dataclass(frozen=True)
class LoopModel:
    """The linear part of the loop (module docstring); matrices per :class:`controllers.linear_model.LinearModel`.

    Attributes:
        A, C: the plant, eq. (4) (4x4, 2x4); B (4x2) its input in accelerations: the voltage
            map's inverse of B's input block makes nu (rad/s^2) act as [0; I] nu.
        L: observer gain (4x2), or None (the law reads the measured state).
        K: nu = -K xhat + E v (2x4): A_lower plus the law's linear terms.
        axis: 0 (pitch) or 1 (yaw): where v enters (E = e_axis).
        tau_m: motor lag, s; delay: extra input delay, s; period: controller period, s.
        outputs: rows (k x 8) on [x, xhat]: the describing function's inputs (first rows),
            then anything else to report (the true angle).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    L: np.ndarray | None
    K: np.ndarray
    axis: int
    tau_m: float
    delay: float
    period: float
    outputs: np.ndarray


def sta_loop(model, *, lam: float, axis: int = 0, tau_m: float, delay: float = 0.0,
             period: float = 0.001) -> LoopModel:
    """The STA's loop without observer (measured angles and rates): K = A_lower + lam on the
    rate; outputs (s, angle)."""
    K = model.axis_stiffness().copy()
    K[axis, axis + 2] += lam
    out = np.zeros((2, 8))
    out[0, 4 + axis], out[0, 4 + axis + 2], out[1, axis] = lam, 1.0, 1.0
    return LoopModel(model.A, _ACCEL_INPUT, model.C, None, K, axis, tau_m, delay, period, out)


def sta3_loop(model, L: np.ndarray, *, axis: int = 0, tau_m: float, delay: float = 0.0,
              period: float = 0.001) -> LoopModel:
    """The 3-STA's loop behind the Luenberger observer L (4x2): K = A_lower; outputs (z1, z2) on
    the estimate, then the true angle."""
    out = np.zeros((3, 8))
    out[0, 4 + axis], out[1, 4 + axis + 2], out[2, axis] = 1.0, 1.0, 1.0
    return LoopModel(model.A, _ACCEL_INPUT, model.C, L, model.axis_stiffness().copy(), axis, tau_m, delay,
                     period, out)


_ACCEL_INPUT = np.vstack([np.zeros((2, 2)), np.eye(2)])


def loop_response(m: LoopModel, w: float) -> np.ndarray:
    """Complex gains (k,) from v (acceleration, rad/s^2) to the describing function's inputs at w rad/s."""
    p = 1j * w
    gz = np.exp(-p * (m.delay + 0.5 * m.period)) / (m.tau_m * p + 1.0)
    n = m.A.shape[0]
    # unknowns [x (n), xhat (n), nu (2)]
    M = np.zeros((2 * n + 2, 2 * n + 2), complex)
    rhs = np.zeros(2 * n + 2, complex)
    M[:n, :n] = p * np.eye(n) - m.A
    M[:n, 2 * n:] = -m.B * gz
    if m.L is None:
        M[n:2 * n, n:2 * n] = np.eye(n)
        M[n:2 * n, :n] = -np.eye(n)
    else:
        M[n:2 * n, n:2 * n] = p * np.eye(n) - m.A + m.L @ m.C
        M[n:2 * n, :n] = -m.L @ m.C
        M[n:2 * n, 2 * n:] = -m.B
    M[2 * n:, n:2 * n] = m.K
    M[2 * n:, 2 * n:] = np.eye(2)
    rhs[2 * n + m.axis] = 1.0
    sol = np.linalg.solve(M, rhs)
    return m.outputs @ sol[:2 * n]


def _fundamental(v: np.ndarray) -> complex:
    """Phasor b1 + j a1 of v(theta) sampled on [0, 2 pi) (v ~ b1 sin + a1 cos)."""
    c = np.fft.rfft(v)[1] * 2.0 / v.size
    return complex(-c.imag, c.real)


_THETA = np.linspace(0.0, 2 * math.pi, 4096, endpoint=False)
_SIN = np.sin(_THETA)


def _integral(sig: np.ndarray, w: float) -> np.ndarray:
    """Zero-mean time integral over theta = w t of a periodic sample (rectangle rule)."""
    dt = (2 * math.pi / sig.size) / w
    out = np.cumsum(sig) * dt
    return out - out.mean()


def sta_df(k1: float, k2: float) -> Callable[[float, float, np.ndarray], complex]:
    """N(a, w) of the STA (module docstring) by quadrature; the ratio argument is unused."""
    def N(a: float, w: float, ratio: np.ndarray) -> complex:
        s = a * _SIN
        v = -k1 * np.sqrt(np.abs(s)) * np.sign(s) + _integral(-k2 * np.sign(s), w)
        return _fundamental(v) / a
    return N


def sta3_df(k1: float, k2: float, k3: float) -> Callable[[float, float, np.ndarray], complex]:
    """N(a, w) of the 3-STA for z1 = a sin(theta), z2 = Im(ratio a e^(j theta)) (module docstring)."""
    def N(a: float, w: float, ratio: np.ndarray) -> complex:
        z1 = a * _SIN
        r = complex(ratio[1] / ratio[0])
        z2 = a * abs(r) * np.sin(_THETA + np.angle(r))
        phi = z2 + k2 * np.abs(z1) ** (2.0 / 3.0) * np.sign(z1)
        v = -k1 * np.sqrt(np.abs(phi)) * np.sign(phi) + _integral(-k3 * np.sign(phi), w)
        return _fundamental(v) / a
    return N


@dataclass(frozen=True)
class LimitCycle:
    """A harmonic-balance solution: amplitude of the first input (its unit), frequency, the
    residual |W N - 1|, Loeb's stability of the cycle, and the amplitudes of every output
    row of the loop (the first is ``amplitude``; the last is the angle for the loops built
    by :func:`sta_loop` / :func:`sta3_loop`)."""

    amplitude: float
    omega_rad_s: float
    residual: float
    stable: bool
    output_amplitudes: tuple[float, ...]

    @property
    def frequency_hz(self) -> float:
        return self.omega_rad_s / (2 * math.pi)


def harmonic_balance(m: LoopModel, N: Callable[[float, float, np.ndarray], complex], *,
                     omegas: np.ndarray | None = None, amplitudes: np.ndarray | None = None) -> list[LimitCycle]:
    """Every solution of W(jw) N(a, w) = 1 found from the minima of |W N - 1| on a (w, a) grid,
    refined by Newton (fsolve on log a, log w); sorted by frequency."""
    omegas = np.geomspace(0.3, 600.0, 90) if omegas is None else omegas
    amplitudes = np.geomspace(1e-8, 1.0, 60) if amplitudes is None else amplitudes

    def residual(la: float, lw: float) -> complex:
        a, w = math.exp(la), math.exp(lw)
        W = loop_response(m, w)
        return W[0] * N(a, w, W) - 1.0

    def loeb(la: float, lw: float, h: float = 1e-4) -> bool:
        """Loeb's criterion on 1 + N G = 0 with G = -W: U_a V_w - U_w V_a > 0 (U + jV = 1 - W N)."""
        da = (-residual(la + h, lw) + residual(la - h, lw)) / (2 * h)
        dw = (-residual(la, lw + h) + residual(la, lw - h)) / (2 * h)
        return da.real * dw.imag - dw.real * da.imag > 0

    grid = np.array([[abs(residual(math.log(a), math.log(w))) for a in amplitudes] for w in omegas])
    found: list[LimitCycle] = []
    for i in range(1, len(omegas) - 1):
        for j in range(1, len(amplitudes) - 1):
            patch = grid[i - 1:i + 2, j - 1:j + 2]
            if grid[i, j] > patch.min() or grid[i, j] > 0.5:
                continue
            sol, info, ok, _ = fsolve(lambda z: [residual(*z).real, residual(*z).imag],
                                      [math.log(amplitudes[j]), math.log(omegas[i])], full_output=True)
            r = abs(residual(*sol))
            if ok != 1 or r > 1e-6:
                continue
            W = loop_response(m, math.exp(sol[1]))
            amps = tuple(float(math.exp(sol[0]) * abs(Wk / W[0])) for Wk in W)
            lc = LimitCycle(math.exp(sol[0]), math.exp(sol[1]), r, loeb(*sol), amps)
            if not any(abs(math.log(lc.omega_rad_s / f.omega_rad_s)) < 1e-3 for f in found):
                found.append(lc)
    return sorted(found, key=lambda c: c.omega_rad_s)


def measure_oscillation(t: np.ndarray, x: np.ndarray, *, f_min_hz: float = 0.2) -> tuple[float, float]:
    """(frequency Hz, amplitude) of the oscillation of x(t): the peak of the Hann-windowed,
    mean-removed amplitude spectrum above ``f_min_hz`` (refined by a parabola through the
    log-magnitudes of the three bins around it), and the amplitude of the least-squares
    sinusoid at that frequency."""
    x = np.asarray(x, float) - np.mean(x)
    dt = float(t[1] - t[0])
    n = x.size
    pad = 8 * n
    spec = np.abs(np.fft.rfft(x * np.hanning(n), pad))
    f = np.fft.rfftfreq(pad, dt)
    ok = f >= f_min_hz
    k = int(np.argmax(np.where(ok, spec, 0.0)))
    if 0 < k < spec.size - 1:
        y0, y1, y2 = np.log(spec[k - 1:k + 2] + 1e-300)
        k = k + 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
    fpk = float(k * (f[1] - f[0]))
    w = 2 * math.pi * fpk
    basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    coef = np.linalg.lstsq(basis, x, rcond=None)[0]
    return fpk, float(math.hypot(coef[0], coef[1]))


# ---- the shipped cases: prediction against the twin ----------------------------------------

CASES = {
    "sta_lag": {"law": "sta", "delay": 0.0},
    "sta_lag_delay": {"law": "sta", "delay": 0.028},
    "sta3_lag": {"law": "sta3", "delay": 0.0},
    "sta3_lag_delay": {"law": "sta3", "delay": 0.028},
}
"""The STA of the study (lam 1.5, k1 0.3, k2 0.05; measured rates) and the tuned 3-STA
(1.0, 0.5, 0.05; observer poles -20..-23) behind the Aero 2's motor lag, without and with
Park, Kim & Suk's 0.028 s motor delay."""

STA_GAINS = {"lam": 1.5, "k1": 0.3, "k2": 0.05}
STA3_GAINS = {"k1": 1.0, "k2": 0.5, "k3": 0.05}
STA3_POLES = [-20.0, -21.0, -22.0, -23.0]


def case_scenario(name: str, *, duration: float = 60.0, params: str = "fellag2024") -> dict:
    """The twin run of a case: pitch 1 deg off a constant 0 reference, no encoder quantization,
    no noise, the nominal plant with its motor lag (and the delay)."""
    case = CASES[name]
    if case["law"] == "sta":
        ctrl = {"type": "sta", "observer": "none", "pitch": dict(STA_GAINS), "yaw": dict(STA_GAINS)}
    else:
        ctrl = {"type": "sta3", "pitch": dict(STA3_GAINS), "yaw": dict(STA3_GAINS), "observer_poles": STA3_POLES}
    plant = {"params": params, "initial": {"pitch_deg": 1.0},
             "sensors": {"pitch_counts_per_rev": 0, "yaw_counts_per_rev": 0, "rate": "measured"}}
    if case["delay"]:
        plant["actuator"] = {"delay": case["delay"]}
    return {"name": f"limit_cycle_{name}", "duration": duration, "plant": plant, "controller": ctrl,
            "metrics": {"settle_window": 0.0}}


def predict(name: str, *, params: str = "fellag2024") -> list[LimitCycle]:
    """Harmonic-balance solutions of a case (pitch axis)."""
    from controllers.luenberger import observer_gain
    from twin.plant.params import get_params

    p = get_params(params)
    model = p.linear_model()
    case = CASES[name]
    if case["law"] == "sta":
        loop = sta_loop(model, lam=STA_GAINS["lam"], tau_m=p.tau_m, delay=case["delay"])
        return harmonic_balance(loop, sta_df(STA_GAINS["k1"], STA_GAINS["k2"]))
    loop = sta3_loop(model, observer_gain(model, STA3_POLES), tau_m=p.tau_m, delay=case["delay"])
    return harmonic_balance(loop, sta3_df(STA3_GAINS["k1"], STA3_GAINS["k2"], STA3_GAINS["k3"]))


def twin_oscillation(raw: dict, *, settle: float = 30.0, result=None) -> dict:
    """Run a case on the twin (or take its ``result``, a twin.sim.runtime.RunResult); frequency and
    amplitude of the describing function's input (s for the STA, z1 = xhat_pitch for the 3-STA)
    and of the pitch angle after ``settle`` s, and the last 5 s of that input for the figure."""
    if result is None:
        from twin.config.scenario import parse_scenario
        from twin.sim.runtime import Simulation

        result = Simulation(parse_scenario(raw, raw["name"])).run()
    rec = result.recording
    t = rec["t"]
    x = rec["ctrl.s.pitch"] if raw["controller"]["type"] == "sta" else rec["ctrl.xhat.pitch"] - rec["ref.pitch"]
    late = t >= settle
    f, a = measure_oscillation(t[late], x[late])
    _, a_angle = measure_oscillation(t[late], rec["state.pitch"][late] - rec["ref.pitch"][late])
    tail = t >= t[-1] - 5.0
    return {"status": result.status, "frequency_hz": f, "amplitude": a, "angle_amplitude_rad": a_angle,
            "tail_t": t[tail][::5].tolist(), "tail_x": x[tail][::5].tolist()}


def limit_cycle_report(*, workers: int = 2, params: str = "fellag2024") -> dict:
    """Every case: its predictions, the one compared (the stable cycle of largest amplitude:
    a run started outside it settles there), the twin's oscillation and the errors."""
    from twin.config.scenario import parse_scenario
    from twin.sim.batch import run_batch

    raws = {name: case_scenario(name, params=params) for name in CASES}
    results = run_batch([parse_scenario(r, r["name"]) for r in raws.values()], nthread=max(1, workers))
    twins = {}
    for (name, raw), res in zip(raws.items(), results):
        if isinstance(res, BaseException):
            raise res
        twins[name] = twin_oscillation(raw, result=res)
    cases = {}
    for name in CASES:
        sols = predict(name, params=params)
        stable = [c for c in sols if c.stable] or sols
        best = max(stable, key=lambda c: c.amplitude) if stable else None
        tw = twins[name]
        entry = {"law": CASES[name]["law"], "delay_s": CASES[name]["delay"],
                 "input": "s (rad/s)" if CASES[name]["law"] == "sta" else "z1 = xhat_pitch (rad)",
                 "solutions": [{"frequency_hz": c.frequency_hz, "amplitude": c.amplitude, "stable": bool(c.stable),
                                "angle_amplitude_rad": c.output_amplitudes[-1]} for c in sols],
                 "twin": tw}
        if best is not None:
            entry["prediction"] = {"frequency_hz": best.frequency_hz, "amplitude": best.amplitude,
                                   "angle_amplitude_rad": best.output_amplitudes[-1]}
            entry["frequency_error_percent"] = 100.0 * (best.frequency_hz - tw["frequency_hz"]) / tw["frequency_hz"]
            entry["amplitude_error_percent"] = 100.0 * (best.amplitude - tw["amplitude"]) / tw["amplitude"]
        cases[name] = entry
    return {"params": params, "cases": cases}


def limit_cycle_figure(report: dict):
    """Per case, the twin's oscillation over its last 5 s beside the predicted sinusoid
    (amplitude and frequency of harmonic balance, phase fitted to the twin)."""
    from twin.analysis.plots import agg_pyplot

    plt = agg_pyplot()
    cases = report["cases"]
    fig, axs = plt.subplots(2, 2, figsize=(11.0, 6.5), layout="constrained")
    for ax, (name, c) in zip(axs.ravel(), cases.items()):
        t, x = np.asarray(c["twin"]["tail_t"]), np.asarray(c["twin"]["tail_x"])
        ax.plot(t, x, color="C0", lw=1.4, label="twin")
        pred = c.get("prediction")
        if pred:
            w = 2 * math.pi * pred["frequency_hz"]
            basis = np.column_stack([np.sin(w * t), np.cos(w * t)])
            coef = np.linalg.lstsq(basis, x - x.mean(), rcond=None)[0]
            phase = math.atan2(coef[1], coef[0])
            ax.plot(t, x.mean() + pred["amplitude"] * np.sin(w * t + phase), "--", color="C3", lw=1.2,
                    label="describing function")
            ax.set_title(f"{name}: predicted {pred['frequency_hz']:.3f} Hz, {pred['amplitude']:.3g}; twin "
                         f"{c['twin']['frequency_hz']:.3f} Hz, {c['twin']['amplitude']:.3g}", fontsize=8)
        ax.set_xlabel("time (s)")
        ax.set_ylabel(c["input"])
        ax.legend(fontsize=7, loc="upper right")
    fig.suptitle("STA and 3-STA limit cycle behind the Aero 2 motor lag (tau_m = 0.155 s), with and without "
                 "a 0.028 s delay", fontsize=10)
    return fig
