"""Measured open-loop experiments read in: CSV, QUARC "To File" .mat, the twin's MCAP logs.

A :class:`Measurement` holds the sample times (s, from 0), the two motor voltages (V) and
whichever of the channels below the experiment recorded (SI units); a channel that was not
measured is simply absent, and is not fitted.

==================  ======  ===========================================================
channel             unit    meaning
==================  ======  ===========================================================
``pitch``           rad     pitch angle (+ = front rotor up)
``yaw``             rad     yaw angle
``pitch_rate``      rad/s   pitch rate
``yaw_rate``        rad/s   yaw rate
``front_speed``     rad/s   front rotor speed
``back_speed``      rad/s   back rotor speed
==================  ======  ===========================================================

A closed-loop record may also carry the reference it tracked: ``ref_pitch`` and ``ref_yaw``
(rad, or deg with ``angle_unit="deg"``), kept apart in :attr:`Measurement.references`.

Formats:

* CSV with a header: ``t`` (s), ``front_V``, ``back_V`` (V) and any channels. ``columns``
  maps the file's own names (``{"pitch": "theta_rad"}``); ``angle_unit="deg"`` reads the
  angles in degrees and the rates in deg/s.
* MATLAB ``.mat`` in QUARC's "To File" layout: one matrix, row 0 = time, one row per
  signal. Rows default to ``t, front_V, back_V, pitch, yaw``; ``columns`` maps a name to a
  row number (``{"pitch": "3"}``) for other wirings.
* A twin MCAP log (``aero2-twin run``): applied volts, the encoder angles (``meas.*``) and,
  in rig mode, the rotor speeds.

Every problem (missing column, time that does not increase, NaN, empty, a unit that looks
wrong) is one :class:`~twin.core.errors.ScenarioError` line naming the file.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from twin.core.errors import ScenarioError
from twin.core.files import not_regular

__all__ = ["Measurement", "CHANNELS", "REFERENCES", "read_measurement", "parse_columns", "MAX_PLAUSIBLE_V", "MAX_PLAUSIBLE_RATE",
           "MAX_FILE_BYTES"]

CHANNELS = ("pitch", "yaw", "pitch_rate", "yaw_rate", "front_speed", "back_speed")
REFERENCES = ("ref_pitch", "ref_yaw")
"""Optional reference columns of a closed-loop record (rad)."""
_ANGULAR = ("pitch", "yaw", "pitch_rate", "yaw_rate")
_MAT_ROWS = ("t", "front_V", "back_V", "pitch", "yaw")
MAX_PLAUSIBLE_V = 30.0
"""Largest |V| read as volts: the amplifier gives +-24 V (beyond it the twin clips, as the
amplifier does, and says so); more is a unit or column mix-up."""
_MAX_PLAUSIBLE_PITCH = math.pi  # the arm cannot turn over: more "rad" of pitch are degrees
MAX_PLAUSIBLE_RATE = 25.0
"""Largest |rate| of an angle channel read as rad/s (about 4 turns a second; the Aero's arm
turns far slower): a faster one is in degrees (57x)."""
RATE_SPAN_S = 0.05
"""Span over which an angle's rate is taken for that check, s (longer than an encoder step)."""
MAX_FILE_BYTES = 512 * 1024 * 1024
"""Largest experiment file read, bytes."""
D2R = math.pi / 180.0
REST_WINDOW_S = 0.5
"""Longest start of a record averaged for the initial state, s."""
REST_SPREAD = 0.01
"""Largest spread (rad, rad/s) of a channel over that window for it to count as at rest."""


