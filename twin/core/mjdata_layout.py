"""Byte offsets of the ``mjData`` fields the C callback reads, from the struct declarations the bindings ship.

``mujoco.introspect`` describes MuJoCo's public structs as its headers declare them
(field order and C types); :func:`field_offsets` lays ``mjData`` out by the C rules
(each field at the next multiple of its alignment, a struct aligned to its widest
member) -- what a C compiler does with ``mjdata.h``. No memory is scanned. The result
(and of ``mjModel.nuserdata`` and ``mjModel.actuator_biasprm``) is checked once per
process by :func:`checked_offsets`: a probe callback, run by ``mj_forward`` on a small
model, reads the words at those offsets, which must equal the addresses numpy reports
for the bindings' arrays (``.ctypes.data``) and the time.
"""

from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass

import mujoco

__all__ = ["FIELDS", "MjDataOffsets", "field_offsets", "checked_offsets"]

FIELDS = ("time", "qpos", "qvel", "act", "ctrl", "qfrc_applied", "xpos", "site_xpos", "userdata")
"""The fields the kernel's C callback uses (``time`` a double, the others pointers)."""

_PRIMITIVE = {"mjtNum": 8, "double": 8, "float": 4, "mjtSize": 8, "size_t": 8, "uintptr_t": 8, "uint64_t": 8, "int64_t": 8, "int": 4,
              "unsigned int": 4, "mjtBool": 1, "mjtByte": 1, "char": 1, "unsigned char": 1}


@dataclass(frozen=True)
class MjDataOffsets:
    """Byte offsets in ``mjData`` of :data:`FIELDS`."""

    time: int
    qpos: int
    qvel: int
    act: int
    ctrl: int
    qfrc_applied: int
    xpos: int
    site_xpos: int
    userdata: int
    model_nuserdata: int   # in mjModel
    model_actuator_biasprm: int   # in mjModel (a pointer): the rig's rotor bias callback reads it


def _size_align(t) -> tuple[int, int]:
    from mujoco.introspect import enums, structs

    kind = type(t).__name__
    if kind == "PointerType":
        return 8, 8
    if kind == "ArrayType":
        size, align = _size_align(t.inner_type)
        return size * math.prod(t.extents), align
    if kind == "AnonymousStructDecl":  # mjVisual's nested structs
        return _fields_layout(t.fields)[1:]
    if kind != "ValueType":
        raise TypeError(f"unexpected declaration {t!r}")
    if t.name in _PRIMITIVE:
        n = _PRIMITIVE[t.name]
        return n, n
    if t.name in enums.ENUMS:
        return 4, 4
    if t.name in structs.STRUCTS:
        return _struct_layout(t.name)[1:]
    raise TypeError(f"unknown C type {t.name!r}")


def _struct_layout(name: str, until: str | None = None) -> tuple[dict[str, int], int, int]:
    """(field -> byte offset, sizeof, alignof) of a struct of ``mujoco.introspect``; with
    ``until``, the offsets of the fields up to that one only."""
    from mujoco.introspect import structs

    return _fields_layout(structs.STRUCTS[name].fields, until)


def _fields_layout(fields, until: str | None = None) -> tuple[dict[str, int], int, int]:
    offsets, at, widest = {}, 0, 1
    for f in fields:
        size, align = _size_align(f.type)
        at = -(-at // align) * align
        offsets[f.name] = at
        if f.name == until:
            break
        at += size
        widest = max(widest, align)
    return offsets, -(-at // widest) * widest, widest


def field_offsets() -> MjDataOffsets:
    """The offsets of :data:`FIELDS` in ``mjData`` as declared (module docstring)."""
    offsets = _struct_layout("mjData")[0]
    return MjDataOffsets(**{name: offsets[name] for name in FIELDS},
                         model_nuserdata=_struct_layout("mjModel", until="nuserdata")[0]["nuserdata"],
                         model_actuator_biasprm=_struct_layout("mjModel", until="actuator_biasprm")[0][
                             "actuator_biasprm"])


_PROBE_XML = """<mujoco><worldbody><body><joint name="a"/><geom size=".1" mass="1"/><site name="s"/>
<body><joint name="b"/><geom size=".1" mass="1"/></body></body></worldbody>
<actuator><general joint="a" dyntype="filter" dynprm="0.1"/><general joint="b" dyntype="filter" dynprm="0.1"/>
</actuator><size nuserdata="3"/></mujoco>"""
_CHECKED: MjDataOffsets | None = None


def checked_offsets() -> MjDataOffsets:
    """:func:`field_offsets`, checked against the bindings once per process (module docstring).

    The probe is a ``ctypes`` callback (a Python function behind a C pointer, as MuJoCo
    calls any ``mjcb_control``): nothing to compile, so the check costs a millisecond.
    """
    global _CHECKED
    if _CHECKED is not None:
        return _CHECKED
    from twin.core.callback import control_callback

    off = field_offsets()
    got: list = []

    def probe(m: int, d: int) -> None:
        try:
            got[:] = ([ctypes.c_double.from_address(d + off.time).value]
                      + [ctypes.c_int64.from_address(d + getattr(off, name)).value for name in FIELDS[1:]]
                      + [ctypes.c_int64.from_address(m + off.model_nuserdata).value,
                         ctypes.c_int64.from_address(m + off.model_actuator_biasprm).value])
        except Exception as err:  # noqa: BLE001 - ctypes would print it and go on: report it below
            got[:] = [err]

    pointer = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)(probe)
    model = mujoco.MjModel.from_xml_string(_PROBE_XML)
    data = mujoco.MjData(model)
    data.time = 1234.5678125
    with control_callback(pointer):
        mujoco.mj_forward(model, data)
    expected = [data.time] + [getattr(data, name).ctypes.data for name in FIELDS[1:]] + [
        model.nuserdata, model.actuator_biasprm.ctypes.data]
    if len(got) != len(expected):
        raise RuntimeError(f"the mjData layout probe did not run ({got[0] if got else 'no call'}); "
                           "the compiled backend cannot run")
    names = [(f"mjData.{n}", getattr(off, n)) for n in FIELDS] + [
        ("mjModel.nuserdata", off.model_nuserdata), ("mjModel.actuator_biasprm", off.model_actuator_biasprm)]
    for (name, offset), value, want in zip(names, got, expected):
        if value != want:
            raise RuntimeError(f"{name}: the declared layout (mujoco.introspect) does not match this "
                               f"MuJoCo build (offset {offset}); the compiled backend cannot run")
    _CHECKED = off
    return off
