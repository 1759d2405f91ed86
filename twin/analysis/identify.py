"""``aero2-twin identify``: fit the rig parameters to measured experiments with mujoco.sysid.

The twin is fitted as MuJoCo's identification toolbox expects (``mujoco.sysid``,
the ``mujoco[sysid]==4.0.1`` extra): a :class:`~mujoco.sysid.ParameterDict` of the free
parameters, one :class:`~mujoco.sysid.ModelSequences` holding every experiment (its
voltages held at the physics step, its measured initial state, its measured channels),
:func:`~mujoco.sysid.build_residual_fn` rolling the model out through ``mujoco.rollout``,
:func:`~mujoco.sysid.optimize` (MuJoCo's Gauss-Newton least squares),
:func:`~mujoco.sysid.calculate_intervals` for the 95 % intervals and
``mujoco.sysid.report.default_report`` for the HTML report. Three things of sysid 4.0.1
are handled here (DESIGN.md, "The real rig"):

* **Scaling.** sysid has no parameter scaling, and the rig's numbers span 1e-7 (kQ) to
  1e-2 (Ksp): every free parameter is a *multiplier* of the base set's value (nominal 1,
  bounds [0.2, 5]), and the model is rebuilt from ``base.replace(name=base.name * x)``
  through the twin's own :func:`twin.plant.model.build_model` (one mapping of numbers to
  MJCF for runs, replays and fits).
* **Partial channels.** sysid matches a measured TimeSeries that covers only some sensors
  by column position. Here the measured TimeSeries always has the model's full sensor
  layout (``pitch_angle, yaw_angle, pitch_rate, yaw_rate, front_rotor_speed,
  back_rotor_speed``), with NaN where an experiment did not measure a channel, and the
  residual (``modify_residual``) gives those entries zero weight. It also reads the
  prediction at the step of each sample (rollout row n holds the sensors of the state at
  n dt; sysid labels it (n+1) dt) and scales each channel of each experiment by its own
  spread, sigma_c sqrt(N_c), so that a 20 s pitch test and a 35 s yaw drift weigh alike.
* **Local minima.** Fits started from the nominal values alone can stall: the fit is
  multi-start (the base set, then starts drawn log-uniformly in [1/2, 2] x base, seeded),
  and the start with the least cost wins.

Identifiability (what the three usual experiments pin; :func:`data_warnings` says when
data cannot pin a parameter): only ratios to the inertias are identifiable from angle
data, so Jp and Jy stay fixed and every fitted torque is in effect a torque / inertia; the
pitch pulse (front motor) pins Ksp, Dp, Cp (free decay: viscous vs Coulomb), the front
thrust kT_fwd and, through yaw, the drag kQ_fwd; the yaw pulse (back motor) pins Dy, Cy
and kT_fwd again; the drag coupling needs an experiment that records the other axis
(front volts -> yaw, back volts -> pitch); the spin-up reaction torques pin Jr. At one
voltage level thrust kT w^2 and the rotor speed w are confounded: the motor constants
Km, Rm stay fixed unless the rotor speed is measured or several levels are played; the
reverse coefficients need negative volts, the dead zone Cr small ones.
"""

from __future__ import annotations

import io
import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from twin.config.errors import ScenarioError
from twin.io.files import write_atomic
from twin.io.measured import Measurement
from twin.plant import rotor as rotor_physics
from twin.plant.model import build_model, build_spec
from twin.plant.params import PlantParams, params_to_yaml, resolve_params

__all__ = ["DEFAULT_FIT", "FITTABLE", "identify", "IdentifyResult", "data_warnings", "MULTIPLIER_BOUNDS"]

DEFAULT_FIT = ("Ksp", "Dp", "Cp", "Dy", "Cy", "kT_fwd", "kQ_fwd", "Jr")
"""Fitted when ``--fit`` is not given: what a pitch pulse, a yaw pulse and a two-motor step pin."""
FITTABLE = ("Jp", "Jy", "Dp", "Dy", "Ksp", "Cp", "Cy", "Jr", "Km", "Rm", "Dr", "Cr",
            "kT_fwd", "kT_rev", "kQ_fwd", "kQ_rev")
"""Parameters a rig fit may free (each as a multiplier of the base value, which must be > 0)."""
MULTIPLIER_BOUNDS = (0.2, 5.0)
DEFAULT_STARTS = 3
MAX_ITERS = 40
XTOL = 1e-5
"""Stop a start when the multipliers move less than this (relative): 0.001 % of a parameter."""
_SCALE_FLOOR = {"pitch_angle": 0.01, "yaw_angle": 0.01, "pitch_rate": 0.01, "yaw_rate": 0.01,
                "front_rotor_speed": 1.0, "back_rotor_speed": 1.0}
