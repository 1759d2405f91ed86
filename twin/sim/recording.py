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

A recording holds either the whole run (one row per tick, the default) or one **block** of
``rows`` consecutive ticks (a long run in flat memory): the kernel writes tick ``k`` at row
``k - start``; :class:`RowFeed` hands every new row to a sink (the log writer, the online
metrics) as the run goes and, when the block is full, moves the recording on to the next
block (``start`` advances, the buffer and the noise buffers are reused). A block recording
past its first block keeps only its last block's rows: reading a column or ``data`` of it
raises :class:`PartialRecordingError` (read the run's log, or run with a whole recording).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from twin.sim.kernels import layout as L
from twin.sim.kernels.layout import PLANT_COLUMNS
from twin.sim.noise_blocks import NoiseBlocks

__all__ = ["Recording", "PLANT_COLUMNS", "PartialRecordingError", "RowFeed", "RowSink"]

RowSink = Callable[[np.ndarray], None]
"""Receives consecutive recording rows (n, n_columns): a view of the block, valid during the call only."""


class PartialRecordingError(LookupError):
    """The recording keeps only its last block of ticks (a block recording of a long run)."""


class Recording:
    """``n`` ticks recorded so far, rows ``start`` .. ``n - 1`` of them in ``buffer[: n - start]``;
    ``columns`` names them: the plant columns, the controller's ``ctrl.*`` signals, then ``extra``
    plant columns (measured rates, actuator outputs, dummy mass) that only some scenarios have."""

    def __init__(self, n_ticks: int, controller_signals: Sequence[str], extra: Sequence[str] = ()) -> None:
        columns = PLANT_COLUMNS + tuple(f"ctrl.{s}" for s in controller_signals) + tuple(extra)
        self._set(columns, np.full((n_ticks, len(columns)), np.nan), 0)

    @classmethod
    def from_arrays(cls, columns: Sequence[str], data: np.ndarray) -> "Recording":
        """The complete recording of the rows ``data`` (n, len(columns))."""
        rec = cls.__new__(cls)
        buffer = np.asarray(data, dtype=float)
        rec._set(columns, buffer, buffer.shape[0])
        return rec

    @classmethod
    def block(cls, columns: Sequence[str], rows: int) -> "Recording":
        """An empty recording of ``rows`` rows (uninitialised: only rows below ``n - start`` are read)."""
        rec = cls.__new__(cls)
        rec._set(columns, np.empty((rows, len(columns))), 0)
        return rec

    def _set(self, columns: Sequence[str], buffer: np.ndarray, n: int) -> None:
        self.columns = tuple(columns)
        self._index = {name: i for i, name in enumerate(self.columns)}
        self.buffer = buffer
        self.n = n
        self.start = 0  # tick of buffer row 0

    @property
    def complete(self) -> bool:
        """Whether every recorded tick is in memory (no block has been handed on)."""
        return self.start == 0

    @property
    def rows(self) -> np.ndarray:
        """The rows of the current block recorded so far (ticks ``start`` .. ``n - 1``; a view)."""
        return self.buffer[: self.n - self.start]

    @property
    def data(self) -> np.ndarray:
        """All the recorded rows (a view); :class:`PartialRecordingError` if earlier blocks were handed on."""
        self._check_complete()
        return self.buffer[: self.n]

    def __getitem__(self, name: str) -> np.ndarray:
        self._check_complete()
        return self.buffer[: self.n, self._index[name]]

    def _check_complete(self) -> None:
        if self.start:
            raise PartialRecordingError(
                f"the recording keeps only ticks {self.start} .. {self.n - 1} of {self.n} (a block recording "
                "of a long run): read the run's log, or run it with the whole recording in memory")

    def __contains__(self, name: str) -> bool:
        return name in self._index

    def group(self, prefix: str) -> list[str]:
        """Column names starting with ``prefix`` (e.g. ``"ctrl.phi."``)."""
        return [c for c in self.columns if c.startswith(prefix)]


class RowFeed:
    """Hands a running simulation's new rows to ``sink`` and moves a block recording on.

    The host calls :meth:`begin` when it packs a run (after the run's addresses are written)
    and :meth:`after` whenever the kernel may have written rows (after each chunk of steps,
    and once at the end of the run, even a failed one). When the block is full and the run
    not over, :meth:`after` advances ``recording.start`` (and the kernel's ``BLOCK_START``)
    to the next tick and draws the next block of ``noise``; the host must then step no
    further than the block's end before calling :meth:`after` again (the kernel flags a
    full block as a failure otherwise).
    """

    def __init__(self, recording: Recording, noise: NoiseBlocks | None, n_ticks: int,
                 sink: RowSink | None = None) -> None:
        self.recording, self.noise, self.n_ticks, self.sink = recording, noise, n_ticks, sink
        self.sent = 0

    @property
    def blocked(self) -> bool:
        """Whether the recording holds fewer rows than the run has ticks."""
        return self.recording.buffer.shape[0] < self.n_ticks

    @property
    def room(self) -> int:
        """Ticks the current block can still take."""
        rec = self.recording
        return rec.buffer.shape[0] - (rec.n - rec.start)

    def begin(self, ud: np.ndarray) -> None:
        """A run starts at tick 0: block 0, noise from the start of its streams."""
        rec = self.recording
        rec.start, rec.n, self.sent = 0, 0, 0
        ud[L.BLOCK_START] = 0.0
        if self.blocked and self.noise is not None:
            self.noise.reset()

    def after(self, ud: np.ndarray) -> None:
        """Hand the rows recorded since the last call to the sink; move on when the block is full."""
        rec = self.recording
        if rec.n > self.sent and self.sink is not None:
            self.sink(rec.buffer[self.sent - rec.start:rec.n - rec.start])
        self.sent = rec.n
        intact = ud[L.MAGIC] == L.MAGIC_VALUE and ud[L.STATUS] == L.STATUS_OK
        if self.room == 0 and rec.n < self.n_ticks and intact:
            rec.start = rec.n
            ud[L.BLOCK_START] = rec.start
            rec.buffer[0, L.R_T] = np.nan  # see twin.sim.runtime.ticks_done
            if self.noise is not None:
                self.noise.next()
