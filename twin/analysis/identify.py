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
  staged and multi-start. Stage 1 runs the starts (the base set, then starts drawn
  log-uniformly in [1/2, 2] x base, seeded) on the model at a 4 ms physics step (4x
  cheaper), until one reaches the noise floor estimated from the data
  (:meth:`RigProblem.noise_floor`); stage 2 refines the best at the real step.
* **Intervals.** ``calculate_intervals`` assumes independent residual samples; encoder
  quantization and friction dead stops make them correlated for seconds, and its
  intervals then miss the truth (measured on synthetic data). identify.json gives its
  intervals and, as ``interval_95``, Newey-West robust ones (:meth:`RigProblem.intervals`).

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

from twin.core.errors import ScenarioError
from twin.core.files import write_atomic
from twin.io.measured import Measurement
from twin.plant import rotor as rotor_physics
from twin.plant.model import build_model, build_spec
from twin.plant.params import PlantParams, params_to_yaml, resolve_params

__all__ = ["DEFAULT_FIT", "FITTABLE", "identify", "IdentifyResult", "RigProblem", "data_warnings",
           "MULTIPLIER_BOUNDS"]

DEFAULT_FIT = ("Ksp", "Dp", "Cp", "Dy", "Cy", "kT_fwd", "kQ_fwd", "Jr")
"""Fitted when ``--fit`` is not given: what a pitch pulse, a yaw pulse and a two-motor step pin."""
FITTABLE = ("Jp", "Jy", "Dp", "Dy", "Ksp", "Cp", "Cy", "Jr", "Km", "Rm", "Dr", "Cr",
            "kT_fwd", "kT_rev", "kQ_fwd", "kQ_rev")
"""Parameters a rig fit may free (each as a multiplier of the base value, which must be > 0)."""
MULTIPLIER_BOUNDS = (0.2, 5.0)
DEFAULT_STARTS = 3
MAX_ITERS = 20
XTOL = 1e-5
HAC_WINDOW_S = 5.0
"""Bartlett window of the robust intervals, s: about one pitch period of the rig set
(2 pi sqrt(Jp / Ksp) = 4.8 s), over which the residual of an oscillation or of a dead stop
stays correlated."""
FLOOR_MARGIN = 1.5
"""A start whose cost is within this factor of the noise floor ends the multi-start."""
REFINE_ITERS = 10
"""Iterations of stage 2 (it starts next to the optimum)."""
COARSE_TIMESTEP = 0.004
"""Physics step of stage 1 (every start), s: 4x cheaper; stage 2 refines the best at the real step."""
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


