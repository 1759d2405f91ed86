"""Preallocated per-tick arrays of one run (no I/O, no allocation in the loop).

One row per control tick, one column per named signal. Column groups (prefix):

==============  ==============================================  ============
prefix          signals                                         unit
==============  ==============================================  ============
``t``           tick time                                       s
``state.``      true pitch, yaw, pitch_rate, yaw_rate           rad, rad/s
``meas.``       encoder pitch, yaw (what the controller sees)   rad
``ref.``        pitch, yaw, their rates and accelerations       rad, /s, /s^2
``u_cmd.``      controller output front, back (before limits)   V
``u_applied.``  amplifier output front, back (+ disturbance,    V
                saturated)
``act.``        motor lag states front, back                    V
``dist.``       voltage_pitch, voltage_yaw, torque_pitch,       V, N m
                torque_yaw
``ctrl.``       the controller's own signals (estimates, phi,   law-specific
                P, gains)
==============  ==============================================  ============

The columns are declared once, in :mod:`twin.sim.kernels.layout` (``ROW``, ``row_columns``),
which the kernel writes by.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from twin.sim.kernels.layout import PLANT_COLUMNS

__all__ = ["Recording", "PLANT_COLUMNS"]

class Recording:
    """``data[:n]`` holds the ``n`` ticks recorded so far; ``columns`` names them: the plant
    columns, the controller's ``ctrl.*`` signals, then ``extra`` plant columns (measured rates,
    actuator outputs, dummy mass) that only some scenarios have."""

    def __init__(self, n_ticks: int, controller_signals: Sequence[str], extra: Sequence[str] = ()) -> None:
        self.columns = PLANT_COLUMNS + tuple(f"ctrl.{s}" for s in controller_signals) + tuple(extra)
        self._index = {name: i for i, name in enumerate(self.columns)}
        self.buffer = np.full((n_ticks, len(self.columns)), np.nan)
        self.n = 0

    @classmethod
    def from_arrays(cls, columns: Sequence[str], data: np.ndarray) -> "Recording":
        rec = cls.__new__(cls)
        rec.columns = tuple(columns)
        rec._index = {name: i for i, name in enumerate(rec.columns)}
        rec.buffer = np.asarray(data, dtype=float)
        rec.n = rec.buffer.shape[0]
        return rec

    @property
    def data(self) -> np.ndarray:
        """The recorded rows (a view)."""
        return self.buffer[: self.n]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.buffer[: self.n, self._index[name]]

    def __contains__(self, name: str) -> bool:
        return name in self._index

    def group(self, prefix: str) -> list[str]:
        """Column names starting with ``prefix`` (e.g. ``"ctrl.phi."``)."""
        return [c for c in self.columns if c.startswith(prefix)]