@dataclass(frozen=True)
class Measurement:
    """One experiment: times, voltages and the measured channels (SI units).

    Attributes:
        source: the file it came from.
        t: sample times, s, strictly increasing, from 0.
        front_V, back_V: motor voltages, V.
        channels: measured channel name -> samples (see the module table).
        references: ``ref_pitch`` / ``ref_yaw`` -> the reference tracked, rad (closed-loop records).
    """

    source: str
    t: np.ndarray
    front_V: np.ndarray
    back_V: np.ndarray
    channels: dict[str, np.ndarray] = field(default_factory=dict)
    references: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def name(self) -> str:
        """The file name without its suffix (labels, figure names)."""
        return Path(self.source).stem if Path(self.source).name != "log.mcap" else Path(self.source).parent.name

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def initial(self, channel: str, default: float = 0.0) -> float:
        """The initial value of ``channel`` (``default`` when it was not measured).

        While the voltages have not changed yet (at most the first :data:`REST_WINDOW_S`)
        and the channel stays within :data:`REST_SPREAD` of itself, the rig is at rest and
        the mean of those samples is taken (it averages out encoder noise); otherwise the
        first sample.
        """
        if channel not in self.channels:
            return default
        x = self.channels[channel]
        moved = np.flatnonzero((self.front_V != self.front_V[0]) | (self.back_V != self.back_V[0]))
        end = int(np.searchsorted(self.t, REST_WINDOW_S, side="right"))
        if moved.size:
            end = min(end, int(moved[0]))
        window = x[:max(end, 1)]
        if len(window) > 1 and float(window.max() - window.min()) <= REST_SPREAD:
            return float(window.mean())
        return float(x[0])


def parse_columns(text: str | None) -> dict[str, str]:
    """``--columns pitch=theta,t=time`` -> ``{"pitch": "theta", "t": "time"}`` (ScenarioError if bad)."""
    if not text:
        return {}
    out = {}
    for part in text.split(","):
        name, sep, col = part.partition("=")
        name, col = name.strip(), col.strip()
        if not sep or not name or not col:
            raise ScenarioError("--columns", part, "expected NAME=COLUMN pairs separated by commas")
        if name not in ("t", "front_V", "back_V", *CHANNELS, *REFERENCES):
            raise ScenarioError("--columns", name, f"expected one of t, front_V, back_V, "
                                                   f"{', '.join(CHANNELS + REFERENCES)}")
        out[name] = col
    return out


def _check(source: str, t: np.ndarray, volts: dict[str, np.ndarray], channels: dict[str, np.ndarray],
           angle_unit: str, references: dict[str, np.ndarray] | None = None) -> Measurement:
    references = references or {}
    if len(t) < 2:
        raise ScenarioError(source, "t", f"expected at least 2 samples, got {len(t)}")
    for name, x in {"t": t, **volts, **channels, **references}.items():
        bad = np.flatnonzero(~np.isfinite(x))
        if bad.size:
            raise ScenarioError(source, name, f"expected finite numbers, got {x[bad[0]]} at sample {bad[0]}")
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.flatnonzero(steps <= 0)[0]) + 1
        raise ScenarioError(source, "t", f"expected strictly increasing times, got {t[k]:g} s after "
                                         f"{t[k - 1]:g} s at sample {k}")
    if float(np.median(steps)) >= 1.0 and t[-1] - t[0] > 3600.0:
        raise ScenarioError(source, "t", f"expected seconds, got samples {np.median(steps):g} apart over "
                                         f"{t[-1] - t[0]:g} (milliseconds?)")
    for name, v in volts.items():
        if np.max(np.abs(v)) > MAX_PLAUSIBLE_V:
            raise ScenarioError(source, name, f"expected volts (the rig's range is +-24 V), got "
                                              f"{np.max(np.abs(v)):.4g} (a unit or column mix-up?)")
    if angle_unit == "rad":
        _sniff_degrees(source, t, channels)
    if angle_unit == "deg":
        channels = {k: (v * D2R if k in _ANGULAR else v) for k, v in channels.items()}
        references = {k: v * D2R for k, v in references.items()}
    if not channels:
        raise ScenarioError(source, "", f"expected at least one measured channel of {', '.join(CHANNELS)}")
    return Measurement(source, t - t[0], volts["front_V"], volts["back_V"], channels, references)


