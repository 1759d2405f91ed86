"""Plant parameter sets of the Aero 2 twin, in one place.

Each set is a frozen :class:`PlantParams`. ``fellag2024`` (the default) is Table 1 of
Fellag & Belhocine, ICINCO 2024; numbers the paper does not give come from the vendor's
material, each with its source beside it. ``quanser_aero_rig`` is the rig-physics set
(``plant.rotor: rig``, twin/plant/rotor.py): rotor speed states, thrust and drag in
w|w| per rotor, the amplifier's current limit, Stribeck rotor friction and Coulomb friction
on both axes, from the vendor's figures and from figures measured on public open-loop data
of a real Quanser Aero (the notes above ``_RIG``). A scenario overrides any field by name (``plant.overrides``) without editing
XML, or loads a whole set from a YAML file (``plant.params: path.yaml``, as written by
``aero2-twin identify``); :func:`twin.plant.model.build_model` turns a set into an
``mjModel``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import yaml

from controllers.linear_model import LinearModel, aero2_linear_model
from twin.core.number_fields import check_number_fields

__all__ = ["PlantParams", "PARAMETER_SETS", "SET_ROTOR", "RIG_FIELDS", "get_params", "load_params_file",
           "params_to_yaml", "resolve_params", "GRAVITY", "RIG_PRIOR_SIGMA"]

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
        Cr: Rotor breakaway (static) friction, N m: the spin hinge's ``frictionloss``; the
            rotor stays put below Cr Rm / Km volts.
        Cr_slide: Rotor sliding friction at speed, N m (<= Cr): friction falls from Cr at rest
            to Cr_slide as exp(-(w / w_stribeck)^2) (a Stribeck curve).
        w_stribeck: Stribeck speed of that fall, rad/s.
        I_max: Amplifier current limit, A (0: none): the motor torque is Km clip(i, +-I_max).
        kT_fwd, kT_rev: Front-rotor thrust coefficient, forward / reverse spin, N s^2/rad^2
            (thrust = kT w|w|).
        kQ_fwd, kQ_rev: Front-rotor aerodynamic drag-torque coefficient, forward / reverse
            spin, N m s^2/rad^2 (drag = kQ w|w|, opposing the spin).
        back_kT_ratio, back_kQ_ratio: The back rotor's thrust and drag coefficients as
            multiples of the front rotor's (both spin directions).
    """

    # Table 1: the linear model of eq. (4)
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
    # the body, the motors' lag and the amplifier
    mass: float = 1.07
    tau_m: float = 0.155
    v_max: float = 24.0
    # rig physics (plant.rotor: rig): the joints' friction and range
    Cp: float = 0.0
    Cy: float = 0.0
    pitch_limit: float = 0.0
    J_roll: float = 0.0
    # rig physics: each rotor, its motor and the amplifier's current limit
    Jr: float = 3.84e-5
    rotor_mass: float = 0.01
    Km: float = 0.0356
    Rm: float = 8.4
    Dr: float = 0.0
    Cr: float = 0.00635
    Cr_slide: float = 0.00635
    w_stribeck: float = 40.0
    I_max: float = 0.0
    # rig physics: thrust and drag torque in w|w| of each rotor
    kT_fwd: float = 2.96e-6
    kT_rev: float = 2.96e-6
    kQ_fwd: float = 2.75e-7
    kQ_rev: float = 2.75e-7
    back_kT_ratio: float = 1.0
    back_kQ_ratio: float = 1.0

    def __post_init__(self) -> None:
        check_number_fields(self, positive=("Jp", "Jy", "mass", "Dt", "v_max", "Jr", "rotor_mass", "Km", "Rm",
                                            "w_stribeck"),
                            nonnegative=("Dp", "Dy", "Ksp", "tau_m", "Cp", "Cy", "pitch_limit", "J_roll", "Dr", "Cr",
                                         "kT_fwd", "kT_rev", "kQ_fwd", "kQ_rev"))
        if self.Cr_slide > self.Cr:
            raise ValueError(f"Cr_slide: expected at most the breakaway friction Cr = {self.Cr!r}, "
                             f"got {self.Cr_slide!r}")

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


RIG_FIELDS = ("Cp", "Cy", "pitch_limit", "J_roll", "Jr", "rotor_mass", "Km", "Rm", "Dr", "Cr", "Cr_slide",
              "w_stribeck", "I_max", "kT_fwd", "kT_rev", "kQ_fwd", "kQ_rev", "back_kT_ratio", "back_kQ_ratio")
"""The fields of the rig physics (see :class:`PlantParams`)."""

