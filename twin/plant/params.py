"""Plant parameter sets of the Aero 2 twin, in one place.

Each set is a frozen :class:`PlantParams`. ``fellag2024`` (the default) is Table 1 of
Fellag & Belhocine, ICINCO 2024; numbers the paper does not give come from the vendor's
material, each with its source beside it. A scenario overrides any field by name
(``plant.overrides``) without editing XML; :func:`twin.plant.model.build_model` turns a set
into an ``mjModel``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from controllers.linear_model import LinearModel, aero2_linear_model

__all__ = ["PlantParams", "PARAMETER_SETS", "get_params", "GRAVITY"]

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

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if not math.isfinite(value):
                raise ValueError(f"{f.name}: expected a finite number, got {value!r}")
        for name in ("Jp", "Jy", "mass", "Dt", "v_max"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name}: expected a positive number, got {getattr(self, name)!r}")
        for name in ("Dp", "Dy", "Ksp", "tau_m"):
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


PARAMETER_SETS: dict[str, PlantParams] = {
    # Table 1 of Fellag & Belhocine (2024); mass, tau_m, limits and encoders as above.
    "fellag2024": PlantParams(),
    # Vendor-geometry variant: the centre of mass 2.42 mm below the axis given in the
    # vendor's material (so Ksp = m g l = 1.07 * 9.81 * 0.00242 N m/rad) and the vendor's
    # 0.168 m thrust arm; the remaining numbers as Table 1.
    "quanser_vendor": PlantParams(Ksp=1.07 * GRAVITY * 0.00242, Dt=0.168),
}


def get_params(name: str) -> PlantParams:
    """Look up a parameter set by name (``KeyError`` lists the known names)."""
    try:
        return PARAMETER_SETS[name]
    except KeyError:
        raise KeyError(f"unknown parameter set {name!r}; known: {sorted(PARAMETER_SETS)}") from None
