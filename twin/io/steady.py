"""Steady-state tables: volts -> rotor speed, thrust or static pitch, measured on a rig.

A CSV with a header holding ``volts`` (V) and at least one of

==================  ======  ==========================================================
column              unit    meaning
==================  ======  ==========================================================
``speed_rad_s``     rad/s   steady rotor speed
``thrust_N``        N       steady thrust of the rotor
``pitch_rad``       rad     static pitch held by the front rotor (or by the back
                            rotor's drag torque)
==================  ======  ==========================================================

and optionally ``rotor`` (``front`` or ``back``, default ``front``). Empty cells are "not
measured". ``aero2-twin identify`` fits these next to the time records. Every problem is
one :class:`~twin.core.errors.ScenarioError` line naming the file.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from twin.core.errors import ScenarioError
from twin.io.measured import MAX_FILE_BYTES, MAX_PLAUSIBLE_V

__all__ = ["SteadyTable", "QUANTITIES", "is_steady_table", "read_steady_table"]

QUANTITIES = ("speed_rad_s", "thrust_N", "pitch_rad")


@dataclass(frozen=True)
class SteadyTable:
    """Rows of a steady-state table (SI units; NaN where a quantity was not measured).

    Attributes:
        source: the file.
        volts: (n,) V.
        rotor: (n,) ``front`` / ``back``.
        values: quantity -> (n,) values.
    """

    source: str
    volts: np.ndarray
    rotor: tuple[str, ...]
    values: dict[str, np.ndarray]

    @property
    def name(self) -> str:
        return Path(self.source).stem


def _rows(path: Path) -> list[list[str]]:
    source = str(path)
    try:
        if path.stat().st_size > MAX_FILE_BYTES:
            raise ScenarioError(source, "", f"expected at most {MAX_FILE_BYTES // 2**20} MiB")
        raw = path.read_bytes()
    except OSError as err:
        raise ScenarioError(source, "", f"cannot read the file ({err.strerror})") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = raw.decode("latin-1")
    try:
        return [r for r in csv.reader(io.StringIO(text, newline="")) if any(c.strip() for c in r)]
    except csv.Error as err:
        raise ScenarioError(source, "", f"expected comma-separated numbers ({err})") from None


def is_steady_table(path: str | Path) -> bool:
    """True for a ``.csv`` whose header has ``volts`` and no ``t`` column."""
    p = Path(path)
    if p.suffix.lower() != ".csv" or not p.is_file():
        return False
    try:
        with open(p, encoding="latin-1", newline="") as f:
            header = [h.strip() for h in next(csv.reader([f.readline()]), [])]
    except (OSError, csv.Error):
        return False
    return "volts" in header and "t" not in header


def read_steady_table(path: str | Path) -> SteadyTable:
    """Read a steady-state table (see the module docstring).

    Raises:
        ScenarioError: one line naming the file and what was expected.
    """
    p = Path(path)
    source = str(path)
    rows = _rows(p)
    if len(rows) < 2:
        raise ScenarioError(source, "", "expected a header (volts, speed_rad_s | thrust_N | pitch_rad) and rows")
    header = [h.strip() for h in rows[0]]
    present = [q for q in QUANTITIES if q in header]
    if "volts" not in header or not present:
        raise ScenarioError(source, "", f"expected columns volts and one of {', '.join(QUANTITIES)} "
                                        f"(columns: {', '.join(header)})")
    body = rows[1:]

    def column(name: str) -> np.ndarray:
        j = header.index(name)
        try:
            return np.array([float(r[j]) if j < len(r) and r[j].strip() else math.nan for r in body])
        except ValueError as err:
            raise ScenarioError(source, name, f"expected numbers ({err})") from None

    volts = column("volts")
    if not np.all(np.isfinite(volts)) or np.max(np.abs(volts)) > MAX_PLAUSIBLE_V:
        raise ScenarioError(source, "volts", f"expected finite volts within +-{MAX_PLAUSIBLE_V:g} V")
    values = {q: column(q) for q in present}
    for q, v in values.items():
        if np.any(np.isinf(v)):
            raise ScenarioError(source, q, "expected finite numbers")
    if "pitch_rad" in values and np.nanmax(np.abs(values["pitch_rad"]), initial=0.0) > math.pi / 2:
        raise ScenarioError(source, "pitch_rad", "expected radians within +-pi/2 (degrees?)")
    if all(np.all(np.isnan(v)) for v in values.values()):
        raise ScenarioError(source, "", "every measured cell is empty")
    rotor = ("front",) * len(body)
    if "rotor" in header:
        j = header.index("rotor")
        rotor = tuple((r[j].strip() if j < len(r) else "") or "front" for r in body)
        bad = [r for r in rotor if r not in ("front", "back")]
        if bad:
            raise ScenarioError(source, "rotor", f"expected front or back, got {bad[0]!r}")
    return SteadyTable(source, volts, rotor, values)
