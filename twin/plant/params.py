"""Plant parameter sets of the Aero 2 twin, in one place.

Each set is a frozen :class:`PlantParams`. ``fellag2024`` (the default) is Table 1 of
Fellag & Belhocine, ICINCO 2024; numbers the paper does not give come from the vendor's
material, each with its source beside it. ``quanser_aero_rig`` is the rig-physics set
(``plant.rotor: rig``, twin/plant/rotor.py): rotor speed states, thrust and drag in
w|w|, Coulomb friction, built from the facts measured on a real Aero (DESIGN.md, "The
real rig"). A scenario overrides any field by name (``plant.overrides``) without editing
XML, or loads a whole set from a YAML file (``plant.params: path.yaml``, as written by
``aero2-twin identify``); :func:`twin.plant.model.build_model` turns a set into an
``mjModel``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import yaml

from controllers.linear_model import LinearModel, aero2_linear_model

__all__ = ["PlantParams", "PARAMETER_SETS", "SET_ROTOR", "RIG_FIELDS", "get_params", "load_params_file",
           "params_to_yaml", "resolve_params", "GRAVITY"]

GRAVITY = 9.81
"""Gravitational acceleration used by the model, m/s^2 (MuJoCo's default magnitude)."""


@dataclass(frozen=True)
class PlantParams:
    """Physical parameters of the Aero 2 (SI units).

    Attributes:
        Jp: Inertia about the pitch axis, kg m^2 (Table 1).
        Jy: Inertia about the yaw axis at pitch 0, kg m^2 (Table 1).
        Dp: Pitch viscous damping, N m s/rad (Table 1).
        Dy: Yaw viscous damping, N m s/rad (Table 1).
        Ksp: Pitch stiffness, N m/rad (Table 1).
        Kpp: Front-rotor thrust gain, N/V (Table 1).
        Kpy: Back-rotor cross gain onto pitch, N/V (Table 1).
        Kyp: Front-rotor cross gain onto yaw, N/V (Table 1).
        Kyy: Back-rotor thrust gain, N/V (Table 1).
        Dt: Distance pivot to rotor centre, m (Table 1).
        mass: Moving body mass, kg (vendor: 1.07 kg).
        tau_m: Motor (rotor speed) time constant, s. Independent identification of the
            Aero 2 motor found 0.15-0.16 s; the midpoint 0.155 s is the default.
        v_max: Amplifier limit, V (vendor: +-24 V maximum, +-18 V recommended).

    Rig-physics fields (used by ``plant.rotor: rig`` only; Table 1 mode ignores them but the
    three marked * which default to "off"):

        Cp*: Pitch Coulomb friction (joint ``frictionloss``), N m.
        Cy*: Yaw Coulomb friction (joint ``frictionloss``), N m.
        pitch_limit*: Mechanical pitch range +-pitch_limit, rad (0: none).
        J_roll: Roll inertia of the arm about its long axis, kg m^2 (0: the Table-1 mode's
            legacy rule, see twin/plant/model.py).
        Jr: Rotor (motor rotor + propeller) inertia about its spin axis, kg m^2.
        rotor_mass: Mass of each spinning rotor, kg (part of ``mass``).
        Km: Motor torque constant = back-EMF constant, N m/A = V s/rad.
        Rm: Motor armature resistance, Ohm.
        Dr: Rotor viscous friction, N m s/rad.
        Cr: Rotor Coulomb friction (stiction: the dead zone below Cr Rm / Km volts), N m.
        kT_fwd, kT_rev: Thrust coefficient, forward / reverse spin, N s^2/rad^2
            (thrust = kT w|w|).
        kQ_fwd, kQ_rev: Aerodynamic drag-torque coefficient, forward / reverse spin,
            N m s^2/rad^2 (drag = kQ w|w|, opposing the spin).
    """

    Jp: float = 0.0232
    Jy: float = 0.0238
    Dp: float = 0.0020
    Dy: float = 0.0019
    Ksp: float = 0.0074
    Kpp: float = 0.0032
    Kpy: float = 0.0014
    Kyp: float = -0.0032
    Kyy: float = 0.0061
    Dt: float = 0.1674
    mass: float = 1.07
    tau_m: float = 0.155
    v_max: float = 24.0
    Cp: float = 0.0
    Cy: float = 0.0
    pitch_limit: float = 0.0
    J_roll: float = 0.0
    Jr: float = 3.84e-5
    rotor_mass: float = 0.01
    Km: float = 0.0356
    Rm: float = 8.4
    Dr: float = 0.0
    Cr: float = 0.00635
    kT_fwd: float = 2.96e-6
    kT_rev: float = 2.96e-6
    kQ_fwd: float = 2.75e-7
    kQ_rev: float = 2.75e-7

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if not math.isfinite(value):
                raise ValueError(f"{f.name}: expected a finite number, got {value!r}")
        for name in ("Jp", "Jy", "mass", "Dt", "v_max"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name}: expected a positive number, got {getattr(self, name)!r}")
        for name in ("Jr", "rotor_mass", "Km", "Rm"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name}: expected a positive number, got {getattr(self, name)!r}")
        for name in ("Dp", "Dy", "Ksp", "tau_m", "Cp", "Cy", "pitch_limit", "J_roll", "Dr", "Cr",
                     "kT_fwd", "kT_rev", "kQ_fwd", "kQ_rev"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name}: expected a number >= 0, got {getattr(self, name)!r}")

    def com_offset(self) -> float:
        """Centre-of-mass distance below the pitch axis, m, such that m g l = Ksp."""
        return self.Ksp / (self.mass * GRAVITY)

    def linear_model(self) -> LinearModel:
        """The eq. (3)-(4) matrices of this parameter set."""
        return aero2_linear_model(
            Jp=self.Jp, Jy=self.Jy, Dp=self.Dp, Dy=self.Dy, Ksp=self.Ksp,
            Kpp=self.Kpp, Kpy=self.Kpy, Kyp=self.Kyp, Kyy=self.Kyy, Dt=self.Dt,
        )

    def replace(self, **overrides: float) -> "PlantParams":
        """A copy with named fields replaced (unknown names raise ``KeyError``)."""
        names = {f.name for f in dataclasses.fields(self)}
        for key in overrides:
            if key not in names:
                raise KeyError(key)
        return dataclasses.replace(self, **overrides)


RIG_FIELDS = ("Cp", "Cy", "pitch_limit", "J_roll", "Jr", "rotor_mass", "Km", "Rm", "Dr", "Cr",
              "kT_fwd", "kT_rev", "kQ_fwd", "kQ_rev")
"""The fields of the rig physics (see :class:`PlantParams`)."""

# The rig set, from the open-loop measurements of a real Aero (DESIGN.md, "The real rig"):
# * rotor: Rm 8.4 Ohm (the armature resistance Quanser gives for its small coreless DC motors,
#   e.g. the QUBE-Servo 2's; not checked for the Aero: only Km/Rm and Km^2/Rm enter); Km and kQ so
#   that the steady speed is 180 rad/s at 10 V and 300 rad/s at 18 V with the dead zone
#   at 1.5 V (Cr = 1.5 Km / Rm): (Km/Rm)(V - 1.5) = (Km^2/Rm) w + kQ w^2 at both points
#   gives Km = 0.0356 V s/rad, kQ = 2.75e-7 N m s^2; Jr so that the speed time constant
#   at 180 rad/s, Jr / (Km^2/Rm + 2 kQ w), is the measured 0.154 s: Jr = 3.84e-5 kg m^2.
# * thrust: kT so that the linear gain at 10 V is 3x Table 1's Kpp ("Kpp about 3x
#   larger"): kT (180 rad/s)^2 = 3 * 0.0032 N/V * 10 V -> kT = 2.96e-6 N s^2.
# * pitch stiffness 0.040 N m/rad (measured); Coulomb friction on pitch and yaw and the
#   yaw damping are estimates consistent with the constant-step decay and the dead stops
#   seen in the data (not measured values: identify them on your rig); inertias as Table 1
#   (only ratios to the inertias are identifiable from angle data).
# * reverse coefficients equal to forward ones (no reverse data: identify them).
# * Kpp .. Kyy, tau_m: the rig physics linearised at 10 V (the design model a controller gets;
#   rig mode itself does not use them): thrust kT w^2 / 10 V = 0.00959 N/V, drag
#   kQ w^2 / (10 V Dt) = 0.00532 N/V, tau_m the measured 0.154 s.
_W10 = 180.0  # rad/s at 10 V
_RIG = dict(Ksp=0.040, Dp=0.0020, Dy=0.012, Cp=0.0015, Cy=0.004, tau_m=0.154, v_max=24.0,
            Kpp=2.96e-6 * _W10**2 / 10.0, Kyy=2.96e-6 * _W10**2 / 10.0,
            Kyp=-2.75e-7 * _W10**2 / (10.0 * 0.1674), Kpy=2.75e-7 * _W10**2 / (10.0 * 0.1674))

PARAMETER_SETS: dict[str, PlantParams] = {
    # Table 1 of Fellag & Belhocine (2024); mass, tau_m, limits and encoders as above.
    "fellag2024": PlantParams(),
    # Vendor-geometry variant: the centre of mass 2.42 mm below the axis given in the
    # vendor's material (so Ksp = m g l = 1.07 * 9.81 * 0.00242 N m/rad) and the vendor's
    # 0.168 m thrust arm; the remaining numbers as Table 1.
    "quanser_vendor": PlantParams(Ksp=1.07 * GRAVITY * 0.00242, Dt=0.168),
    # The rig-physics set (plant.rotor: rig): see the notes above _RIG.
    "quanser_aero_rig": PlantParams(**_RIG),
}

SET_ROTOR: dict[str, str] = {"quanser_aero_rig": "rig"}
"""The rotor model a set is meant for (``plant.rotor`` when a scenario does not say); the
sets not named here are Table 1 sets (``table1``)."""


def params_to_yaml(params: PlantParams, *, rotor: str, name: str, source: str = "") -> str:
    """A parameter-set file: ``name``, ``rotor`` (table1 | rig), ``source`` and every field."""
    body = {"name": name, "rotor": rotor, "source": source,
            "params": {f.name: float(getattr(params, f.name)) for f in dataclasses.fields(params)}}
    return yaml.safe_dump(body, sort_keys=False)


def load_params_file(path: str | Path) -> tuple[PlantParams, str]:
    """Read a parameter-set YAML file (:func:`params_to_yaml`): the set and its rotor model.

    Raises:
        ValueError: one line naming the file and what was expected.
    """
    from twin.core.yaml_load import load_yaml  # the input loader (size, special files, aliases)

    path = Path(path)
    raw = load_yaml(path)  # a ScenarioError (a ValueError), one line
    if not isinstance(raw, dict) or not isinstance(raw.get("params"), dict):
        raise ValueError(f"{path}: expected a mapping with a 'params' mapping of PlantParams fields")
    rotor = raw.get("rotor", "table1")
    if rotor not in ("table1", "rig"):
        raise ValueError(f"{path}: rotor: expected table1 or rig, got {rotor!r}")
    names = {f.name for f in dataclasses.fields(PlantParams)}
    values = {}
    for key, value in raw["params"].items():
        if key not in names:
            raise ValueError(f"{path}: params.{key}: expected a parameter name, one of {sorted(names)}")
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{path}: params.{key}: expected a number, got {value!r}")
        values[key] = float(value)
    try:
        return PlantParams(**values), rotor
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None


@lru_cache(maxsize=32)
def _load_cached(path: str, stamp: int) -> tuple[PlantParams, str]:
    return load_params_file(path)


def resolve_params(name_or_path: str) -> tuple[PlantParams, str]:
    """A set by name (:data:`PARAMETER_SETS`) or a parameter file (``*.yaml``/``*.yml``):
    the set and its rotor model. Raises ``ValueError`` (one line) for neither."""
    if name_or_path in PARAMETER_SETS:
        return PARAMETER_SETS[name_or_path], SET_ROTOR.get(name_or_path, "table1")
    if name_or_path.endswith((".yaml", ".yml")):
        path = Path(name_or_path)
        try:
            stamp = path.stat().st_mtime_ns
        except OSError:
            raise ValueError(f"{name_or_path}: parameter file not found") from None
        return _load_cached(str(path.resolve()), stamp)
    raise ValueError(f"expected a parameter set, one of {sorted(PARAMETER_SETS)}, or a parameter "
                     f"file *.yaml, got {name_or_path!r}")


def get_params(name: str) -> PlantParams:
    """Look up a parameter set by name (``KeyError`` lists the known names)."""
    try:
        return PARAMETER_SETS[name]
    except KeyError:
        raise KeyError(f"unknown parameter set {name!r}; known: {sorted(PARAMETER_SETS)}") from None