def _sniff_degrees(source: str, t: np.ndarray, channels: dict[str, np.ndarray]) -> None:
    """ScenarioError when a channel read as radians looks like degrees: |pitch| > pi, or an
    angle or rate faster than :data:`MAX_PLAUSIBLE_RATE`."""
    hint = "(degrees? pass --angle-unit deg)"
    if "pitch" in channels and np.max(np.abs(channels["pitch"])) > _MAX_PLAUSIBLE_PITCH:
        raise ScenarioError(source, "pitch", f"expected radians, got |pitch| up to "
                                             f"{np.max(np.abs(channels['pitch'])):.4g} {hint}")
    lag = max(1, int(np.searchsorted(t, t[0] + RATE_SPAN_S)))
    for name in ("pitch", "yaw"):
        if name in channels and len(t) > lag:
            rate = np.abs(channels[name][lag:] - channels[name][:-lag]) / (t[lag:] - t[:-lag])
            if float(np.max(rate)) > MAX_PLAUSIBLE_RATE:
                raise ScenarioError(source, name, f"expected radians, got a rate of {float(np.max(rate)):.4g} "
                                                  f"units/s over {RATE_SPAN_S:g} s {hint}")
    for name in ("pitch_rate", "yaw_rate"):
        if name not in channels:
            continue
        if float(np.max(np.abs(channels[name]))) > MAX_PLAUSIBLE_RATE:
            raise ScenarioError(source, name, f"expected rad/s, got |{name}| up to "
                                              f"{float(np.max(np.abs(channels[name]))):.4g} {hint}")
        angle = name.removesuffix("_rate")
        if angle in channels and len(t) > 2:
            slope = float(np.sqrt(np.mean(np.gradient(channels[angle], t) ** 2)))
            ratio = float(np.sqrt(np.mean(channels[name] ** 2))) / slope if slope > 0 else 0.0
            if 20.0 < ratio < 200.0:
                raise ScenarioError(source, name, f"expected rad/s, got a rate {ratio:.3g}x the slope of {angle} "
                                                  f"(180/pi = 57.3: {name} in deg/s? pass --angle-unit deg "
                                                  "for both)")


def _text(path: Path) -> str:
    """The file as text: UTF-8, else Latin-1 (every byte is a character; the numbers are ASCII)."""
    source = str(path)
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ScenarioError(source, "", f"the file holds {size / 2**20:.0f} MiB; expected at most "
                                            f"{MAX_FILE_BYTES // 2**20} MiB")
        raw = path.read_bytes()
    except OSError as err:
        raise ScenarioError(source, "", f"cannot read the file ({err.strerror})") from None
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


def _read_csv(path: Path, columns: Mapping[str, str], angle_unit: str) -> Measurement:
    source = str(path)
    text = _text(path)
    try:
        rows = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as err:
        raise ScenarioError(source, "", f"expected comma-separated numbers ({err})") from None
    rows = [r for r in rows if any(c.strip() for c in r)]
    if not rows:
        raise ScenarioError(source, "", "the file is empty (expected a header t, front_V, back_V, ...)")
    header = [h.strip() for h in rows[0]]
    body = rows[1:]
    if not body:
        raise ScenarioError(source, "", "the file has a header but no samples")
    want = {name: columns.get(name, name) for name in ("t", "front_V", "back_V", *CHANNELS, *REFERENCES)}
    for name in ("t", "front_V", "back_V"):
        if want[name] not in header:
            raise ScenarioError(source, want[name], f"required column is missing (columns: {', '.join(header)}; "
                                                    "--columns maps other names)")
    for name, col in columns.items():
        if col not in header:
            raise ScenarioError(source, col, f"--columns names a column the file lacks (columns: {', '.join(header)})")
    index = {name: header.index(col) for name, col in want.items() if col in header}

    def column(name: str) -> np.ndarray:
        j = index[name]
        try:
            return np.array([float(r[j]) if j < len(r) and r[j].strip() else math.nan for r in body])
        except ValueError as err:
            raise ScenarioError(source, want[name], f"expected numbers ({err})") from None

    t = column("t")
    volts = {"front_V": column("front_V"), "back_V": column("back_V")}
    channels = {n: column(n) for n in CHANNELS if n in index}
    references = {n: column(n) for n in REFERENCES if n in index}
    return _check(source, t, volts, channels, angle_unit, references)