class RigProblem:
    """The least-squares problem of a rig fit, in mujoco.sysid's terms.

    Args:
        measurements: the experiments.
        base: the base set; parameter ``names`` are multipliers of its values.
        timestep: physics step, s.
        n_threads: rollout threads.

    Attributes:
        sequences: the ``ModelSequences`` of all experiments.
        residual_fn: ``build_residual_fn(...)``: ``(x, ParameterDict) -> (residuals, preds, records)``.
    """

    def __init__(self, measurements: Sequence[Measurement], base: PlantParams, names: Sequence[str], *,
                 timestep: float = 0.001, n_threads: int = 2) -> None:
        from mujoco import sysid

        from twin.analysis.replay_measured import initial_state, step_controls

        self.base, self.names, self.timestep = base, list(names), timestep
        self.evaluations = 0  # rollouts (one per Jacobian column)
        model0 = build_model(base, rotor="rig", timestep=timestep, scene=False)
        self.experiments = _experiments(measurements, model0)
        controls, sensordata, inits = [], [], []
        for e in self.experiments:
            ctrl, _ = step_controls(model0, e.measurement)
            ctrl = np.vstack([ctrl, ctrl[-1:]])  # sysid rolls out one step fewer than control rows
            controls.append(sysid.TimeSeries(np.arange(len(ctrl)) * timestep, ctrl))
            sensordata.append(sysid.TimeSeries.from_names(e.measurement.t, e.target, model0))
            inits.append(initial_state(model0, e.measurement))
        with rotor_physics.set_aside():  # ModelSequences compiles the spec
            self.sequences = sysid.ModelSequences(
                "aero2_rig", build_spec(base, rotor="rig", timestep=timestep, scene=False),
                [e.measurement.name for e in self.experiments], inits, controls, sensordata)
        rotor_physics.install()
        by_data = {id(ts.data): e for ts, e in zip(sensordata, self.experiments)}

        def modify_residual(params, pred, meas, model, return_pred_all, state=None, **_):
            e = by_data[id(meas.data)]
            steps = np.rint(meas.times / model.opt.timestep).astype(np.int64)
            predicted = pred.data[steps]  # row n: the sensors of the state at n dt
            res = np.where(np.isnan(e.target), 0.0, (e.target - predicted) / e.scale)
            return res.ravel(), sysid.TimeSeries(meas.times, predicted, meas.signal_mapping), meas

        self.residual_fn = sysid.build_residual_fn(models_sequences=[self.sequences], build_model=self.build,
                                                   modify_residual=modify_residual, resample_true=False,
                                                   n_threads=n_threads)

    def noise_floor(self) -> float:
        """The cost a perfect model would leave: each channel's white-noise variance,
        var(diff(y)) / 2 (the signal is smooth at the sample rate, the noise is not),
        over its scale. A start at or below :data:`FLOOR_MARGIN` x this has nothing left to
        fit but noise."""
        total = 0.0
        for e in self.experiments:
            for c in range(e.target.shape[1]):
                y = e.target[:, c]
                if not np.isnan(y[0]):
                    total += 0.5 * float(np.var(np.diff(y))) * len(y) / e.scale[c] ** 2
        return total

    def params_of(self, x: np.ndarray) -> PlantParams:
        """The set with multipliers ``x`` applied to :attr:`names`."""
        return self.base.replace(**{n: getattr(self.base, n) * float(v) for n, v in zip(self.names, x)})

    def build(self, pd, _spec=None) -> mujoco.MjModel:
        """sysid's ``build_model``: the twin's model of the multipliers in ``pd``."""
        return build_model(self.params_of(np.array([pd[n].value[0] for n in self.names])), rotor="rig",
                           timestep=self.timestep, scene=False)

    def parameter_dict(self, x0: np.ndarray):
        """A ParameterDict of multipliers (nominal 1, :data:`MULTIPLIER_BOUNDS`) valued ``x0``."""
        from mujoco import sysid

        pd = sysid.ParameterDict()
        for n, v in zip(self.names, x0):
            pd.add(sysid.Parameter(n, nominal=1.0, min_value=MULTIPLIER_BOUNDS[0], max_value=MULTIPLIER_BOUNDS[1]))
            pd[n].value[:] = v
        return pd

    def optimize(self, x0: np.ndarray, max_iters: int):
        """``sysid.optimize`` (MuJoCo's least squares) from multipliers ``x0``:
        ``(x, OptimizeResult, cost)``."""
        from mujoco import sysid

        trace = io.StringIO()  # the backend's per-iteration lines (kept out of the terminal)
        opt_pd, opt_res = sysid.optimize(self.parameter_dict(x0), self._counted, optimizer="mujoco",
                                         verbose=False, max_iters=max_iters, xtol=XTOL, output=trace)
        x = opt_pd.as_vector()
        return x, opt_res, self.cost(x)[0]

    def _counted(self, x, params, **kw):
        self.evaluations += 1 if np.ndim(x) == 1 else np.shape(x)[1]
        return self.residual_fn(x, params, **kw)

    def intervals(self, residuals: list[np.ndarray], jac: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """95 % half-widths of the multipliers: ``(robust, sysid)``.

        ``sysid``: ``sysid.calculate_intervals`` on the measured entries only (the masked
        channels are no data); it assumes residuals independent from sample to sample.
        ``robust``: the same least-squares covariance H^-1 S H^-1 (H = J^T J) with S the
        long-run covariance of the score g_t = J_t^T r_t summed over a Bartlett window of
        :data:`HAC_WINDOW_S` (Newey & West 1987): encoder quantization and the friction dead
        stops make the residual correlated over long stretches (a stopped arm shows one
        quantization offset for seconds), which the independent-sample interval ignores.
        Both use Student's t at 1 - alpha/2 with N - p degrees of freedom.
        """
        from mujoco import sysid
        from scipy.special import stdtrit

        mask = np.concatenate([~np.isnan(e.target).ravel() for e in self.experiments])
        r_all = np.concatenate(residuals)
        _, white = sysid.calculate_intervals([r_all[mask]], jac[mask])
        p = jac.shape[1]
        S = np.zeros((p, p))
        row = 0
        for e in self.experiments:
            n, k = e.target.shape
            r = np.where(np.isnan(e.target), 0.0, r_all[row:row + n * k].reshape(n, k))
            g = np.einsum("nkp,nk->np", jac[row:row + n * k].reshape(n, k, p), r)  # score per sample
            row += n * k
            lags = max(1, int(round(HAC_WINDOW_S / max(float(np.median(np.diff(e.measurement.t))), 1e-9))))
            S += g.T @ g
            for lag in range(1, min(lags, n)):
                gamma = g[lag:].T @ g[:-lag]
                S += (1.0 - lag / lags) * (gamma + gamma.T)
        Jm = jac[mask]
        H_inv = np.linalg.pinv(Jm.T @ Jm)
        dof = max(1, int(mask.sum()) - p)
        robust = np.sqrt(np.maximum(np.diag(H_inv @ S @ H_inv), 0.0)) * stdtrit(dof, 0.975)
        return robust, np.asarray(white)

    def cost(self, x: np.ndarray) -> tuple[float, list[np.ndarray]]:
        """Sum of squared scaled residuals at multipliers ``x``, and the residuals."""
        x = np.asarray(x, float)
        res = self.residual_fn(x, self.parameter_dict(x))[0]
        return float(sum(float(r @ r) for r in res)), res


def identify(measurements: Sequence[Measurement], out_dir: str | Path, *, base: str = "quanser_aero_rig",
             fit: Sequence[str] | None = None, fix: Sequence[str] | None = None, starts: int | None = None,
             timestep: float = 0.001, coarse_timestep: float = COARSE_TIMESTEP, report: bool = True,
             seed: int = 0, max_iters: int = MAX_ITERS,
             n_threads: int = 2, echo: Callable[[str], None] = lambda _: None,
             name: str | None = None) -> IdentifyResult:
    """Fit the rig parameters to ``measurements`` and write the outputs to ``out_dir``.

    Args:
        measurements: the experiments (twin/io/measured.py).
        out_dir: params.yaml, identify.json, overlay_<experiment>.png, report/report.html.
        base: parameter set or file to start from (and to take the fixed parameters from).
        fit: the free parameters (default :data:`DEFAULT_FIT`); ``fix`` removes names from it.
        starts: multi-start count (default 3; the starts stop once one reaches the noise floor).
        timestep: physics step of the twin, s.
        coarse_timestep: physics step of the multi-start stage, s (not above ``timestep``:
            no staging).
        report: write the sysid HTML report.
        seed: seeds the random starts.
        max_iters: Gauss-Newton iterations per start.
        n_threads: rollout threads (``mujoco.rollout``).
        echo: progress lines.
        name: the fitted set's name in params.yaml (default ``identified_<out_dir's name>``; the
            CLI names it after ``--out``, as it writes into a staging folder).

    Raises:
        ScenarioError: an unknown or unusable parameter name, or a bad base set.
    """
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

    t0 = time.perf_counter()
    problem = RigProblem(measurements, base_params, names, timestep=timestep, n_threads=n_threads)
    coarse = RigProblem(measurements, base_params, names, timestep=coarse_timestep, n_threads=n_threads) \
        if coarse_timestep > timestep else problem
    rng = np.random.default_rng(seed)
    x_starts = [np.ones(len(names))] + [np.exp(rng.uniform(math.log(0.5), math.log(2.0), len(names)))
                                        for _ in range(starts - 1)]
    best = None
    floor = coarse.noise_floor()
    for k, x0 in enumerate(x_starts):  # stage 1: the starts on the coarse problem, until one reaches the floor
        if best is not None and best[1] <= FLOOR_MARGIN * floor:
            echo(f"  start {k}/{len(x_starts)} reached the noise floor ({floor:.4g}): no more starts")
            break
        x, res, c = coarse.optimize(x0, max_iters)
        starts_run = k + 1
        echo(f"  start {k + 1}/{len(x_starts)} (dt {coarse.timestep * 1e3:g} ms): cost {c:.4g}, "
             f"{coarse.evaluations} rollouts so far, {time.perf_counter() - t0:.1f} s")
        if best is None or c < best[1]:
            best = (x, c, res)
    x_best, opt_res = best[0], best[2]
    if coarse is not problem:  # stage 2: the best start refined at the physics step
        x_best, opt_res, c = problem.optimize(best[0], REFINE_ITERS)
        echo(f"  refined (dt {problem.timestep * 1e3:g} ms): cost {c:.4g}, {problem.evaluations} rollouts, "
             f"{time.perf_counter() - t0:.1f} s")
    wall = time.perf_counter() - t0
    c_best, res_best = problem.cost(x_best)
    opt_pd = problem.parameter_dict(x_best)
    half, half_white = problem.intervals(res_best, opt_res.jac)
    initial_pd = problem.parameter_dict(np.ones(len(names)))
    cost_before = problem.cost(np.ones(len(names)))
    evaluations = problem.evaluations + (coarse.evaluations if coarse is not problem else 0)
    sequences, residual_fn, build, experiments = problem.sequences, problem.residual_fn, problem.build, \
        problem.experiments
    fitted = problem.params_of(x_best)
    lo, hi = MULTIPLIER_BOUNDS

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    parameters = {}
    for n, x, h, hw in zip(names, x_best, half, half_white):
        b = getattr(base_params, n)
        parameters[n] = {"initial": b, "fitted": b * float(x), "multiplier": float(x),
                         "interval_95": [b * float(x - h), b * float(x + h)],
                         "interval_95_percent": 100.0 * float(h / x) if x else None,
                         "interval_95_independent_samples": [b * float(x - hw), b * float(x + hw)]}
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
               "cost_before": cost_before[0], "cost_after": c_best, "starts": starts_run, "noise_floor": floor,
               "evaluations": evaluations, "wall_s": wall, "timestep_s": timestep,
               "sysid": {"optimizer": "mujoco", "max_iters": max_iters, "coarse_timestep_s": coarse.timestep,
                         "multiplier_bounds": list(MULTIPLIER_BOUNDS)}}
    source = f"aero2-twin identify on {', '.join(m.source for m in measurements)} from {base}"
    write_atomic(out / "params.yaml", params_to_yaml(fitted, rotor="rig", name=name or f"identified_{out.name}",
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
