"""Prediction segments of a measured experiment: the whole record, or k-step windows.

A :class:`Segment` is one open-loop prediction of the twin: an initial state, the held
voltages of every physics step, and the measured samples it is compared with. The whole
record is one segment started from the measured initial state (an open-loop replay);
``window_s`` cuts it into windows each started from the *measured* state at its first
sample (multiple shooting, a k-step prediction), so a lightly damped or integrating axis
(yaw) cannot drift over the whole record and closed-loop data can be used:

* angles: the measured angles, smoothed by a local quadratic over
  :data:`SMOOTH_S` (it averages out encoder steps);
* rates: the measured rates, else the slope of that local quadratic;
* rotor speeds: the measured ones, else :func:`twin.plant.rotor.speed_history` of the
  voltages played since the start of the record (the rotors start at rest), with the
  parameters being evaluated;
* an axis the record does not measure (yaw during a pitch pulse), and then the rotor speeds
  too: the open-loop prediction of the whole record at the window's start (its yaw rate
  bends pitch through the arm's inertia).

:func:`predict` rolls many segments out in one ``mujoco.rollout`` call (one model per
segment, threads shared) under a :class:`~twin.core.mj_warnings.WarningCapture` (nothing
printed, no ``MUJOCO_LOG.TXT``) and reports a divergence as :class:`Diverged` with the
record time at which it happened.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import rollout

from twin.core.errors import NonFiniteStateError
from twin.io.measured import Measurement
from twin.plant import rotor as rotor_physics
from twin.plant.params import PlantParams
from twin.core.mj_warnings import WarningCapture

__all__ = ["Segment", "segments", "predict", "channels_of", "Diverged", "SENSOR_OF", "SMOOTH_S", "step_controls",
           "smoothed_state"]

SENSOR_OF = {"pitch": "pitch_angle", "yaw": "yaw_angle", "pitch_rate": "pitch_rate", "yaw_rate": "yaw_rate",
             "front_speed": rotor_physics.SPEED_SENSORS["front"], "back_speed": rotor_physics.SPEED_SENSORS["back"]}
"""Measured channel -> model sensor."""
CHUNK_BYTES = 64 * 2**20
"""Most bytes of rollout output held at once (segments are rolled out in chunks)."""
SMOOTH_S = 0.5
"""Span of the local quadratic that smooths a window's initial angles and gives its rates, s:
long enough that encoder steps and noise barely move the rate (on the twin's own 2048-count
data the k-step cost of the true parameters is 105x the noise floor at 0.1 s, 5x at 0.3 s,
0.9x at 0.5 s), short against the 4.8 s pitch period."""


class Diverged(NonFiniteStateError):
    """The twin's state became non-finite (MuJoCo reset it) in a prediction; ``time_s`` is
    the record time, s."""

    def __init__(self, source: str, time_s: float) -> None:
        super().__init__(f"{source}: the twin diverged at t = {time_s:.4g} s (non-finite state)")
        self.source, self.time_s = source, time_s


@dataclass(frozen=True)
class Segment:
    """One open-loop prediction of an experiment.

    Attributes:
        measurement: the experiment.
        first: index of its first sample (the initial state).
        samples: indices of the samples it predicts (``first`` and those up to the next segment).
        step0: physics step of sample ``first``.
        rows: the prediction row of each of ``samples`` (row n: the state n steps after step0).
        nstep: physics steps rolled out (``rows[-1] + 1``).
    """

    measurement: Measurement
    first: int
    samples: np.ndarray
    step0: int
    rows: np.ndarray
    nstep: int

    @property
    def t0(self) -> float:
        """Record time of the initial state, s."""
        return float(self.measurement.t[self.first])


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


def segments(m: Measurement, dt: float, window_s: float | None = None) -> list[Segment]:
    """The whole record as one segment (``window_s`` None), or windows of ``window_s`` seconds
    (the last, shorter one dropped when it holds under half a window)."""
    steps = np.rint(m.t / dt).astype(np.int64)
    if window_s is None or window_s >= m.duration:
        bounds = [0, len(m.t) - 1]
    else:
        starts = np.searchsorted(m.t, np.arange(0.0, m.duration, window_s), side="left")
        bounds = sorted({int(i) for i in starts} | {0, len(m.t) - 1})
        if len(bounds) > 2 and m.t[bounds[-1]] - m.t[bounds[-2]] < 0.5 * window_s:
            bounds.pop(-2)
    bounds[-1] = len(m.t)  # the last segment takes the last sample too
    out = []
    for a, b in zip(bounds[:-1], bounds[1:]):
        samples = np.arange(a, b)
        rows = steps[samples] - steps[a]
        out.append(Segment(m, a, samples, int(steps[a]), rows, int(rows[-1]) + 1))
    return out


def smoothed_state(m: Measurement, i: int, channel: str) -> tuple[float, float]:
    """(value, rate) of angle ``channel`` at sample ``i``: a local quadratic over :data:`SMOOTH_S`."""
    x = m.channels[channel]
    t = m.t
    lo = int(np.searchsorted(t, t[i] - SMOOTH_S / 2, side="left"))
    hi = int(np.searchsorted(t, t[i] + SMOOTH_S / 2, side="right"))
    if hi - lo < 4:
        return float(x[i]), 0.0
    tt = t[lo:hi] - t[i]
    c = np.polyfit(tt, x[lo:hi], 2)
    return float(c[2]), float(c[1])


def _initial_state(model: mujoco.MjModel, seg: Segment, spins: dict[str, np.ndarray],
                   open_loop: dict[str, np.ndarray] | None, windowed: bool) -> np.ndarray:
    m, i = seg.measurement, seg.first
    d = mujoco.MjData(model)
    for axis in ("pitch", "yaw"):
        rate_ch = f"{axis}_rate"
        if axis in m.channels:
            value, rate = smoothed_state(m, i, axis) if windowed else (m.initial(axis), 0.0)
        elif windowed and open_loop is not None:  # the unmeasured axis: the open-loop prediction's
            value, rate = float(open_loop[axis][i]), float(open_loop[rate_ch][i])
        else:
            value, rate = 0.0, 0.0
        if rate_ch in m.channels:
            rate = m.channels[rate_ch][i] if windowed else m.initial(rate_ch)
        d.qpos[model.joint(axis).qposadr[0]] = value
        d.qvel[model.joint(axis).dofadr[0]] = rate
    dofs = rotor_physics.rotor_dofs(model)
    for dof, which in zip(dofs, rotor_physics.ROTORS):
        ch = f"{which}_speed"
        if ch in m.channels:
            d.qvel[dof] = m.channels[ch][i] if windowed else m.initial(ch)
        elif windowed and open_loop is not None:
            d.qvel[dof] = float(open_loop[ch][i])
        else:
            d.qvel[dof] = spins[which][seg.step0] if windowed else 0.0
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.zeros(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, d, state, spec)
    state[0] = seg.t0  # record time: a divergence warning names it
    return state


def _open_loop_fallbacks(models, params, segs, n_threads) -> dict[tuple[int, int], dict[str, np.ndarray]]:
    """For each (experiment, parameter set) whose record lacks an angle: the open-loop
    prediction of every channel at every sample (the unmeasured states of its windows)."""
    pairs: dict[tuple[int, int], int] = {}
    for j, seg in enumerate(segs):
        m = seg.measurement
        if ("pitch" not in m.channels or "yaw" not in m.channels) and (id(m), id(params[j])) not in pairs:
            pairs[(id(m), id(params[j]))] = j
    if not pairs:
        return {}
    whole = [segments(segs[j].measurement, models[j].opt.timestep)[0] for j in pairs.values()]
    preds = predict([models[j] for j in pairs.values()], [params[j] for j in pairs.values()], whole,
                    windowed=False, n_threads=n_threads)
    return {key: channels_of([w], [p], len(w.measurement.t)) for key, w, p in zip(pairs, whole, preds)}


def predict(models: Sequence[mujoco.MjModel], params: Sequence[PlantParams], segs: Sequence[Segment], *,
            windowed: bool, n_threads: int = 2) -> list[dict[str, np.ndarray]]:
    """Roll out segment ``segs[j]`` on ``models[j]`` (of ``params[j]``) and read the channels.

    Returns:
        per segment, channel -> predicted values at its ``samples`` (every channel the model
        has a sensor for, measured or not).

    Raises:
        Diverged: a state became non-finite (the earliest record time among the segments).
    """
    if not segs:
        return []
    model0 = models[0]
    dt = model0.opt.timestep
    nstep = max(s.nstep for s in segs)
    nstate = mujoco.mj_stateSize(model0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    init = np.zeros((len(segs), nstate))
    ctrl = np.zeros((len(segs), nstep, model0.nu))
    cache: dict[tuple[int, int], tuple[np.ndarray, dict[str, np.ndarray]]] = {}
    fallbacks = _open_loop_fallbacks(models, params, segs, n_threads) if windowed else {}
    for j, (model, p, seg) in enumerate(zip(models, params, segs)):
        key = (id(seg.measurement), id(p))
        if key not in cache:
            full, _ = step_controls(model, seg.measurement)
            spins = {}
            if windowed and rotor_physics.rotor_dofs(model):
                for which in rotor_physics.ROTORS:
                    volts = full[:, model.actuator(f"{which}_motor").id]
                    spins[which] = rotor_physics.speed_history(volts, dt, rotor_physics.rotor_constants(p, which))
            cache[key] = full, spins
        full, spins = cache[key]
        init[j] = _initial_state(model, seg, spins, fallbacks.get(key), windowed)
        chunk = full[seg.step0:seg.step0 + seg.nstep]
        ctrl[j, :len(chunk)] = chunk
        ctrl[j, len(chunk):] = chunk[-1] if len(chunk) else 0.0
    per_row = nstep * (nstate + model0.nsensordata) * 8
    chunk = max(1, int(CHUNK_BYTES // per_row))
    state = np.empty((len(segs), nstep, 1))
    sensordata = np.empty((len(segs), nstep, model0.nsensordata))
    capture = WarningCapture().install()
    try:
        datas = [mujoco.MjData(model0) for _ in range(max(1, n_threads))]
        for a in range(0, len(segs), chunk):
            st, sd = rollout.rollout(list(models[a:a + chunk]), datas, init[a:a + chunk], ctrl[a:a + chunk])
            state[a:a + chunk, :, 0] = st[:, :, 0]
            sensordata[a:a + chunk] = sd
    finally:
        capture.uninstall()
    # state[:, n, 0] is the time after step n: a reset (divergence) sends it back
    expected = init[:, :1] + dt * np.arange(1, nstep + 1)[None, :]
    bad = ~np.isclose(state[:, :, 0], expected, rtol=0.0, atol=0.5 * dt) | ~np.isfinite(sensordata).all(axis=2)
    if capture.diverged_at is not None or bad.any():
        rows, cols = np.nonzero(bad)
        times = [segs[r].t0 + (c + 1) * dt for r, c in zip(rows, cols) if c < segs[r].nstep]
        if times or capture.diverged_at is not None:
            when = min(times) if times else float(capture.diverged_at)
            raise Diverged(segs[0].measurement.source, when)
    out = []
    for j, seg in enumerate(segs):
        chans = {}  # rollout row n: the sensors of the state n steps after step0 (before step n)
        for ch, sensor in SENSOR_OF.items():
            try:
                adr = int(models[j].sensor(sensor).adr[0])
            except KeyError:
                continue
            chans[ch] = sensordata[j, seg.rows, adr]
        out.append(chans)
    return out


def channels_of(segs: Sequence[Segment], preds: Sequence[dict[str, np.ndarray]], n: int) -> dict[str, np.ndarray]:
    """The segment predictions of one experiment put back on its ``n`` samples."""
    out: dict[str, np.ndarray] = {}
    for seg, pred in zip(segs, preds):
        for ch, values in pred.items():
            out.setdefault(ch, np.full(n, math.nan))[seg.samples] = values
    return out
