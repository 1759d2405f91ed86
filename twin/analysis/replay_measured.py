"""Open-loop replay of a measured experiment on the twin: prediction, fit figures, files.

The recorded voltages are held between samples (zero-order hold) and played into the
model at its physics step from the measured initial state (angles, and rates and rotor
speeds where measured; rest otherwise). The prediction at a sample time t_k is the
state after round(t_k / dt) steps, read through the model's sensors
(``pitch_angle, yaw_angle, pitch_rate, yaw_rate`` and, in rig mode, the rotor speeds).
``mujoco.rollout`` steps the model (no Python in the step loop but the rig's rotor
callback).

Fit numbers per measured channel (``replay.json``):

* ``rmse``: root mean square of measured - predicted (rad, rad/s);
* ``fit_percent``: NRMSE fit as MATLAB's ``compare``,
  100 (1 - ||y - y_hat|| / ||y - mean(y)||) (100 = perfect, can be negative);
* ``range``: max - min of the measured channel.

``aero2-twin replay DATA --params SET_OR_FILE --out DIR`` writes ``replay.json``,
``replay.png`` and ``log.mcap``: the twin's run as an ``aero2-twin run`` log (its embedded
scenario is the replay itself: an ``open_loop`` program of the recorded samples; messages near
100 Hz like a run's log), with the measurement on its own topic ``/aero2/measured`` so that ``view`` draws it as a ghost and
``plot``/``render`` read the log as any other.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout

from twin.core.errors import ScenarioError
from twin.core.files import write_atomic
from twin.io.measured import CHANNELS, Measurement
from twin.plant.model import build_model
from twin.plant.params import PARAMETER_SETS, PlantParams, resolve_params
from twin.plant.rotor import SPEED_SENSORS, rotor_dofs

__all__ = ["Prediction", "simulate", "fit_stats", "replay", "ReplayResult", "SENSOR_OF", "step_controls",
           "initial_state", "replay_scenario", "log_every"]

SENSOR_OF = {"pitch": "pitch_angle", "yaw": "yaw_angle", "pitch_rate": "pitch_rate", "yaw_rate": "yaw_rate",
             "front_speed": SPEED_SENSORS["front"], "back_speed": SPEED_SENSORS["back"]}
"""Measured channel -> model sensor."""


@dataclass(frozen=True)
class Prediction:
    """The twin's channels at the measurement's sample times (SI units)."""

    t: np.ndarray
    channels: dict[str, np.ndarray]
    steps: np.ndarray  # physics step index of each sample


def step_controls(model: mujoco.MjModel, m: Measurement) -> tuple[np.ndarray, np.ndarray]:
    """The ``ctrl`` of every physics step (zero-order hold of the samples) and each sample's step.

    Returns:
        ``(ctrl (nstep, nu), steps (n_samples,))`` with step ``n`` covering [n dt, (n+1) dt).
    """
    dt = model.opt.timestep
    steps = np.rint(m.t / dt).astype(np.int64)
    nstep = int(steps[-1]) + 1
    held = np.searchsorted(steps, np.arange(nstep), side="right") - 1  # last sample at or before
    ctrl = np.zeros((nstep, model.nu))
    ctrl[:, model.actuator("front_motor").id] = m.front_V[held]
    ctrl[:, model.actuator("back_motor").id] = m.back_V[held]
    return ctrl, steps


def initial_state(model: mujoco.MjModel, m: Measurement) -> np.ndarray:
    """The full physics state at the first sample: measured angles (and rates, rotor speeds
    where measured), rest otherwise."""
    d = mujoco.MjData(model)
    d.qpos[model.joint("pitch").qposadr[0]] = m.initial("pitch")
    d.qpos[model.joint("yaw").qposadr[0]] = m.initial("yaw")
    d.qvel[model.joint("pitch").dofadr[0]] = m.initial("pitch_rate")
    d.qvel[model.joint("yaw").dofadr[0]] = m.initial("yaw_rate")
    spin = rotor_dofs(model)
    if spin:
        d.qvel[spin[0]] = m.initial("front_speed")
        d.qvel[spin[1]] = m.initial("back_speed")
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.zeros(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, d, state, spec)
    return state


def simulate(m: Measurement, params: PlantParams, rotor: str, *, timestep: float = 0.001,
             stiffness: str = "gravity", model: mujoco.MjModel | None = None) -> Prediction:
    """Play ``m``'s voltages into the twin (see the module docstring); every channel the
    model has a sensor for is predicted, measured or not."""
    model = model or build_model(params, rotor=rotor, stiffness_mode=stiffness, timestep=timestep, scene=False)
    ctrl, steps = step_controls(model, m)
    _, sensordata = rollout.rollout(model, mujoco.MjData(model), initial_state(model, m), ctrl)
    sensordata = sensordata[0]  # row n: the sensors of the state at n dt (before step n)
    out = {}
    for channel, sensor in SENSOR_OF.items():
        try:
            adr = int(model.sensor(sensor).adr[0])
        except KeyError:
            continue
        out[channel] = sensordata[steps, adr]
    return Prediction(m.t, out, steps)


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


def replay_scenario(m: Measurement, params_arg: str, rotor: str, timestep: float) -> dict:
    """The scenario (a YAML mapping) whose run is this replay: an ``open_loop`` program of
    the recorded samples from the measured initial state, sensors without quantization."""
    dt_sample = float(np.median(np.diff(m.t)))
    spt = max(1, int(round(dt_sample / timestep)))
    rate = 1.0 / (spt * timestep)
    uniform = np.allclose(np.diff(m.t), spt * timestep, rtol=0, atol=1e-9 + 1e-6 * timestep)
    if not uniform:
        rate = 1.0 / timestep  # irregular sampling: the program still switches at the samples
    front_t, front_v = _held_changes(m.t, m.front_V)
    back_t, back_v = _held_changes(m.t, m.back_V)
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
        "controller": {"type": "open_loop", "rate": rate,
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


def _figure(m: Measurement, pred: Prediction, path: Path, label: str) -> None:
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
        ax.set_ylabel(f"{ch} ({unit})")
        ax.legend(loc="best", fontsize=7)
    ax = axes[-1]
    ax.plot(m.t, m.front_V, color="C0", lw=1.0, label="front")
    ax.plot(m.t, m.back_V, color="C1", lw=1.0, label="back")
    ax.set_ylabel("voltage (V)")
    ax.set_xlabel("time (s)")
    ax.legend(loc="best", fontsize=7)
    fig.suptitle(f"{m.name}: measured vs twin (open-loop replay)", fontsize=10)
    fig.savefig(path.with_name(path.name + ".partial.png"), dpi=110)
    plt.close(fig)
    path.with_name(path.name + ".partial.png").replace(path)


def replay(m: Measurement, params_arg: str, out_dir: str | Path, *, timestep: float = 0.001,
           figure: bool = True, log: bool = True) -> ReplayResult:
    """Replay ``m`` on the parameter set or file ``params_arg``; write the outputs to ``out_dir``.

    Raises:
        ScenarioError: a parameter set or file that cannot be used.
    """
    from twin.config.scenario import parse_scenario, scenario_to_yaml
    from twin.io.log import write_log

    try:
        params, rotor = resolve_params(params_arg)
    except ValueError as err:
        raise ScenarioError("--params", "", str(err)) from None
    model = build_model(params, rotor=rotor, timestep=timestep, scene=False)
    import time

    t0 = time.perf_counter()
    pred = simulate(m, params, rotor, timestep=timestep, model=model)
    sim_s = time.perf_counter() - t0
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
        "simulate_s": sim_s,
    }
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if log:
        scenario = parse_scenario(replay_scenario(m, params_arg, rotor, timestep), f"replay of {m.source}")
        write_log(out / "log.mcap", _recording(model, m, pred), every=scenario.ticks_per_log,
                  scenario_yaml=scenario_to_yaml(scenario))
    if figure:
        _figure(m, pred, out / "replay.png", Path(params_arg).stem)
    write_atomic(out / "replay.json", json.dumps(summary, indent=2))
    return ReplayResult(summary, pred, out)
