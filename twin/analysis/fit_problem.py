"""The least-squares problem of a rig fit: residuals of time records and steady tables, priors.

Parameters are z = ln(multiplier of the base set's value), so the rig's numbers, which span
1e-7 (kQ) to 1e-2 (Ksp), are on one scale and stay positive. The residual vector is

* per experiment and measured channel c: (y - y_hat) / sigma_n,c over every sample, in units
  of the channel's noise sigma_n,c = sqrt(var(diff(y)) / 2) (the signal is smooth at the
  sample rate, the noise is not), at least its :data:`QUANTUM` / sqrt(12); y_hat from
  :func:`twin.analysis.segments.predict` (the whole record, or k-step windows started from
  the measured state: multiple shooting). In noise units the cost of a perfect model is the
  number of samples, and the prior weighs as a Gaussian prior should;
* per steady table and quantity: the same (noise :data:`TABLE_NOISE` of each value), with the
  twin's steady rotor speed
  (:func:`twin.plant.rotor.speed_history` after :data:`STEADY_S` at constant volts), its
  thrust k w|w| and the static pitch asin(torque / Ksp) it holds;
* the prior: z_k / sigma_p,k (a Gaussian on each log-multiplier).

Every evaluation of a batch of parameter vectors (the Jacobian's columns) is one
``mujoco.rollout`` call over all segments. A batch whose rollout diverges gets a residual of
:data:`DIVERGED_RESIDUAL` per entry (the optimizer rejects the step) and is counted.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from twin.analysis.identifiability import BATCH_S, Block
from twin.analysis.segments import SENSOR_OF, Diverged, Segment, predict, segments
from twin.io.measured import Measurement
from twin.io.steady import SteadyTable
from twin.plant import rotor as rotor_physics
from twin.plant.model import build_model
from twin.plant.params import PlantParams

__all__ = ["RigFit", "steady_prediction", "STEADY_S", "DIVERGED_RESIDUAL", "QUANTUM", "FD_STEP", "TABLE_NOISE"]

STEADY_S = 3.0
"""Time at constant volts after which a rotor counts as steady, s (20 time constants)."""
DIVERGED_RESIDUAL = 1e6
"""Residual entry of a parameter vector whose rollout diverged."""
FD_STEP = 0.01
"""Forward-difference step of the Jacobian in z (a 1 % change of a multiplier: the friction
dead stops make smaller steps noisy)."""
QUANTUM = {"pitch": 2 * math.pi / 2048, "yaw": 2 * math.pi / 2048, "pitch_rate": 0.01, "yaw_rate": 0.01,
           "front_speed": 0.5, "back_speed": 0.5, "speed_rad_s": 0.5, "thrust_N": 1e-4, "pitch_rad": 2e-3}
"""Smallest noise sd a channel is given, in its unit: an encoder count (2048 counts/rev), or
the resolution of the instrument."""
TABLE_NOISE = 0.02
"""Relative noise assumed for a steady-table entry (2 %)."""


def steady_prediction(params: PlantParams, table: SteadyTable, dt: float = 0.001) -> dict[str, np.ndarray]:
    """The twin's steady rotor speed (rad/s), thrust (N) and static pitch (rad) at each row."""
    n = int(round(STEADY_S / dt))
    out = {"speed_rad_s": np.zeros(len(table.volts)), "thrust_N": np.zeros(len(table.volts)),
           "pitch_rad": np.zeros(len(table.volts))}
    for i, (v, which) in enumerate(zip(table.volts, table.rotor)):
        w = float(rotor_physics.speed_history(np.full(n, float(v)), dt, rotor_physics.rotor_constants(params, which))[-1])
        thrust_k = (params.back_kT_ratio if which == "back" else 1.0) * (params.kT_fwd if w >= 0 else params.kT_rev)
        drag_k = (params.back_kQ_ratio if which == "back" else 1.0) * (params.kQ_fwd if w >= 0 else params.kQ_rev)
        out["speed_rad_s"][i] = w
        out["thrust_N"][i] = thrust_k * w * abs(w)
        torque = params.Dt * out["thrust_N"][i] if which == "front" else drag_k * w * abs(w)
        out["pitch_rad"][i] = math.asin(min(1.0, max(-1.0, torque / params.Ksp))) if params.Ksp > 0 else math.nan
    return out


@dataclass(frozen=True)
class _Channel:
    measurement: int
    channel: str
    samples: np.ndarray  # sample indices, in segment order
    target: np.ndarray
    scale: float  # the channel's noise sd, its unit