# The rig set (models/README.md, "Rig mode", has the provenance table). Sources:
# [M] Quanser Aero 2 User Manual, system parameters: Rm 8.4 Ohm, kt = km 0.042 N m/A, motor
#     rotor inertia 4.0e-6 kg m^2, 3050 rpm and 0.54 A at 18 V nominal, amplifier 2 A peak.
# [Q] Quanser's public parameter files, quanser/Quanser_Academic_Resources,
#     5_research/aero2/simulink/2dof_heli_PD/aero2_parameters*.m (Table 1's identified set).
# [R] measured on public open-loop data of a real Quanser Aero (the training experiments
#     only: motor-speed steps, yaw coast-downs, the static thrust table; no figure of the
#     held-out two-motor step test enters): steady rotor speed 12 / 40 / 102 / 183 rad/s at
#     1 / 2 / 5 / 10 V, spin-up time constant 0.154 s, yaw coast-downs 0.20-0.23 rad/s^2
#     plus 0.02-0.06 1/s x rate, static thrust kT about 1.5e-6 N s^2, Ksp 0.040 N m/rad.
# Derivations:
# * Km, Rm, I_max from [M]. The steady rotor load Km (V - Km w) / Rm at the four [R] speeds
#   is 2.48 / 1.60 / 3.58 / 11.57 mN m: it falls from 1 to 2 V, so the friction is a Stribeck
#   curve. Cr + (Cr_slide - Cr)(1 - exp(-(w/w_s)^2)) + kQ w^2 fitted to the four points
#   (within 0.3 %) gives Cr 2.64e-3 N m (breakaway: the rotor sticks below 0.53 V),
#   Cr_slide 0, w_s 41.6 rad/s, kQ_fwd 3.44e-7 N m s^2 with Dr = 0 (steady speeds give the
#   total load only: the split between aerodynamic drag kQ, which reaches the body, and
#   bearing loss Dr, which does not, needs yaw data; kQ here is its upper bound). Check
#   against a figure not fitted: 290 rad/s at 18 V, against [M]'s 319 rad/s (3050 rpm).
# * Jr 4.53e-5 kg m^2 (motor rotor 4.0e-6 [M] plus the propeller): a 0 -> 10 V step of
#   this model reaches 63 % of its speed in the measured 0.154 s [R]. Check against a figure
#   not fitted: spin-down to 10 % takes 0.40 s, against about 0.41 s measured [R].
# * kT_fwd 1.5e-6 [R] (10 V: 50 mN of thrust, 0.21 rad of static pitch with Ksp 0.040).
# * back_kT_ratio 1.90 from [Q]: Kyy / Kpp = 0.0061 / 0.00321 (the rotors' thrust gains
#   differ there by about 2x). back_kQ_ratio 1: [Q]'s Kpy / |Kyp| = 0.43 would make the back
#   rotor spin at 207 rad/s at 10 V, against the 183 rad/s measured on both rotors [R].
# * Cy = Jy 0.21 rad/s^2 = 5.0e-3 N m and Dy = Jy 0.04 1/s = 9.5e-4 N m s [R] (midpoints).
# * Cp 1.5e-3 N m: an estimate (no pitch coast-down figure); Dp, Jp, Jy as Table 1 [Q].
# * Reverse coefficients equal to the forward ones (no source: negative volts free them).
# * Kpp .. Kyy, tau_m: the rig physics linearised at 10 V (183 rad/s): the design model a
#   controller gets (rig mode itself does not use them).
_W10 = 183.0  # rad/s at 10 V [R]
_KM, _RM, _KQ, _KT = 0.042, 8.4, 3.44e-7, 1.5e-6
_BACK_KT, _BACK_KQ = 0.0061 / 0.00321, 1.0
_RIG = dict(Ksp=0.040, Dp=0.0020, Dy=0.0238 * 0.04, Cp=0.0015, Cy=0.0238 * 0.21, tau_m=0.154, v_max=24.0,
            Km=_KM, Rm=_RM, I_max=2.0, Jr=4.53e-5, Dr=0.0,
            Cr=2.64e-3, Cr_slide=0.0, w_stribeck=41.6,
            kT_fwd=_KT, kT_rev=_KT, kQ_fwd=_KQ, kQ_rev=_KQ, back_kT_ratio=_BACK_KT, back_kQ_ratio=_BACK_KQ,
            Kpp=_KT * _W10**2 / 10.0, Kyy=_BACK_KT * _KT * _W10**2 / 10.0,
            Kyp=-_KQ * _W10**2 / (10.0 * 0.1674), Kpy=_BACK_KQ * _KQ * _W10**2 / (10.0 * 0.1674))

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

RIG_PRIOR_SIGMA: dict[str, float] = {
    "Jp": 0.05, "Jy": 0.05,                    # [Q] Table 1; only ratios to them are identifiable
    "Km": 0.05, "Rm": 0.1, "I_max": 0.1,       # [M]
    "Jr": 0.2,                                 # [R] time constant 0.154 s, the propeller's share
    "Cr": 0.3, "w_stribeck": 0.3,              # [R] a four-point fit
    "kT_fwd": 0.2, "kQ_fwd": 0.3,              # [R] thrust table; kQ an upper bound (see Dr)
    "kT_rev": 0.5, "kQ_rev": 0.5,              # no source: as forward
    "back_kT_ratio": 0.4, "back_kQ_ratio": 0.4,  # [Q] / [R], the rotors' gains disagree there
    "Ksp": 0.1, "Dp": 0.5, "Cp": 0.7,          # [R] free decay; Dp from [Q]; Cp an estimate
    "Dy": 0.5, "Cy": 0.2,                      # [R] coast-downs (ranges 0.02-0.06 and 0.20-0.23)
}
"""The stated uncertainty of the rig set: 1-sigma of the natural log of each multiplier
(0.1: about +-10 %), the Gaussian prior of ``aero2-twin identify``."""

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
