"""The signal channels of a log: which recording column goes to which topic and field, with
its unit, and the JSON schema of each topic (units in each field's description).

======================  =========================================================
topic                   fields (SI units: rad, rad/s, V, N m)
======================  =========================================================
``/aero2/state``        true ``pitch, yaw, pitch_rate, yaw_rate``
``/aero2/measurement``  encoder ``pitch, yaw`` (and measured rates for laws that take them)
``/aero2/estimate``     the observer's ``pitch, yaw, pitch_rate, yaw_rate``
``/aero2/reference``    ``pitch, yaw`` and their rates and accelerations
``/aero2/control``      commanded, applied (saturated) volts and motor lag states
``/aero2/controller``   the law's other signals (phi, P, v, gains ... per axis)
``/aero2/disturbance``  ``voltage_pitch, voltage_yaw, torque_pitch, torque_yaw``
``/aero2/dummy_mass``   the dummy mass's world ``x, y, z`` (m), ``swing`` from the
                        vertical (rad) and its ball joint's quaternion ``qw, qx, qy,
                        qz``; only with ``plant.dummy_mass``
``/aero2/rotor``        rotor speeds ``front_speed, back_speed`` (rad/s); rig mode only
``/aero2/measured``     a measurement replayed by ``aero2-twin replay``: any of ``pitch,
                        yaw`` (rad), their rates, rotor speeds; replay logs only
======================  =========================================================

Every message also carries ``t`` (s). A non-finite value (JSON has none) is ``null``.
"""

from __future__ import annotations

import json

__all__ = ["TOPICS", "OPTIONAL_TOPICS", "topic_columns", "unit_of", "signal_schema", "schema_name"]

TOPICS = ("/aero2/state", "/aero2/measurement", "/aero2/estimate", "/aero2/reference",
          "/aero2/control", "/aero2/controller", "/aero2/disturbance")
OPTIONAL_TOPICS = ("/aero2/dummy_mass", "/aero2/rotor", "/aero2/measured")
"""Written only when the recording has their columns."""

_VOLT_GROUPS = ("u_cmd", "u_applied", "act", "u_actuator")


def topic_columns(columns: tuple[str, ...]) -> dict[str, dict[str, str]]:
    """topic -> {message field: recording column} for a recording's columns (every topic of
    :data:`TOPICS` and :data:`OPTIONAL_TOPICS`, possibly empty)."""
    out: dict[str, dict[str, str]] = {t: {} for t in TOPICS + OPTIONAL_TOPICS}
    for col in columns:
        if col == "t":
            continue
        group, _, rest = col.partition(".")
        if group == "state":
            out["/aero2/state"][rest] = col
        elif group == "meas":
            out["/aero2/measurement"][rest] = col
        elif group == "ref":
            out["/aero2/reference"][rest] = col
        elif group in _VOLT_GROUPS:
            out["/aero2/control"][f"{group}_{rest}"] = col
        elif group == "dist":
            out["/aero2/disturbance"][rest] = col
        elif group == "dummy":
            out["/aero2/dummy_mass"][rest] = col
        elif group in ("rotor", "measured"):
            out[f"/aero2/{group}"][rest] = col
        elif group == "ctrl":
            if rest.startswith("xhat."):
                out["/aero2/estimate"][rest[len("xhat."):]] = col
            else:
                out["/aero2/controller"][rest.replace(".", "_")] = col
        else:
            raise ValueError(f"column {col!r} has no topic")
    return out


def unit_of(column: str) -> str:
    """The SI unit of a recording column ("" for a dimensionless one, ``law-specific`` for a
    controller signal other than the observer's estimates)."""
    group, _, rest = column.partition(".")
    if column == "t":
        return "s"
    if group in _VOLT_GROUPS:
        return "V"
    if group == "dist":
        return "V" if rest.startswith("voltage") else "N m"
    if group == "dummy":
        return "m" if rest in ("x", "y", "z") else "rad" if rest == "swing" else ""
    if group == "ctrl" and not rest.startswith("xhat."):
        return "law-specific"
    name = rest.rsplit(".", 1)[-1]
    if name.endswith("_accel"):
        return "rad/s^2"
    if name.endswith(("_rate", "_speed")):
        return "rad/s"
    if name in ("pitch", "yaw"):
        return "rad"
    return ""


def schema_name(topic: str) -> str:
    """``/aero2/state`` -> ``aero2.state``."""
    return topic.strip("/").replace("/", ".")


def signal_schema(topic: str, fields: dict[str, str]) -> bytes:
    """The JSON schema of a signal topic: ``t`` (s) and one number (or null) per field, its
    recording column and unit in the description; no other keys."""
    props = {"t": {"type": "number", "description": "time since the start of the run [s]"}}
    for name, col in fields.items():
        unit = unit_of(col)
        props[name] = {"type": ["number", "null"],
                       "description": f"{col} [{unit}]" if unit else f"{col} [1]"}
    return json.dumps({"$schema": "https://json-schema.org/draft/2020-12/schema", "title": schema_name(topic),
                       "type": "object", "properties": props, "required": list(props),
                       "additionalProperties": False}, separators=(",", ":")).encode()