def _read_mat(path: Path, columns: Mapping[str, str], angle_unit: str) -> Measurement:
    import scipy.io

    source = str(path)
    try:
        content = scipy.io.loadmat(str(path))
    except Exception as err:  # noqa: BLE001 - any unreadable .mat is one line of bad input
        raise ScenarioError(source, "", f"expected a MATLAB .mat file ({type(err).__name__}: {err})") from None
    matrices = {k: v for k, v in content.items() if not k.startswith("__") and isinstance(v, np.ndarray)
                and v.ndim == 2 and v.dtype.kind in "fiu"}
    if len(matrices) != 1:
        raise ScenarioError(source, "", f"expected one numeric matrix (QUARC To File layout), found "
                                        f"{len(matrices)}: {', '.join(matrices) or 'none'}")
    (var, data), = matrices.items()
    data = np.asarray(data, dtype=float)
    if data.size == 0:
        raise ScenarioError(source, var, "the matrix is empty")
    rows = {name: i for i, name in enumerate(_MAT_ROWS)}
    for name, row in columns.items():
        if not row.isdigit():
            raise ScenarioError("--columns", name, f"for a .mat file expected a row number, got {row!r}")
        rows[name] = int(row)
    if max(rows.values()) >= data.shape[0]:
        missing = [n for n, r in rows.items() if r >= data.shape[0]]
        if any(n in ("t", "front_V", "back_V") for n in missing):
            raise ScenarioError(source, var, f"expected rows {', '.join(f'{n}={rows[n]}' for n in missing)}, "
                                             f"the matrix has {data.shape[0]} rows (--columns NAME=ROW maps them)")
        rows = {n: r for n, r in rows.items() if r < data.shape[0]}
    volts = {"front_V": data[rows["front_V"]], "back_V": data[rows["back_V"]]}
    channels = {n: data[r] for n, r in rows.items() if n in CHANNELS}
    references = {n: data[r] for n, r in rows.items() if n in REFERENCES}
    return _check(source, data[rows["t"]], volts, channels, angle_unit, references)


def _read_mcap(path: Path) -> Measurement:
    from twin.io.log import read

    source = str(path)
    try:
        log = read(path)
    except Exception as err:  # noqa: BLE001
        raise ScenarioError(source, "", f"expected an aero2-twin MCAP log ({type(err).__name__}: {err})") from None
    rec = log.recording
    if rec.n == 0:
        raise ScenarioError(source, "", "the log holds no ticks")
    names = {"pitch": "meas.pitch", "yaw": "meas.yaw", "front_speed": "rotor.front_speed",
             "back_speed": "rotor.back_speed"}
    channels = {n: rec[c].copy() for n, c in names.items() if c in rec}
    volts = {"front_V": rec["u_applied.front"].copy(), "back_V": rec["u_applied.back"].copy()}
    references = {f"ref_{a}": rec[f"ref.{a}"].copy() for a in ("pitch", "yaw") if f"ref.{a}" in rec}
    return _check(source, rec["t"].copy(), volts, channels, "rad", references)


def read_measurement(path: str | Path, *, columns: Mapping[str, str] | None = None,
                     angle_unit: str = "rad") -> Measurement:
    """Read an experiment from ``path`` (``.csv``, ``.mat``, ``.mcap`` or a run folder).

    Args:
        columns: the file's own names (CSV) or row numbers (.mat) of the signals.
        angle_unit: ``rad`` (default) or ``deg`` (angles in degrees, rates in deg/s).

    Raises:
        ScenarioError: one line naming the file and what was expected.
    """
    p = Path(path)
    if angle_unit not in ("rad", "deg"):
        raise ScenarioError("--angle-unit", "", f"expected rad or deg, got {angle_unit!r}")
    if p.is_dir() and (p / "log.mcap").is_file():
        p = p / "log.mcap"
    if not p.exists():
        raise ScenarioError(str(path), "", "no such file (expected a .csv, .mat or .mcap experiment)")
    kind = not_regular(p.stat())
    if kind is not None:
        raise ScenarioError(str(path), "", f"{kind}, not a file (expected a .csv, .mat or .mcap experiment)")
    suffix = p.suffix.lower()
    if suffix == ".csv":
        return _read_csv(p, columns or {}, angle_unit)
    if suffix == ".mat":
        return _read_mat(p, columns or {}, angle_unit)
    if suffix == ".mcap":
        return _read_mcap(p)
    raise ScenarioError(str(path), "", f"expected a .csv, .mat or .mcap file, got {suffix or 'no suffix'!r}")
