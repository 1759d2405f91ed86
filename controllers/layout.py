"""Named slices of a flat float64 array, declared in order: the one way the twin numbers the
slots of its packed arrays (the law blocks of :mod:`controllers.kernels`, the run's
``mjData.userdata`` and recording row of :mod:`twin.sim.kernels.layout`)."""

from __future__ import annotations

__all__ = ["Layout"]


class Layout:
    """Named slices of a flat float64 array, declared in order: ``add(name, n)`` returns the start."""

    def __init__(self) -> None:
        self.slices: dict[str, slice] = {}
        self.size = 0

    def add(self, name: str, n: int = 1) -> int:
        if name in self.slices:
            raise ValueError(f"slot {name!r} declared twice")
        start = self.size
        self.slices[name] = slice(start, start + n)
        self.size += n
        return start

    def __getitem__(self, name: str) -> slice:
        return self.slices[name]