"""Smallest channel spread used to scale a residual (rad, rad/s): a channel that barely moves."""
_CHANNEL_SENSOR = {"pitch": "pitch_angle", "yaw": "yaw_angle", "pitch_rate": "pitch_rate", "yaw_rate": "yaw_rate",
                   "front_speed": "front_rotor_speed", "back_speed": "back_rotor_speed"}


def data_warnings(names: Sequence[str], measurements: Sequence[Measurement]) -> dict[str, str]:
    """Parameter -> why the data cannot pin it (before fitting; empty when all look pinned)."""
    has = lambda ch: any(ch in m.channels for m in measurements)  # noqa: E731
    pos = any(np.any(m.front_V > 2.0) or np.any(m.back_V > 2.0) for m in measurements)
    neg = any(np.any(m.front_V < -2.0) or np.any(m.back_V < -2.0) for m in measurements)
    speeds = has("front_speed") or has("back_speed")
    levels = {round(float(v)) for m in measurements for v in np.concatenate([m.front_V, m.back_V])
              if abs(v) > 2.0}
    small = any(np.any((np.abs(m.front_V) > 0.2) & (np.abs(m.front_V) < 3.0)) for m in measurements)
    coupling = any(("yaw" in m.channels and np.any(np.abs(m.front_V) > 2.0)) or
                   ("pitch" in m.channels and np.any(np.abs(m.back_V) > 2.0)) for m in measurements)
    out = {}
    for n in names:
        if n in ("Jp", "Jy"):
            out[n] = "only ratios to the inertias are identifiable from angle data (fix Jp, Jy)"
        elif n in ("Ksp", "Dp", "Cp") and not has("pitch"):
            out[n] = "no experiment measures pitch"
        elif n in ("Dy", "Cy") and not has("yaw"):
            out[n] = "no experiment measures yaw"
        elif n in ("kT_fwd", "kQ_fwd") and not pos:
            out[n] = "no experiment plays positive volts above the dead zone"
        elif n in ("kT_rev", "kQ_rev") and not neg:
            out[n] = "no experiment plays negative volts (reverse spin)"
        elif n == "kQ_fwd" and not coupling:
            out[n] = "the drag coupling needs front volts with yaw measured or back volts with pitch measured"
        elif n in ("Km", "Rm", "Dr") and not speeds and len(levels) < 2:
            out[n] = "needs measured rotor speeds or several voltage levels (thrust kT w^2 and w are confounded)"
        elif n == "Cr" and not small:
            out[n] = "needs small voltages (below ~3 V) to see the rotor dead zone"
    return out


@dataclass
class _Experiment:
    measurement: Measurement
    scale: np.ndarray   # per model sensor column
    target: np.ndarray  # (n_samples, nsensordata), NaN where not measured


@dataclass
class IdentifyResult:
    """What a fit found: the fitted set, the summary (identify.json) and the output folder."""

    params: PlantParams
    summary: dict
    out_dir: Path


def _experiments(measurements: Sequence[Measurement], model: mujoco.MjModel) -> list[_Experiment]:
    out = []
    for m in measurements:
        target = np.full((len(m.t), model.nsensordata), np.nan)
        scale = np.ones(model.nsensordata)
        for ch, sensor in _CHANNEL_SENSOR.items():
            if ch in m.channels:
                adr = int(model.sensor(sensor).adr[0])
                target[:, adr] = m.channels[ch]
                scale[adr] = max(float(np.std(m.channels[ch])), _SCALE_FLOOR[sensor]) * math.sqrt(len(m.t))
        out.append(_Experiment(m, scale, target))
    return out


