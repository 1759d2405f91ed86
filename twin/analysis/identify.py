"""``aero2-twin identify``: fit the rig parameters to measured experiments, and say what the data cannot pin.

The problem (twin/analysis/fit_problem.py) is least squares over z = ln(multiplier of the
base set's value), with a Gaussian prior on each z (the base set's stated uncertainty,
:data:`twin.plant.params.RIG_PRIOR_SIGMA`) and configurable bounds (default
:data:`MULTIPLIER_BOUNDS`). Its residuals are k-step predictions: each record is cut into
windows of ``window_s`` (default :data:`DEFAULT_WINDOW_S`), each started from the measured
state at its first sample with the unmeasured rotor speeds estimated from the voltage
history (multiple shooting: a lightly damped or integrating axis cannot trap the fit by
drifting over a long record). Steady-state tables (volts -> rotor speed, thrust, static
pitch; twin/io/steady.py) add their own residuals.

Steps:

1. **Fit set.** Unless ``fit`` names it, the fit set is chosen from the data
   (:func:`candidates`): an axis's friction and damping only when it is measured, the
   reverse coefficients only when negative volts are played, the back rotor's ratios only
   with its volts and the axis they act on measured, the motor constants only with
   measured rotor speeds or a steady table, the current limit only above I_max Rm volts.
   Each parameter left out is listed with the reason.
2. **Multi-start** (scipy's trust-region least squares, a forward-difference Jacobian
   batched in one rollout call) on a coarser physics step (:data:`COARSE_TIMESTEP`), from
   the base set and from starts drawn from the prior, until one reaches the noise floor.
   A start that fails or diverges is recorded with its reason, not fatal.
3. **Identifiability** at the best start (twin/analysis/identifiability.py): information
   from the residual actually left and its correlation; a parameter whose posterior sd is
   not below half its prior sd is **not identified** (confounded with another, or barely
   seen), goes back to its prior value and leaves the fit.
4. **Refine** the identified parameters at the real physics step; intervals, correlations,
   the cost over the noise floor and the residuals' whiteness at the result.
5. **Validate** on held-out experiments (``validate``): open-loop and windowed RMS.

Outputs (``out_dir``): ``params.yaml`` (the fitted set, loadable by ``--params`` and
``plant.params``), ``identify.json`` (valid JSON: null, never NaN), ``report.md``, and per
experiment ``experiment_<name>.png`` (inputs, measured and predicted channels, residuals,
the predicted but unmeasured channels).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from twin.analysis.fit_problem import RigFit
from twin.analysis.identifiability import MISMATCH_RATIO, assess
from twin.analysis.segments import Diverged
from twin.core.errors import NonFiniteStateError, ScenarioError
from twin.core.files import write_atomic
from twin.io.json_safe import dumps
from twin.io.measured import Measurement
from twin.io.steady import SteadyTable
from twin.plant.params import RIG_PRIOR_SIGMA, PlantParams, params_to_yaml, resolve_params

__all__ = ["FITTABLE", "MULTIPLIER_BOUNDS", "DEFAULT_WINDOW_S", "COARSE_TIMESTEP", "MAX_STARTS", "candidates",
           "identify", "IdentifyResult", "AllStartsFailed", "parse_bounds"]

FITTABLE = ("Jp", "Jy", "Dp", "Dy", "Ksp", "Cp", "Cy", "Jr", "Km", "Rm", "I_max", "Dr", "Cr", "w_stribeck",
            "kT_fwd", "kT_rev", "kQ_fwd", "kQ_rev", "back_kT_ratio", "back_kQ_ratio")
"""Parameters a rig fit may free (each as a multiplier of the base value, which must be > 0)."""
MULTIPLIER_BOUNDS = (0.2, 5.0)
"""Default bounds of every multiplier (``bounds`` / ``--bounds NAME=LO:HI`` change them)."""
DEFAULT_PRIOR_SD = 0.5
"""Prior sd of z for a parameter the base set states no uncertainty for."""
DEFAULT_WINDOW_S = 5.0
"""Length of the multiple-shooting windows, s (about one pitch period of the rig set)."""
DEFAULT_STARTS = 3
MAX_STARTS = 50
COARSE_TIMESTEP = 0.002
"""Physics step of the multi-start stage, s (2x cheaper; the refinement runs at the real step)."""
START_EVALS = 15
"""Residual evaluations (most with a Jacobian) per start."""
REFINE_EVALS = 4
"""Evaluations of the refinement at the real step (it starts next to the optimum)."""
FTOL = 1e-3
"""A start stops when an accepted step lowers the cost by less than this fraction."""
FLOOR_MARGIN = 1.5
"""A start whose data cost is within this factor of the noise floor ends the multi-start."""
_DEAD_ZONE_V = 2.0


class AllStartsFailed(NonFiniteStateError):
    """Every start of the fit failed (diverged or raised); the message names the first."""

    def __init__(self, first: str) -> None:
        super().__init__(f"identify: every start failed; the first: {first}")


def _volts(measurements: Sequence[Measurement]) -> tuple[np.ndarray, np.ndarray]:
    front = np.concatenate([m.front_V for m in measurements]) if measurements else np.zeros(0)
    back = np.concatenate([m.back_V for m in measurements]) if measurements else np.zeros(0)
    return front, back


def candidates(measurements: Sequence[Measurement], tables: Sequence[SteadyTable],
               base: PlantParams) -> tuple[list[str], dict[str, str]]:
    """The fit set the data call for, and why each other parameter of :data:`FITTABLE` is left out."""
    has = lambda ch: any(ch in m.channels for m in measurements)  # noqa: E731
    both = lambda ch, volts: any(ch in m.channels and np.any(volts(m)) for m in measurements)  # noqa: E731
    front, back = _volts(measurements)
    table_rows = [(v, r, q) for t in tables for v, r in zip(t.volts, t.rotor) for q in t.values]
    speeds = has("front_speed") or has("back_speed") or any(q == "speed_rad_s" for _, _, q in table_rows)
    why: dict[str, str] = {}
    pitch, yaw = has("pitch"), has("yaw")
    fwd_front = lambda m: m.front_V > _DEAD_ZONE_V  # noqa: E731
    rev_front = lambda m: m.front_V < -_DEAD_ZONE_V  # noqa: E731
    fwd_back = lambda m: np.abs(m.back_V) > _DEAD_ZONE_V  # noqa: E731
    rev_any = lambda m: (m.front_V < -_DEAD_ZONE_V) | (m.back_V < -_DEAD_ZONE_V)  # noqa: E731
    rules = {
        "Jp": "only ratios to the inertias are identifiable from angle data (Jp stays as the base set)",
        "Jy": "only ratios to the inertias are identifiable from angle data (Jy stays as the base set)",
        "Ksp": None if pitch else "no experiment measures pitch",
        "Dp": None if pitch else "no experiment measures pitch",
        "Cp": None if pitch else "no experiment measures pitch",
        "Dy": None if yaw else "no experiment measures yaw",
        "Cy": None if yaw else "no experiment measures yaw",
        "kT_fwd": None if both("pitch", fwd_front) or any(q in ("thrust_N", "pitch_rad") for *_, q in table_rows)
        else "no experiment plays positive front volts with pitch measured",
        "kQ_fwd": None if both("yaw", fwd_front) or both("pitch", fwd_front) or speeds
        else "the front drag needs front volts with yaw, pitch or the rotor speed measured",
        "kT_rev": None if both("pitch", rev_front) else "no experiment plays negative front volts with pitch measured",
        "kQ_rev": None if both("yaw", rev_any) or both("pitch", lambda m: m.back_V < -_DEAD_ZONE_V)
        else "no experiment plays negative volts with the axis their drag turns measured",
        "back_kT_ratio": None if both("yaw", fwd_back) else "no experiment plays back volts with yaw measured",
        "back_kQ_ratio": None if both("pitch", fwd_back) else "no experiment plays back volts with pitch measured",
        "Jr": None if (pitch or yaw) and (np.any(np.abs(front) > _DEAD_ZONE_V) or np.any(np.abs(back) > _DEAD_ZONE_V))
        or speeds else "no voltage step with an angle or a rotor speed measured",
        "Km": None if speeds else "needs measured rotor speeds or a steady speed table (the vendor figure stays)",
        "Rm": None if speeds else "needs measured rotor speeds or a steady speed table (the vendor figure stays)",
        "Cr": None if speeds else "the rotor dead zone needs measured rotor speeds or a steady speed table",
        "w_stribeck": None if speeds else "the rotor dead zone needs measured rotor speeds or a steady speed table",
        "I_max": None if (np.any(np.abs(front) > base.I_max * base.Rm) or np.any(np.abs(back) > base.I_max * base.Rm))
        and base.I_max > 0 else "no experiment plays volts that reach the current limit",
        "Dr": "confounded with kQ by steady speeds; fix it or fit kQ",
    }
    names = []
    for n in FITTABLE:
        reason = rules.get(n)
        if reason is None and getattr(base, n) <= 0:
            reason = f"the base value is {getattr(base, n)!r}; a multiplier needs a positive base value"
        if reason is None:
            names.append(n)
        else:
            why[n] = reason
    return names, why


def parse_bounds(text: str | None) -> dict[str, tuple[float, float]]:
    """``--bounds Ksp=0.5:2,Cy=0.1:10`` -> ``{"Ksp": (0.5, 2.0), ...}`` (multipliers; ScenarioError if bad)."""
    out: dict[str, tuple[float, float]] = {}
    for part in (text or "").split(","):
        if not part.strip():
            continue
        name, sep, rng = part.partition("=")
        lo_text, sep2, hi_text = rng.partition(":")
        name = name.strip()
        try:
            lo, hi = float(lo_text), float(hi_text)
        except ValueError:
            lo = hi = math.nan
        if not sep or not sep2 or name not in FITTABLE or not (0 < lo < 1 < hi < math.inf):
            raise ScenarioError("--bounds", part.strip(), "expected NAME=LO:HI multipliers with 0 < LO < 1 < HI and "
                                                          f"NAME one of {', '.join(FITTABLE)}")
        out[name] = (lo, hi)
    return out


@dataclass
class IdentifyResult:
    """What a fit found: the fitted set, the summary (identify.json) and the output folder."""

    params: PlantParams
    summary: dict
    out_dir: Path


def _least_squares(problem: RigFit, z0: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                   evals: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """scipy's trust-region least squares from ``z0``: ``(z, residual, Jacobian)`` at the result
    and the data cost at ``z0``."""
    from scipy.optimize import least_squares

    last: dict[str, np.ndarray] = {}

    def fun(z):
        r = problem.residual(z)
        last["z"], last["r"] = np.array(z), r
        last.setdefault("cost0", np.array(float(r[:problem.n_data] @ r[:problem.n_data])))
        return r

    def jac(z):
        r0 = last["r"] if "z" in last and np.array_equal(last["z"], z) else None
        return problem.jacobian(z, r0)

    if len(z0) == 0:
        r = problem.residual(z0)
        return z0, r, np.zeros((len(r), 0)), float(r @ r)
    result = least_squares(fun, np.clip(z0, lo + 1e-9, hi - 1e-9), jac=jac, bounds=(lo, hi), method="trf",
                           max_nfev=evals, x_scale=problem.prior_sd, xtol=1e-4, ftol=FTOL)
    return result.x, result.fun, np.asarray(result.jac), float(last["cost0"])


def _rms_rows(m: Measurement, params: dict[str, PlantParams], window_s: float | None, timestep: float) -> dict:
    from twin.analysis.replay_measured import fit_stats, simulate

    out: dict = {"name": m.name, "source": m.source, "channels": sorted(m.channels)}
    for label, p in params.items():
        for kind, w in (("open_loop", None), ("windowed", window_s)):
            if kind == "windowed" and w is None:
                continue
            try:
                pred = simulate(m, p, "rig", timestep=timestep, window_s=w)
                out[f"rmse_{kind}_{label}"] = {ch: fit_stats(m.channels[ch], pred.channels[ch])["rmse"]
                                               for ch in m.channels if ch in pred.channels}
            except Diverged as err:
                out[f"rmse_{kind}_{label}"] = {"diverged_at_s": err.time_s}
    return out


def identify(measurements: Sequence[Measurement], out_dir: str | Path, *, tables: Sequence[SteadyTable] = (),
             validate: Sequence[Measurement] = (), base: str = "quanser_aero_rig", fit: Sequence[str] | None = None,
             fix: Sequence[str] | None = None, bounds: Mapping[str, tuple[float, float]] | None = None,
             starts: int | None = None, timestep: float = 0.001, coarse_timestep: float = COARSE_TIMESTEP,
             window_s: float | None = DEFAULT_WINDOW_S, seed: int = 0, n_threads: int = 2,
             echo: Callable[[str], None] = lambda _: None, name: str | None = None,
             figures: bool = True) -> IdentifyResult:
    """Fit the rig parameters to ``measurements`` (and ``tables``) and write the outputs to ``out_dir``.

    Args:
        measurements: the training experiments (twin/io/measured.py).
        out_dir: params.yaml, identify.json, report.md, experiment_<name>.png.
        tables: steady-state tables (twin/io/steady.py).
        validate: held-out experiments, replayed with the fitted set (not fitted).
        base: parameter set or file to start from (and to take the fixed parameters from).
        fit: the free parameters (default: :func:`candidates` of the data); ``fix`` removes names.
        bounds: multiplier bounds per parameter (default :data:`MULTIPLIER_BOUNDS`).
        starts: multi-start count (default 3, at most :data:`MAX_STARTS`).
        timestep: physics step of the twin, s.
        coarse_timestep: physics step of the multi-start stage, s (not above ``timestep``: one stage).
        window_s: multiple-shooting window, s (None: whole records, open loop).
        seed: seeds the random starts.
        n_threads: rollout threads.
        echo: progress lines.
        name: the fitted set's name in params.yaml (default ``identified_<out_dir's name>``).
        figures: write the per-experiment figures.

    Raises:
        ScenarioError: an unknown or unusable parameter name, a bad base set, too large a problem.
        AllStartsFailed: every start diverged or failed.
    """
    from twin.analysis.replay_measured import check_size

    if not measurements and not tables:
        raise ScenarioError("identify", "DATA", "expected at least one experiment or steady table")
    try:
        base_params, _ = resolve_params(base)
    except ValueError as err:
        raise ScenarioError("--params", "", str(err)) from None
    starts = DEFAULT_STARTS if starts is None else starts
    if not 1 <= starts <= MAX_STARTS:
        raise ScenarioError("--starts", "", f"expected 1 to {MAX_STARTS} starts, got {starts}")
    if window_s is not None and not (math.isfinite(window_s) and window_s > 10 * timestep):
        raise ScenarioError("--window", "", f"expected a window longer than ten physics steps, got {window_s!r}")
    check_size(list(measurements) + list(validate), timestep)
    auto, excluded = candidates(measurements, tables, base_params)
    names = list(dict.fromkeys(fit)) if fit is not None else auto
    for n in list(names) + list(fix or ()):
        if n not in FITTABLE:
            raise ScenarioError("--fit/--fix", n, f"expected a rig parameter, one of {', '.join(FITTABLE)}")
    for n in names:
        if getattr(base_params, n) <= 0:
            raise ScenarioError("--fit", n, f"the base value is {getattr(base_params, n)!r}; a multiplier needs "
                                            "a positive base value (set one in the base params.yaml)")
    for n in fix or ():
        excluded[n] = "fixed by --fix"
    names = [n for n in names if n not in set(fix or ())]
    for n in names:
        excluded.pop(n, None)
    bounds = dict(bounds or {})
    prior_sd = np.array([RIG_PRIOR_SIGMA.get(n, DEFAULT_PRIOR_SD) for n in names])
    lo = np.log([bounds.get(n, MULTIPLIER_BOUNDS)[0] for n in names])
    hi = np.log([bounds.get(n, MULTIPLIER_BOUNDS)[1] for n in names])

    t0 = time.perf_counter()
    coarse = RigFit(measurements, tables, base_params, names, prior_sd, timestep=max(coarse_timestep, timestep),
                    window_s=window_s, n_threads=n_threads)
    floor = float(sum(b.noise_sd ** 2 * len(b.rows) for b in coarse.blocks))
    rng = np.random.default_rng(seed)
    z_starts = [np.zeros(len(names))] + [np.clip(rng.normal(0.0, prior_sd), lo, hi) for _ in range(starts - 1)]
    runs: list[dict] = []
    best: tuple[float, np.ndarray] | None = None
    for k, z0 in enumerate(z_starts):
        if best is not None and best[0] <= FLOOR_MARGIN * floor:
            echo(f"  start {k + 1}/{len(z_starts)}: skipped, start {runs[-1]['start']} reached the noise floor")
            break
        try:
            z, r, J, cost0 = _least_squares(coarse, z0, lo, hi, START_EVALS)
            cost = float(r[:coarse.n_data] @ r[:coarse.n_data])
            runs.append({"start": k + 1, "multipliers_start": np.exp(z0), "cost_at_start": cost0, "cost": cost,
                         "error": None})
            if best is None or cost < best[0]:
                best = (cost, z, r, J)
        except (Diverged, FloatingPointError, ValueError, np.linalg.LinAlgError) as err:
            runs.append({"start": k + 1, "multipliers_start": np.exp(z0), "cost": None,
                         "error": f"{type(err).__name__}: {err}"})
        echo(f"  start {k + 1}/{len(z_starts)} (dt {coarse.timestep * 1e3:g} ms): "
             + (f"cost {runs[-1]['cost']:.4g}" if runs[-1]["error"] is None else runs[-1]["error"])
             + f" (noise floor {floor:.4g}), {time.perf_counter() - t0:.1f} s")
    if best is None:
        raise AllStartsFailed(runs[0]["error"] if runs else "no start")
    _, z_best, r_best, J_best = best

    # identifiability at the best start; the not-identified go back to the prior and leave the fit
    first_look = assess(names, J_best[:coarse.n_data], r_best[:coarse.n_data], coarse.blocks, prior_sd)
    keep = [k for k, ok in enumerate(first_look.identified) if ok]
    kept = [names[k] for k in keep]
    refine = RigFit(measurements, tables, base_params, kept, prior_sd[keep], timestep=timestep,
                    window_s=window_s, n_threads=n_threads)
    z_kept, r, J, _ = _least_squares(refine, z_best[keep], lo[keep], hi[keep], REFINE_EVALS)
    z_fit = np.zeros(len(names))
    z_fit[keep] = z_kept
    final = assess(kept, J[:refine.n_data], r[:refine.n_data], refine.blocks, prior_sd[keep])
    evaluations = coarse.rollouts + refine.rollouts
    diverged = coarse.diverged + refine.diverged
    echo(f"  refined {len(kept)} of {len(names)} parameters at dt {timestep * 1e3:g} ms, "
         f"{time.perf_counter() - t0:.1f} s")
    fitted = coarse.params_of(z_fit)
    cost_after = final.cost
    floor = float(sum(b.noise_sd ** 2 * len(b.rows) for b in refine.blocks))
    wall = time.perf_counter() - t0

    parameters: dict[str, dict] = {}
    warnings: list[str] = []
    for k, n in enumerate(names):
        b = getattr(base_params, n)
        if n in kept and final is not None:
            j = kept.index(n)
            sd = float(final.posterior_sd[j])
            entry = {"identified": True, "reason": None, "initial": b, "fitted": b * math.exp(z_fit[k]),
                     "multiplier": math.exp(z_fit[k]),
                     "interval_95": [b * math.exp(z_fit[k] - 1.96 * sd), b * math.exp(z_fit[k] + 1.96 * sd)],
                     "posterior_sd_of_prior": sd / prior_sd[k],
                     "data_only_interval_95": ([b * math.exp(z_fit[k] - 1.96 * final.data_sd[j]),
                                                b * math.exp(z_fit[k] + 1.96 * final.data_sd[j])]
                                               if math.isfinite(final.data_sd[j]) else None)}
            if z_fit[k] <= lo[k] + 1e-3 or z_fit[k] >= hi[k] - 1e-3:
                warnings.append(f"{n}: the fit sits on its bound ({math.exp(z_fit[k]):.3g} x base): the model may "
                                "lack something (or widen --bounds)")
        else:
            sd = float(prior_sd[k])
            entry = {"identified": False, "reason": first_look.reasons[k], "initial": b, "fitted": b,
                     "multiplier": 1.0, "interval_95": [b * math.exp(-1.96 * sd), b * math.exp(1.96 * sd)],
                     "posterior_sd_of_prior": float(first_look.posterior_sd[k] / prior_sd[k]),
                     "multiplier_at_best_start": math.exp(z_best[k]), "data_only_interval_95": None}
        entry["prior_sd_log"] = float(prior_sd[k])
        entry["bounds_multiplier"] = [math.exp(lo[k]), math.exp(hi[k])]
        parameters[n] = entry
    for n, why in excluded.items():
        parameters[n] = {"identified": False, "reason": f"not free: {why}", "initial": getattr(base_params, n),
                         "fitted": getattr(base_params, n), "multiplier": 1.0, "interval_95": None}
    look = final if kept else first_look
    ratio = cost_after / floor if floor > 0 else math.inf
    explains = ratio <= MISMATCH_RATIO
    if not explains:
        warnings.append(f"the model cannot explain the data: the cost is {ratio:.3g} x the noise floor and the "
                        f"residuals are far from white (mean lag-1 autocorrelation {look.lag1_mean:.2f}); the "
                        "intervals are those of the best fit of this model, widened by its residual, not of the rig")
    for n, p in parameters.items():
        if p["identified"] is False and p["reason"] and not p["reason"].startswith("not free") and n in names:
            warnings.append(f"{n}: not identified, left at its prior value: {p['reason']}")

    exp_rows = [_rms_rows(m, {"base": base_params, "fitted": fitted}, window_s, timestep) for m in measurements]
    held = [_rms_rows(m, {"base": base_params, "fitted": fitted}, window_s, timestep) for m in validate]
    summary = {
        "base": base, "fitted": kept, "not_identified": [n for n in names if n not in kept],
        "not_free": sorted(excluded), "parameters": parameters, "experiments": exp_rows, "validation": held,
        "tables": [t.source for t in tables], "warnings": warnings,
        "cost_at_base_coarse": runs[0].get("cost_at_start"), "cost_after": cost_after, "noise_floor": floor, "cost_over_noise_floor": ratio,
        "model_explains_data": explains, "residual_lag1_autocorrelation": look.lag1_mean,
        "correlation": {"names": list(look.names), "matrix": look.correlation},
        "information_condition_number": look.condition,
        "starts": runs, "evaluations": evaluations, "diverged_evaluations": diverged, "wall_s": wall,
        "timestep_s": timestep, "coarse_timestep_s": coarse.timestep, "window_s": window_s,
        "multiplier_bounds_default": list(MULTIPLIER_BOUNDS),
    }
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sources = [m.source for m in measurements] + [t.source for t in tables]
    write_atomic(out / "params.yaml", params_to_yaml(fitted, rotor="rig", name=name or f"identified_{out.name}",
                                                      source=f"aero2-twin identify on {', '.join(sources)} from {base}"))
    from twin.analysis.identify_report import experiment_figure, write_report

    if figures:
        for m in list(measurements) + list(validate):
            experiment_figure(m, base_params, fitted, window_s, timestep, out / f"experiment_{m.name}.png",
                              held_out=any(m is v for v in validate))
    write_report(summary, out / "report.md", figures=figures)
    write_atomic(out / "identify.json", dumps(summary))
    return IdentifyResult(fitted, summary, out)