class RigFit:
    """Residuals of a rig fit over z = ln(multipliers) of ``names``.

    Args:
        measurements: time records.
        tables: steady-state tables.
        base: the base set.
        names: the free parameters (base value > 0).
        prior_sd: (p,) 1-sigma of each z.
        timestep: physics step, s.
        window_s: k-step windows of this length (None: whole records).
        n_threads: rollout threads.
    """

    def __init__(self, measurements: Sequence[Measurement], tables: Sequence[SteadyTable], base: PlantParams,
                 names: Sequence[str], prior_sd: np.ndarray, *, timestep: float = 0.001,
                 window_s: float | None = None, n_threads: int = 2) -> None:
        self.measurements, self.tables, self.base = list(measurements), list(tables), base
        self.names, self.prior_sd = list(names), np.asarray(prior_sd, float)
        self.timestep, self.window_s, self.n_threads = timestep, window_s, n_threads
        self.rollouts = 0
        self.diverged = 0
        self.segs: list[Segment] = []
        for m in self.measurements:
            self.segs += segments(m, timestep, window_s)
        self.channels: list[_Channel] = []
        self.blocks: list[Block] = []
        row = 0
        for i, m in enumerate(self.measurements):
            order = np.concatenate([s.samples for s in self.segs if s.measurement is m])
            for ch in SENSOR_OF:
                if ch not in m.channels:
                    continue
                y = m.channels[ch][order]
                noise = math.sqrt(max(0.5 * float(np.var(np.diff(m.channels[ch]))), QUANTUM[ch] ** 2 / 12.0))
                self.channels.append(_Channel(i, ch, order, y, noise))
                batch = np.floor(m.t[order] / BATCH_S).astype(np.int64)
                self.blocks.append(Block(np.arange(row, row + len(y)), 1.0, f"{m.name}:{ch}", batch))
                row += len(y)
        self.table_rows: list[tuple[int, str, np.ndarray, np.ndarray, float]] = []
        for i, t in enumerate(self.tables):
            for q, y in t.values.items():
                keep = np.flatnonzero(np.isfinite(y))
                if keep.size == 0:
                    continue
                noise = np.sqrt((TABLE_NOISE * y[keep]) ** 2 + QUANTUM[q] ** 2 / 12.0)
                self.table_rows.append((i, q, keep, y[keep], noise))
                self.blocks.append(Block(np.arange(row, row + keep.size), 1.0, f"{t.name}:{q}", np.arange(keep.size)))
                row += keep.size
        self.n_data = row

    # ---- parameters ----------------------------------------------------------------
    def params_of(self, z: np.ndarray) -> PlantParams:
        """The set with multipliers exp(z) applied to :attr:`names`."""
        return self.base.replace(**{n: getattr(self.base, n) * math.exp(float(v)) for n, v in zip(self.names, z)})

    # ---- residuals -----------------------------------------------------------------
    def data_residuals(self, Z: np.ndarray) -> np.ndarray:
        """(k, n_data) data residuals of the k parameter vectors ``Z`` (k, p); a vector whose
        rollout diverged gets :data:`DIVERGED_RESIDUAL` everywhere."""
        Z = np.atleast_2d(Z)
        params = [self.params_of(z) for z in Z]
        out = np.empty((len(Z), self.n_data))
        if self.segs:
            models = [build_model(p, rotor="rig", timestep=self.timestep, scene=False) for p in params]
            try:
                preds = predict([mdl for mdl in models for _ in self.segs], [p for p in params for _ in self.segs],
                                self.segs * len(Z), windowed=self.window_s is not None, n_threads=self.n_threads)
                self.rollouts += len(Z)
            except Diverged:
                return self._one_by_one(Z)
        for k, p in enumerate(params):
            row = 0
            if self.segs:
                mine = preds[k * len(self.segs):(k + 1) * len(self.segs)]
                by_m: dict[int, dict[str, list[np.ndarray]]] = {}
                index = {id(m): i for i, m in enumerate(self.measurements)}
                for seg, pred in zip(self.segs, mine):
                    i = index[id(seg.measurement)]
                    for ch, v in pred.items():
                        by_m.setdefault(i, {}).setdefault(ch, []).append(v)
                for c in self.channels:
                    y_hat = np.concatenate(by_m[c.measurement][c.channel])
                    out[k, row:row + len(y_hat)] = (c.target - y_hat) / c.scale
                    row += len(y_hat)
            steady = {}
            for i, q, keep, y, scale in self.table_rows:
                if i not in steady:
                    steady[i] = steady_prediction(p, self.tables[i], self.timestep)
                out[k, row:row + len(y)] = (y - steady[i][q][keep]) / scale
                row += len(y)
        return out

    def _one_by_one(self, Z: np.ndarray) -> np.ndarray:
        """:meth:`data_residuals` vector by vector, the diverging ones marked."""
        out = np.empty((len(Z), self.n_data))
        for k, z in enumerate(Z):
            if len(Z) == 1:
                self.diverged += 1
                out[k] = DIVERGED_RESIDUAL
                continue
            out[k] = self.data_residuals(z[None, :])[0]
        return out

    def residual(self, z: np.ndarray) -> np.ndarray:
        """Data residuals and the prior's z / sigma_p, one vector."""
        return np.concatenate([self.data_residuals(z)[0], np.asarray(z) / self.prior_sd])

    def jacobian(self, z: np.ndarray, r0: np.ndarray | None = None) -> np.ndarray:
        """Forward differences of :meth:`residual` (data part batched in one rollout call)."""
        z = np.asarray(z, float)
        if r0 is None:
            r0 = self.residual(z)
        Z = z[None, :] + FD_STEP * np.eye(len(z))
        data = self.data_residuals(Z)
        J = np.empty((len(r0), len(z)))
        J[:self.n_data] = ((data - r0[None, :self.n_data]) / FD_STEP).T
        J[self.n_data:] = np.diag(1.0 / self.prior_sd)
        return J