def identify(measurements: Sequence[Measurement], out_dir: str | Path, *, base: str = "quanser_aero_rig",
             fit: Sequence[str] | None = None, fix: Sequence[str] | None = None, starts: int | None = None,
             timestep: float = 0.001, report: bool = True, seed: int = 0, max_iters: int = MAX_ITERS,
             n_threads: int = 2, echo: Callable[[str], None] = lambda _: None) -> IdentifyResult:
    """Fit the rig parameters to ``measurements`` and write the outputs to ``out_dir``.

    Args:
        measurements: the experiments (twin/io/measured.py).
        out_dir: params.yaml, identify.json, overlay_<experiment>.png, report/report.html.
        base: parameter set or file to start from (and to take the fixed parameters from).
        fit: the free parameters (default :data:`DEFAULT_FIT`); ``fix`` removes names from it.
        starts: multi-start count (default 3).
        timestep: physics step of the twin, s.
        report: write the sysid HTML report.
        seed: seeds the random starts.
        max_iters: Gauss-Newton iterations per start.
        n_threads: rollout threads (``mujoco.rollout``).
        echo: progress lines.

    Raises:
        ScenarioError: an unknown or unusable parameter name, or a bad base set.
    """
    from mujoco import sysid

    if not measurements:
        raise ScenarioError("identify", "DATA", "expected at least one experiment")
    try:
        base_params, _ = resolve_params(base)
    except ValueError as err:
        raise ScenarioError("--params", "", str(err)) from None
    names = list(fit) if fit is not None else list(DEFAULT_FIT)
    for n in list(names) + list(fix or ()):
        if n not in FITTABLE:
            raise ScenarioError("--fit/--fix", n, f"expected a rig parameter, one of {', '.join(FITTABLE)}")
        if getattr(base_params, n) <= 0:
            raise ScenarioError("--fit", n, f"the base value is {getattr(base_params, n)!r}; a multiplier needs "
                                            "a positive base value (set one in the base params.yaml)")
    names = [n for n in dict.fromkeys(names) if n not in set(fix or ())]
    if not names:
        raise ScenarioError("--fit/--fix", "", "no parameter left to fit")
    warnings = [f"{n}: {why}" for n, why in data_warnings(names, measurements).items()]
    starts = DEFAULT_STARTS if starts is None else starts

    def params_of(x: np.ndarray) -> PlantParams:
        return base_params.replace(**{n: getattr(base_params, n) * float(v) for n, v in zip(names, x)})

    def build(pd, _spec=None) -> mujoco.MjModel:
        return build_model(params_of(np.array([pd[n].value[0] for n in names])), rotor="rig",
                           timestep=timestep, scene=False)

    model0 = build_model(base_params, rotor="rig", timestep=timestep, scene=False)
    experiments = _experiments(measurements, model0)
    from twin.analysis.replay_measured import initial_state, step_controls

    controls, sensordata, inits = [], [], []
    for e in experiments:
        ctrl, steps = step_controls(model0, e.measurement)
        ctrl = np.vstack([ctrl, ctrl[-1:]])  # sysid rolls out one step fewer than control rows
        controls.append(sysid.TimeSeries(np.arange(len(ctrl)) * timestep, ctrl))
        sensordata.append(sysid.TimeSeries.from_names(e.measurement.t, e.target, model0))
        inits.append(initial_state(model0, e.measurement))
    with rotor_physics.set_aside():  # ModelSequences compiles the spec
        sequences = sysid.ModelSequences("aero2_rig", build_spec(base_params, rotor="rig", timestep=timestep,
                                                                 scene=False),
                                         [e.measurement.name for e in experiments], inits, controls, sensordata)
    rotor_physics.install()
    by_data = {id(ts.data): e for ts, e in zip(sensordata, experiments)}

    def modify_residual(params, pred, meas, model, return_pred_all, state=None, **_):
        e = by_data[id(meas.data)]
        steps = np.rint(meas.times / model.opt.timestep).astype(np.int64)
        predicted = pred.data[steps]
        res = (e.target - predicted) / e.scale
        res = np.where(np.isnan(e.target), 0.0, res)
        return res.ravel(), sysid.TimeSeries(meas.times, predicted, meas.signal_mapping), meas

    residual_fn = sysid.build_residual_fn(models_sequences=[sequences], build_model=build,
                                          modify_residual=modify_residual, resample_true=False,
                                          n_threads=n_threads)
    lo, hi = MULTIPLIER_BOUNDS

    def fresh(x0: np.ndarray):
        pd = sysid.ParameterDict()
        for n, v in zip(names, x0):
            pd.add(sysid.Parameter(n, nominal=1.0, min_value=lo, max_value=hi))
            pd[n].value[:] = v
        return pd

    def cost(x: np.ndarray, pd) -> tuple[float, list[np.ndarray]]:
        res = residual_fn(np.asarray(x, float), pd)[0]
        return float(sum(float(r @ r) for r in res)), res

    t0 = time.perf_counter()
    evaluations = [0]
    counted = residual_fn

    def residual_counted(x, params, **kw):
        evaluations[0] += 1 if np.ndim(x) == 1 else np.shape(x)[1]
        return counted(x, params, **kw)

    rng = np.random.default_rng(seed)
    x_starts = [np.ones(len(names))] + [np.exp(rng.uniform(math.log(0.5), math.log(2.0), len(names)))
                                        for _ in range(starts - 1)]
    initial_pd = fresh(np.ones(len(names)))
    cost_before = cost(np.ones(len(names)), initial_pd)
    best = None
    for k, x0 in enumerate(x_starts):
        pd = fresh(x0)
        trace = io.StringIO()  # the backend's per-iteration lines (kept out of the terminal)
        opt_pd, opt_res = sysid.optimize(pd, residual_counted, optimizer="mujoco", verbose=False,
                                         max_iters=max_iters, xtol=XTOL, output=trace)
        c, res = cost(opt_pd.as_vector(), opt_pd)
        echo(f"  start {k + 1}/{len(x_starts)}: cost {c:.4g} (from {cost(x0, fresh(x0))[0]:.4g})")
        if best is None or c < best[0]:
            best = (c, opt_pd, opt_res, res)
    wall = time.perf_counter() - t0
    c_best, opt_pd, opt_res, res_best = best
    x_best = opt_pd.as_vector()
    _, half = sysid.calculate_intervals(res_best, opt_res.jac)
    fitted = params_of(x_best)

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    parameters = {}
    for n, x, h in zip(names, x_best, half):
        b = getattr(base_params, n)
        parameters[n] = {"initial": b, "fitted": b * float(x), "multiplier": float(x),
                         "interval_95": [b * float(x - h), b * float(x + h)],
                         "interval_95_percent": 100.0 * float(h / x) if x else None}
        if not math.isfinite(h) or h > 0.5 * x:
            warnings.append(f"{n}: the data do not pin it (95 % interval +-{100 * h / x:.0f} % of the fit)")
        if x <= lo * 1.001 or x >= hi * 0.999:
            warnings.append(f"{n}: the fit sits on its bound ({x:g} x base): the model may lack something")

    from twin.analysis.replay_measured import fit_stats, simulate

    exp_rows = []
    for e in experiments:
        m = e.measurement
        before = simulate(m, base_params, "rig", timestep=timestep)
        after = simulate(m, fitted, "rig", timestep=timestep)
        row = {"name": m.name, "source": m.source, "channels": sorted(m.channels),
               "rmse_before": {}, "rmse_after": {}, "fit_percent_after": {}}
        for ch in m.channels:
            row["rmse_before"][ch] = fit_stats(m.channels[ch], before.channels[ch])["rmse"]
            s = fit_stats(m.channels[ch], after.channels[ch])
            row["rmse_after"][ch], row["fit_percent_after"][ch] = s["rmse"], s["fit_percent"]
        exp_rows.append(row)
        _overlay(m, before, after, out / f"overlay_{m.name}.png")

    summary = {"base": base, "fitted": names, "fixed": [n for n in FITTABLE if n not in names],
               "parameters": parameters, "experiments": exp_rows, "warnings": warnings,
               "cost_before": cost_before[0], "cost_after": c_best, "starts": len(x_starts),
               "evaluations": evaluations[0], "wall_s": wall, "timestep_s": timestep,
               "sysid": {"optimizer": "mujoco", "max_iters": max_iters,
                         "multiplier_bounds": list(MULTIPLIER_BOUNDS)}}
    source = f"aero2-twin identify on {', '.join(m.source for m in measurements)} from {base}"
    write_atomic(out / "params.yaml", params_to_yaml(fitted, rotor="rig", name=f"identified_{out.name}",
                                                      source=source))
    write_atomic(out / "identify.json", json.dumps(summary, indent=2))
    if report:
        from mujoco.sysid.report.defaults import default_report

        (out / "report").mkdir(exist_ok=True)
        default_report([sequences], initial_pd, opt_pd, residual_fn, opt_res, title="Aero rig identification",
                       save_path=out / "report", build_model=build, generate_videos=False)
    return IdentifyResult(fitted, summary, out)


def _overlay(m: Measurement, before, after, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    shown = [c for c in ("pitch", "yaw", "pitch_rate", "yaw_rate", "front_speed", "back_speed")
             if c in m.channels]
    fig, axes = plt.subplots(len(shown), 1, figsize=(8.0, 2.0 * len(shown)), sharex=True, layout="constrained",
                             squeeze=False)
    for ax, ch in zip(axes[:, 0], shown):
        ax.plot(m.t, m.channels[ch], color="k", lw=1.0, label="measured")
        ax.plot(m.t, before.channels[ch], ":", color="C0", lw=1.0, label="base set")
        ax.plot(m.t, after.channels[ch], "--", color="C3", lw=1.2, label="identified")
        ax.set_ylabel(f"{ch} ({'rad' if ch in ('pitch', 'yaw') else 'rad/s'})")
        ax.legend(loc="best", fontsize=7)
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle(f"{m.name}: measured, base set and identified twin", fontsize=10)
    tmp = path.with_name(path.stem + ".partial.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)
