"""Parametric model error: the twin's plant draws its parameters, the controller keeps the nominal ones.

``plant.uncertainty: {percent: 20, parameters: [Dp, Dy, Ksp, Kpp, Kyy, Jp, Jy, tau_m]}``
multiplies each named parameter of the resolved parameter set by an independent factor
``1 + U(-percent, +percent) / 100`` (uniform), drawn from the scenario seed (its own
stream of a ``numpy.random.SeedSequence``, so the draw does not depend on the noise
settings, and the same seed gives the same plant). Park, Kim & Suk perturbs drag, aerodynamic
centre and control-moment magnitude by +-20 %; the Aero 2 counterparts are the damping,
stiffness, thrust/cross gains, inertias and the motor lag. In rig mode (``plant.rotor:
rig``) the forces come from the rig parameters instead: name them, e.g.
``parameters: [Cp, Cy, Jr, Km, kT_fwd, kQ_fwd]`` (Coulomb friction, rotor inertia, motor
constant, thrust and drag coefficients).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydantic import Field, model_validator

from twin.core.strict import StrictModel
from twin.plant.params import PlantParams

__all__ = ["UncertaintyConfig", "PERTURBABLE", "draw_factors", "perturb", "perturbed_params", "stream"]

PERTURBABLE = ("Jp", "Jy", "Dp", "Dy", "Ksp", "Kpp", "Kpy", "Kyp", "Kyy", "Dt", "mass", "tau_m",
               "Cp", "Cy", "Jr", "Km", "Rm", "Dr", "Cr", "kT_fwd", "kT_rev", "kQ_fwd", "kQ_rev")
"""Parameters a scenario may perturb (the amplifier limit is not model error); the names
after ``tau_m`` are the rig set's (``plant.rotor: rig``, twin/plant/params.py RIG_FIELDS).
New names go at the end: each name's draw is its position's, so older draws stay."""

STREAM_UNCERTAINTY, STREAM_RATE_NOISE, STREAM_DUMMY_MASS = 1, 2, 3
"""Spawn keys of the independent random streams derived from a scenario seed."""


def stream(seed: int, key: int) -> np.random.Generator:
    """The Generator of one named stream of ``seed``."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(key,)))


class UncertaintyConfig(StrictModel):
    percent: float = Field(default=20.0, ge=0.0, lt=100.0)
    parameters: list[str] = Field(default_factory=lambda: ["Dp", "Dy", "Ksp", "Kpp", "Kpy", "Kyp", "Kyy",
                                                           "Jp", "Jy", "tau_m"], min_length=1)

    @model_validator(mode="after")
    def _check(self) -> "UncertaintyConfig":
        for name in self.parameters:
            if name not in PERTURBABLE:
                raise ValueError(f"parameters: expected names among {list(PERTURBABLE)}, got {name!r}")
        if len(set(self.parameters)) != len(self.parameters):
            raise ValueError("parameters: expected each name once")
        return self


def draw_factors(cfg: UncertaintyConfig, seed: int) -> dict[str, float]:
    """name -> factor in [1 - p, 1 + p] (p = percent / 100), reproducible from ``seed``."""
    rng = stream(seed, STREAM_UNCERTAINTY)
    p = cfg.percent / 100.0
    draws = rng.uniform(-p, p, size=len(PERTURBABLE))  # one draw per perturbable name: order-stable
    return {name: float(1.0 + draws[PERTURBABLE.index(name)]) for name in cfg.parameters}


def perturb(params: PlantParams, factors: dict[str, float]) -> PlantParams:
    """``params`` with each named field multiplied by its factor."""
    return dataclasses.replace(params, **{k: getattr(params, k) * f for k, f in factors.items()})


def perturbed_params(nominal: PlantParams, cfg: UncertaintyConfig | None,
                     seed: int) -> tuple[PlantParams, dict[str, float]]:
    """(the simulated parameters, the factors drawn): the one uncertainty draw of a run
    (every backend and the comparison tables call this); no ``cfg``: the nominal set."""
    factors = draw_factors(cfg, seed) if cfg else {}
    return perturb(nominal, factors), factors
