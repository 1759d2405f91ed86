"""A run's seeded sensor noise, drawn block by block: the encoder noise (rad) and the rate noise (rad/s).

Both are standard normal draws scaled by their standard deviation: the encoder noise from
``numpy.random.default_rng(scenario.seed)`` (``plant.sensors.noise_std_deg``), the rate noise
from the stream :data:`twin.plant.uncertainty.STREAM_RATE_NOISE` of the seed
(``plant.sensors.rate_noise_std_deg_s``). A Generator fills ``standard_normal`` arrays from one
stream in order, so the draws of a run are the same to the last bit whether they are drawn at
once (one row per tick) or ``rows`` ticks at a time into the same buffers (a block recording,
:mod:`twin.sim.recording`).
"""

from __future__ import annotations

import math

import numpy as np

from twin.config.scenario import Scenario
from twin.plant.uncertainty import STREAM_RATE_NOISE, stream

__all__ = ["NoiseBlocks"]

D2R = math.pi / 180.0


class NoiseBlocks:
    """``encoder`` and ``rate``: (rows, 2) float arrays (None where the scenario has no such
    noise) holding the draws of ``rows`` consecutive ticks; :meth:`reset` fills them with the
    first ``rows`` ticks' draws, each :meth:`next` with the next ``rows`` ticks'."""

    def __init__(self, scenario: Scenario, rows: int) -> None:
        sensors = scenario.plant.sensors
        self.seed = scenario.seed
        self.rows = int(rows)
        self.encoder_std = sensors.spec().noise_std
        self.rate_std = sensors.rate_noise_std_deg_s * D2R
        self.encoder = np.empty((self.rows, 2)) if self.encoder_std > 0 else None
        self.rate = np.empty((self.rows, 2)) if self.rate_std > 0 else None
        self.reset()

    def reset(self) -> None:
        """Draw again from the start of the run's streams (the first ``rows`` ticks)."""
        self._encoder_rng = np.random.default_rng(self.seed)
        self._rate_rng = stream(self.seed, STREAM_RATE_NOISE)
        self.next()

    def next(self) -> None:
        """The draws of the next ``rows`` ticks, in place."""
        for buffer, rng, std in ((self.encoder, self._encoder_rng, self.encoder_std),
                                 (self.rate, self._rate_rng, self.rate_std)):
            if buffer is not None:
                rng.standard_normal(out=buffer)
                buffer *= std
