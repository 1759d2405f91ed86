"""Replay of a measured experiment on the twin: open-loop and windowed prediction, fit figures, files.

The recorded voltages are held between samples (zero-order hold) and played into the
model at its physics step (twin/analysis/segments.py). The open-loop replay starts from the
measured initial state (angles, and rates and rotor speeds where measured; rest otherwise)
and runs the whole record; ``window_s`` adds a k-step prediction: windows of that length,
each started from the measured state at its first sample, with unmeasured rotor speeds
estimated from the voltages played before it. A closed-loop record (yaw integrates every
error) is judged by the windowed figures. Volts beyond the amplifier's +-v_max (24 V) are
clipped, as the amplifier does, and the summary counts the clipped samples.

Fit numbers per measured channel (``replay.json``):

* ``rmse``: root mean square of measured - predicted (rad, rad/s);
* ``fit_percent``: NRMSE fit as MATLAB's ``compare``,
  100 (1 - ||y - y_hat|| / ||y - mean(y)||) (100 = perfect, can be negative; null for a
  channel that does not move);
* ``range``: max - min of the measured channel.

``windowed: {window_s, n_windows, rmse_rad: {pitch, yaw}}`` holds the windowed figures, and
``closed_loop: {scenario, reference_source, rmse_rad: {pitch, yaw}, rmse_volts: {front, back}}``
those of a closed-loop replay (the scenario's controller on the twin against the recorded
reference, twin/analysis/replay_closed_loop.py), drawn in replay.png beside the others.

``aero2-twin replay DATA --params SET_OR_FILE --out DIR`` writes ``replay.json``,
``replay.png`` and ``log.mcap``: the twin's run as an ``aero2-twin run`` log (its embedded
scenario is the replay itself: an ``open_loop`` program of the recorded samples; messages near
100 Hz like a run's log), with the measurement on its own topic ``/aero2/measured`` so that ``view`` draws it as a ghost and
``plot``/``render`` read the log as any other.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from twin.analysis.segments import SENSOR_OF, channels_of, predict, segments, step_controls
from twin.core.errors import ScenarioError
from twin.core.files import write_atomic
from twin.io.measured import CHANNELS, Measurement
from twin.io.json_safe import dumps
from twin.plant.model import build_model
from twin.plant.params import PARAMETER_SETS, PlantParams, resolve_params

__all__ = ["Prediction", "simulate", "fit_stats", "replay", "ReplayResult", "SENSOR_OF", "step_controls",
           "replay_scenario", "log_every", "windowed_figures", "clipped_samples", "check_size", "MAX_STEPS"]

MAX_STEPS = 20_000_000
"""Most physics steps one replay or identification may roll out (the record over the step,
summed over experiments): about 20 s of compute at 1 us a step, 1 GB of outputs."""


@dataclass(frozen=True)
class Prediction:
    """The twin's channels at the measurement's sample times (SI units)."""

    t: np.ndarray
    channels: dict[str, np.ndarray]
    steps: np.ndarray  # physics step index of each sample
    n_segments: int = 1  # 1: open loop; more: the windows of a k-step prediction


def check_size(measurements, timestep: float, *, per_step_bytes: int = 0, evaluations: int = 1) -> int:
    """The physics steps of ``measurements`` at ``timestep``; ``ScenarioError`` above :data:`MAX_STEPS`
    (checked before anything is built or written)."""
    if not (math.isfinite(timestep) and timestep > 0):
        raise ScenarioError("--timestep", "", f"expected a positive step, got {timestep!r}")
    steps = sum(m.duration / timestep for m in measurements)
    if steps > MAX_STEPS:
        raise ScenarioError("--timestep", "", f"{sum(m.duration for m in measurements):.4g} s of data at a "
                                              f"{timestep:g} s step is {steps:.3g} physics steps; expected at "
                                              f"most {MAX_STEPS:.0e} (a larger --timestep)")
    return int(steps)


def clipped_samples(m: Measurement, v_max: float) -> dict[str, int]:
    """Motor -> samples beyond +-``v_max`` (the amplifier clips them); empty when none."""
    out = {}
    for key, v in (("front_V", m.front_V), ("back_V", m.back_V)):
        n = int(np.count_nonzero(np.abs(v) > v_max))
        if n:
            out[key] = n
    return out


def simulate(m: Measurement, params: PlantParams, rotor: str, *, timestep: float = 0.001,
             stiffness: str = "gravity", model: mujoco.MjModel | None = None,
             window_s: float | None = None) -> Prediction:
    """Play ``m``'s voltages into the twin (see the module docstring); every channel the
    model has a sensor for is predicted, measured or not. ``window_s``: k-step windows.

    Raises:
        twin.analysis.segments.Diverged: the state became non-finite.
    """
    model = model or build_model(params, rotor=rotor, stiffness_mode=stiffness, timestep=timestep, scene=False)
    segs = segments(m, model.opt.timestep, window_s)
    preds = predict([model] * len(segs), [params] * len(segs), segs, windowed=window_s is not None)
    _, steps = step_controls(model, m)
    return Prediction(m.t, channels_of(segs, preds, len(m.t)), steps, len(segs))


def windowed_figures(m: Measurement, pred: Prediction, window_s: float) -> dict:
    """``{window_s, n_windows, rmse_rad: {pitch, yaw}, rmse_rad_s: {...}}`` of a windowed prediction."""
    rmse = {ch: fit_stats(m.channels[ch], pred.channels[ch])["rmse"] for ch in CHANNELS
            if ch in m.channels and ch in pred.channels}
    return {"window_s": window_s, "n_windows": pred.n_segments,
            "rmse_rad": {a: rmse[a] for a in ("pitch", "yaw") if a in rmse},
            "rmse_rad_s": {c: v for c, v in rmse.items() if c not in ("pitch", "yaw")}}


def fit_stats(measured: np.ndarray, predicted: np.ndarray) -> dict[str, float]:
    """``rmse``, ``fit_percent`` (MATLAB compare's NRMSE fit) and ``range`` of one channel."""
    err = measured - predicted
    spread = float(np.linalg.norm(measured - measured.mean()))
    return {"rmse": float(np.sqrt(np.mean(err * err))),
            "fit_percent": 100.0 * (1.0 - float(np.linalg.norm(err)) / spread) if spread > 0 else None,
            "range": float(measured.max() - measured.min())}


@dataclass
class ReplayResult:
    """What a replay found and wrote."""

    summary: dict
    prediction: Prediction
    out_dir: Path


def _held_changes(t: np.ndarray, v: np.ndarray) -> tuple[list[float], list[float]]:
    """The samples where the held value changes (the same zero-order-hold signal, shorter)."""
    keep = np.ones(len(v), bool)
    keep[1:] = v[1:] != v[:-1]
    return [float(x) for x in t[keep]], [float(x) for x in v[keep]]


def log_every(rate_hz: float) -> int:
    """Samples per log message: the log near 100 Hz, as ``aero2-twin run`` writes it."""
    return max(1, round(rate_hz / 100.0))


def replay_scenario(m: Measurement, params_arg: str, rotor: str, timestep: float, v_max: float = 24.0) -> dict:
    """The scenario (a YAML mapping) whose run is this replay: an ``open_loop`` program of
    the recorded samples (clipped to the amplifier's +-v_max) from the measured initial state,
    sensors without quantization."""
    dt_sample = float(np.median(np.diff(m.t)))
    spt = max(1, int(round(dt_sample / timestep)))
    rate = 1.0 / (spt * timestep)
    uniform = np.allclose(np.diff(m.t), spt * timestep, rtol=0, atol=1e-9 + 1e-6 * timestep)
    if not uniform:
        rate = 1.0 / timestep  # irregular sampling: the program still switches at the samples
    limit = min(v_max, 24.0)
    front_t, front_v = _held_changes(m.t, np.clip(m.front_V, -limit, limit))
    back_t, back_v = _held_changes(m.t, np.clip(m.back_V, -limit, limit))
    r2d = 180.0 / math.pi
    return {
        "name": f"replay_{''.join(c if c.isalnum() or c in '_.-' else '_' for c in m.name) or 'data'}",
        "description": f"open-loop replay of {m.source}",
        "duration": float(m.t[-1]) + 1.0 / rate,
        "physics": {"timestep": timestep},
        "plant": {"params": params_arg if params_arg in PARAMETER_SETS else str(Path(params_arg).resolve()),
                  "rotor": rotor,
                  "sensors": {"pitch_counts_per_rev": 0, "yaw_counts_per_rev": 0},
                  "initial": {"pitch_deg": m.initial("pitch") * r2d, "yaw_deg": m.initial("yaw") * r2d,
                              "pitch_rate_deg_s": m.initial("pitch_rate") * r2d,
                              "yaw_rate_deg_s": m.initial("yaw_rate") * r2d}},
        "controller": {"type": "open_loop", "rate": rate, "limit_V": limit,
                       "front": [{"type": "samples", "times": front_t, "values_V": front_v}],
                       "back": [{"type": "samples", "times": back_t, "values_V": back_v}]},
        "log": {"rate": rate / log_every(rate)},
        "metrics": {"settle_window": 0.0},
    }


def _recording(model: mujoco.MjModel, m: Measurement, pred: Prediction):
    """The replay's log rows (the run's columns at the sample times) plus ``measured.*``."""
    from twin.sim.recording import PLANT_COLUMNS, Recording
    from twin.plant.rotor import SPEED_COLUMNS

    n = len(m.t)
    cols: dict[str, np.ndarray] = {c: np.zeros(n) for c in PLANT_COLUMNS}
    cols["t"] = m.t
    for axis in ("pitch", "yaw"):
        cols[f"state.{axis}"] = pred.channels[axis]
        cols[f"state.{axis}_rate"] = pred.channels[f"{axis}_rate"]
        cols[f"meas.{axis}"] = pred.channels[axis]
    for key, v in (("front", m.front_V), ("back", m.back_V)):
        cols[f"u_cmd.{key}"] = v
        cols[f"u_applied.{key}"] = v
        cols[f"act.{key}"] = v
    names = list(PLANT_COLUMNS)
    if "front_speed" in pred.channels:
        for col, ch in zip(SPEED_COLUMNS, ("front_speed", "back_speed")):
            cols[col] = pred.channels[ch]
            names.append(col)
    for ch in CHANNELS:
        if ch in m.channels:
            cols[f"measured.{ch}"] = m.channels[ch]
            names.append(f"measured.{ch}")
    return Recording.from_arrays(names, np.column_stack([cols[c] for c in names]))


def _figure(m: Measurement, pred: Prediction, path: Path, label: str, windowed: Prediction | None = None,
            closed=None) -> None:
    import matplotlib
    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    shown = [c for c in CHANNELS if c in m.channels and c in pred.channels]
    fig, axes = plt.subplots(len(shown) + 1, 1, figsize=(8.0, 1.9 * (len(shown) + 1)), sharex=True,
                             layout="constrained")
    for ax, ch in zip(axes, shown):
        unit = "rad" if ch in ("pitch", "yaw") else "rad/s"
        ax.plot(m.t, m.channels[ch], color="k", lw=1.0, label="measured")
        ax.plot(pred.t, pred.channels[ch], "--", color="C3", lw=1.2, label=f"twin ({label})")
        if windowed is not None:
            ax.plot(windowed.t, windowed.channels[ch], "-", color="C2", lw=0.9,
                    label=f"{windowed.n_segments} windows from the measured state")
        if closed is not None and ch in closed.channels:
            ax.plot(closed.t, closed.channels[ch], "-", color="C4", lw=0.9, label="twin in closed loop")
        ax.set_ylabel(f"{ch} ({unit})")
        ax.legend(loc="best", fontsize=7)
    ax = axes[-1]
    ax.plot(m.t, m.front_V, color="C0", lw=1.0, label="front")
    ax.plot(m.t, m.back_V, color="C1", lw=1.0, label="back")
    if closed is not None:
        ax.plot(closed.t, closed.channels["front_V"], ":", color="C0", lw=1.0, label="front, twin in closed loop")
        ax.plot(closed.t, closed.channels["back_V"], ":", color="C1", lw=1.0, label="back, twin in closed loop")
    ax.set_ylabel("voltage (V)")
    ax.set_xlabel("time (s)")
    ax.legend(loc="best", fontsize=7)
    fig.suptitle(f"{m.name}: measured vs twin (open-loop replay" + (", k-step windows" if windowed else "")
                 + (", closed loop" if closed is not None else "") + ")",
                 fontsize=10)
    fig.savefig(path.with_name(path.name + ".partial.png"), dpi=110)
    plt.close(fig)
    path.with_name(path.name + ".partial.png").replace(path)


def replay(m: Measurement, params_arg: str, out_dir: str | Path, *, timestep: float = 0.001,
           figure: bool = True, log: bool = True, window_s: float | None = None,
           closed_loop=None) -> ReplayResult:
    """Replay ``m`` on the parameter set or file ``params_arg``; write the outputs to ``out_dir``.

    Args:
        window_s: also a k-step prediction in windows of this length, s (``windowed`` in
            replay.json).
        closed_loop: a finished closed-loop replay
            (:class:`twin.analysis.replay_closed_loop.ClosedLoopRun`): its figures go in
            replay.json (``closed_loop``) and its response in replay.png.

    Raises:
        ScenarioError: a parameter set or file that cannot be used, or a replay too large.
        twin.analysis.segments.Diverged: the twin's state became non-finite (nothing written).
    """
    from twin.config.scenario import parse_scenario, scenario_to_yaml
    from twin.io.log import write_log

    check_size([m], timestep)
    if window_s is not None and not (math.isfinite(window_s) and window_s > 2 * timestep):
        raise ScenarioError("--window", "", f"expected a window longer than two physics steps, got {window_s!r}")
    try:
        params, rotor = resolve_params(params_arg)
    except ValueError as err:
        raise ScenarioError("--params", "", str(err)) from None
    model = build_model(params, rotor=rotor, timestep=timestep, scene=False)
    t0 = time.perf_counter()
    pred = simulate(m, params, rotor, timestep=timestep, model=model)
    sim_s = time.perf_counter() - t0
    windowed = simulate(m, params, rotor, timestep=timestep, model=model, window_s=window_s) \
        if window_s is not None else None
    axes = {ch: fit_stats(m.channels[ch], pred.channels[ch]) for ch in CHANNELS if ch in m.channels
            and ch in pred.channels}
    summary = {
        "data": m.source, "params": params_arg, "rotor": rotor, "duration_s": m.duration,
        "samples": int(len(m.t)), "timestep_s": timestep,
        "rmse_rad": {a: axes[a]["rmse"] for a in ("pitch", "yaw") if a in axes},
        "fit_percent": {a: s["fit_percent"] for a, s in axes.items()},
        "range_rad": {a: axes[a]["range"] for a in ("pitch", "yaw") if a in axes},
        "rmse_rad_s": {a: s["rmse"] for a, s in axes.items() if a not in ("pitch", "yaw")},
        "not_predicted": [ch for ch in m.channels if ch not in pred.channels],
        "clipped_samples": clipped_samples(m, params.v_max), "v_max": params.v_max,
        "simulate_s": sim_s,
    }
    if windowed is not None:
        summary["windowed"] = windowed_figures(m, windowed, window_s)
    if closed_loop is not None:
        summary["closed_loop"] = closed_loop.summary
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if log:
        scenario = parse_scenario(replay_scenario(m, params_arg, rotor, timestep, params.v_max),
                                  f"replay of {m.source}")
        write_log(out / "log.mcap", _recording(model, m, pred), every=scenario.ticks_per_log,
                  scenario_yaml=scenario_to_yaml(scenario))
    if figure:
        _figure(m, pred, out / "replay.png", Path(params_arg).stem, windowed, closed_loop)
    write_atomic(out / "replay.json", dumps(summary))
    return ReplayResult(summary, pred, out)
