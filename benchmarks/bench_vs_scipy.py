"""The 60 s paper scenario: the twin (Python and compiled callbacks) vs scipy ``solve_ivp``.

The scipy side is what a user would otherwise write: the linear model of eq. (4) plus the
first-order motor lag (time constant tau_m, the same ODE MuJoCo's ``filterexact``
integrates), the same controller object (Luenberger observer + 3-STA, Table 2 gains),
the same encoders, references and disturbances (14), the same +-24 V saturation and the
same 1 kHz zero-order-hold control loop, with ``solve_ivp`` (RK45, rtol 1e-8) from tick to
tick. Printed: wall times and their ratios, and the trajectory differences (the twin adds
the cos(theta) couplings and sin(theta) gravity torque the linear model drops).

    python benchmarks/bench_vs_scipy.py [--scenario FILE ...] [--duration 60]

By default both the paper scenario (Table 2 gains, raw squares: saturated, and on the
twin the arm flips over and yaw runs away, which the linear model cannot show) and the
tuned one (sta3_tracking.yaml), where the difference measures the dropped nonlinearity.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from twin.sim.compiled import CompiledSimulation, compile_info  # noqa: E402
from twin.plant.disturbances import DisturbanceSet  # noqa: E402
from twin.sim.runtime import Simulation  # noqa: E402
from twin.config.scenario import load_scenario  # noqa: E402
from twin.plant.sensors import Encoders  # noqa: E402

R2D = 180.0 / math.pi


def scipy_run(sc) -> tuple[np.ndarray, float]:
    """[t, theta, psi] per tick from the linear model + lag + controller under solve_ivp."""
    p = sc.plant.resolved_params()
    lin = p.linear_model()
    A, B = lin.A, lin.B
    tau = p.tau_m
    ctrl = sc.controller.build(lin, sc.control_period, p.v_max)
    enc = Encoders(sc.plant.sensors.spec(), sc.n_ticks, np.random.default_rng(sc.seed))
    dist = DisturbanceSet([d.build() for d in sc.disturbances])
    ref_p, ref_y = sc.reference.pitch.profile(), sc.reference.yaw.profile()
    T, vmax = sc.control_period, p.v_max
    ini = sc.plant.initial
    z = np.array([ini.pitch_deg / R2D, ini.yaw_deg / R2D, ini.pitch_rate_deg_s / R2D, ini.yaw_rate_deg_s / R2D,
                  0.0, 0.0])

    def f(t, z, u):
        x, s = z[:4], z[4:]
        dx = A @ x + B @ (s if tau > 0 else u)
        ds = (u - s) / tau if tau > 0 else np.zeros(2)
        return np.concatenate([dx, ds])

    out = np.empty((sc.n_ticks, 3))
    t0 = time.perf_counter()
    for k in range(sc.n_ticks):
        t = k * T
        out[k] = (t, z[0], z[1])
        rp, ry = ref_p(t), ref_y(t)
        r = (rp[0], ry[0], rp[1], ry[1], rp[2], ry[2])
        u0, u1 = ctrl.update(t, enc.measure(k, z[0], z[1]), r)
        ds = dist.sample(t)
        u = np.clip([u0 + ds[0], u1 + ds[1]], -vmax, vmax)
        z = solve_ivp(f, (t, t + T), z, args=(u,), method="RK45", rtol=1e-8, atol=1e-10).y[:, -1]
    return out, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", action="append", default=None,
                    help="scenario file (repeatable; default: the paper's and the tuned one)")
    ap.add_argument("--duration", type=float, default=60.0)
    args = ap.parse_args()
    compile_info()
    for path in args.scenario or [str(ROOT / "scenarios" / "fellag2024_paper.yaml"),
                                  str(ROOT / "scenarios" / "sta3_tracking.yaml")]:
        compare(path, args.duration)
        print()


def compare(path: str, duration: float) -> None:
    sets = [f"duration={duration}", f"metrics.settle_window={min(5.0, duration / 2)}"]
    sc = load_scenario(path, sets=sets)
    py = Simulation(sc).run()
    cc_sim = CompiledSimulation(load_scenario(path, sets=sets + ["controller.backend=compiled"]))
    cc_sim.run()  # warm-up
    cc = cc_sim.run()
    ref, scipy_s = scipy_run(sc)
    rows = [("twin, Python callback", py.wall_s), ("twin, compiled callback", cc.wall_s), ("scipy solve_ivp", scipy_s)]
    print(f"{sc.name}: {sc.duration:g} s simulated, control at {sc.controller.rate:g} Hz, "
          f"{sc.physics.timestep * 1e3:g} ms physics steps")
    print(f"{'':<26}{'wall s':>9}{'x real time':>13}{'scipy / this':>14}")
    for label, wall in rows:
        print(f"{label:<26}{wall:>9.3f}{sc.duration / wall:>13.0f}{scipy_s / wall:>14.1f}")
    n = min(py.recording.n, ref.shape[0])
    for label, res in (("Python", py), ("compiled", cc)):
        d_th = (res.recording["state.pitch"][:n] - ref[:n, 1]) * R2D
        d_ps = (res.recording["state.yaw"][:n] - ref[:n, 2]) * R2D
        print(f"twin ({label}) - scipy: pitch max {np.max(np.abs(d_th)):.3f} deg, RMS "
              f"{np.sqrt(np.mean(d_th ** 2)):.3f} deg; yaw max {np.max(np.abs(d_ps)):.3f} deg, RMS "
              f"{np.sqrt(np.mean(d_ps ** 2)):.3f} deg")
    print(f"final (pitch, yaw): twin ({py.recording['state.pitch'][n - 1] * R2D:.1f}, "
          f"{py.recording['state.yaw'][n - 1] * R2D:.1f}) deg, scipy ({ref[n - 1, 1] * R2D:.1f}, "
          f"{ref[n - 1, 2] * R2D:.1f}) deg")
    same = np.array_equal(py.recording.data, cc.recording.data)
    diff = float(np.max(np.abs(py.recording.data - cc.recording.data)))
    print(f"twin Python vs compiled: max |difference| over all recorded columns {diff:.3g} "
          f"({'bit-identical' if same else 'not bit-identical'})")


if __name__ == "__main__":
    main()
