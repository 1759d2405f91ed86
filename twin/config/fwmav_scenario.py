"""Scenario files of the four-wing flapping-wing MAV (``plant.vehicle: fwmav``).

A flight: the vehicle's options (flapping wobble, dummy mass, the +-20 % perturbation,
onboard estimate, actuators), the attitude law, and the waypoints the outer loop flies
(take-off, hover, forward/backward, lateral). ``trials`` runs repeat the flight with the
seeds ``seed, seed + 1, ...``; ``perturbation.random`` draws each trial's three factors
uniformly within +-``spread`` from that seed. Degrees only at the edges (``_deg``).

Example::

    name: fwmav_hover
    duration: 30
    plant: {vehicle: fwmav, dummy_mass: {enabled: true}}
    controller: {law: pi_observer_smc, poles: fast}
    waypoints:
      - {t: 0, position: [0, 0, 1]}
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, NonNegativeFloat, PositiveFloat, model_validator

from twin.core.errors import KeyedError, ScenarioError
from twin.config.scenario import validated
from twin.core.strict import NameField, StrictModel
from twin.core.yaml_load import load_yaml

__all__ = ["FwmavScenario", "parse_fwmav_scenario", "load_fwmav_scenario", "is_fwmav", "derive"]


class DummyMassOptions(StrictModel):
    enabled: bool = False
    mass: PositiveFloat = Field(default=0.010, le=0.05)          # kg, printed 10 g
    length: PositiveFloat = Field(default=0.10, le=0.5)          # m, estimated
    initial_swing_deg: float = Field(default=10.0, ge=0.0, lt=90.0)
    azimuth_deg: float = Field(default=0.0, ge=-360.0, le=360.0)


class PerturbationOptions(StrictModel):
    """Factors on the body-x drag, the aerodynamic-centre position l1 and the control moment."""

    drag_x: float = Field(default=1.0, gt=0.0, le=3.0)
    cop: float = Field(default=1.0, gt=0.0, le=3.0)
    moment: float = Field(default=1.0, gt=0.0, le=3.0)
    random: bool = False
    spread: float = Field(default=0.2, ge=0.0, lt=1.0)

    @model_validator(mode="after")
    def _drawn_or_fixed(self) -> "PerturbationOptions":
        fixed = [k for k in ("drag_x", "cop", "moment") if getattr(self, k) != 1.0]
        if self.random and fixed:
            raise KeyedError(fixed[0], "random: true draws drag_x, cop and moment for each trial; expected no "
                                       "fixed factor beside it (or random: false)")
        return self


class EstimateOptions(StrictModel):
    angle_noise_deg: NonNegativeFloat = Field(default=0.1, le=10.0)
    rate_noise_deg_s: NonNegativeFloat = Field(default=1.0, le=100.0)
    latency_s: NonNegativeFloat = Field(default=0.0, le=0.2)          # s; 2 ms makes the fast set self-excite (docs)


class ActuatorOptions(StrictModel):
    servo_omega: PositiveFloat = Field(default=50.54, le=10000.0)   # rad/s, printed
    servo_zeta: PositiveFloat = Field(default=0.5, le=5.0)           # printed
    motor_tau: PositiveFloat = Field(default=0.02, le=1.0)           # s, estimated
    motor_delay: NonNegativeFloat = Field(default=0.028, le=0.5)     # s, printed
    notch: bool = True
    notch_q: PositiveFloat = Field(default=4.0, le=50.0)      # estimated


class FwmavPlantOptions(StrictModel):
    vehicle: Literal["fwmav"]
    flapping: bool = True
    dummy_mass: DummyMassOptions = DummyMassOptions()
    perturbation: PerturbationOptions = PerturbationOptions()
    estimate: EstimateOptions = EstimateOptions()
    actuators: ActuatorOptions = ActuatorOptions()


class AttitudeLawOptions(StrictModel):
    law: Literal["pi_observer_smc", "smc_barrier", "adaptive_sta", "pd"]
    observer: Literal["none", "p", "pi"] | None = None     # default: pi for pi_observer_smc, else none
    poles: Literal["nominal", "fast", "very_fast"] = "fast"
    lam: list[PositiveFloat] = Field(default=[5.0, 5.0], min_length=2, max_length=2)   # (pitch, roll) 1/s
    eps_deg_s: list[PositiveFloat] | None = Field(default=None, min_length=2, max_length=2)  # (pitch, roll)
    rate_hz: PositiveFloat = Field(default=500.0, le=10000.0)
    outer_rate_hz: PositiveFloat = Field(default=50.0, le=10000.0)
    backend: Literal["python", "compiled"] = "python"     # compiled: the whole flight in one C callback


class Waypoint(StrictModel):
    t: NonNegativeFloat
    position: list[float] = Field(min_length=3, max_length=3)      # m, MuJoCo world (x fwd, y left, z up)
    heading_deg: float = Field(default=0.0, ge=-360.0, le=360.0)


class FwmavScenario(StrictModel):
    name: NameField = "fwmav"
    description: str = ""
    duration: PositiveFloat = Field(le=600.0)
    timestep: PositiveFloat = Field(default=0.002, le=0.01)
    seed: int = Field(default=0, ge=0)
    trials: int = Field(default=1, ge=1, le=100)
    start: list[float] = Field(default=[0.0, 0.0, 0.05], min_length=3, max_length=3)
    target_filter_s: PositiveFloat = Field(default=0.8, le=10.0)
    plant: FwmavPlantOptions
    controller: AttitudeLawOptions
    waypoints: list[Waypoint] = Field(default_factory=lambda: [Waypoint(t=0.0, position=[0.0, 0.0, 1.0])],
                                      min_length=1)

    @model_validator(mode="after")
    def _check(self) -> "FwmavScenario":
        ratio = 1.0 / (self.controller.rate_hz * self.timestep)
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError(f"controller.rate_hz: expected 1/rate to be a whole number of timesteps "
                             f"({self.timestep} s), got {self.controller.rate_hz} Hz")
        times = [w.t for w in self.waypoints]
        if times != sorted(times) or times[0] != 0.0:
            raise ValueError("waypoints: expected times in increasing order from t = 0")
        return self


def is_fwmav(raw: object) -> bool:
    """Whether a YAML-loaded mapping asks for this vehicle (``plant.vehicle: fwmav``)."""
    return isinstance(raw, dict) and isinstance(raw.get("plant"), dict) and raw["plant"].get("vehicle") == "fwmav"


def parse_fwmav_scenario(raw: object, source: str = "<scenario>") -> FwmavScenario:
    """Validate a YAML-loaded mapping (raises ScenarioError: one line, file, key, expected)."""
    if not isinstance(raw, dict):
        raise ScenarioError(source, "", "expected a mapping of scenario keys at the top level")
    return validated(FwmavScenario, raw, source)


def load_fwmav_scenario(path: str | Path) -> FwmavScenario:
    return parse_fwmav_scenario(load_yaml(path), str(path))


def derive(sc: FwmavScenario, changes: dict[str, object], *, source: str | None = None) -> FwmavScenario:
    """A copy of ``sc`` with dotted keys replaced (``{"controller.poles": "very_fast"}``), validated
    again; errors name ``source`` (default: the scenario's name)."""
    source = source or sc.name
    raw = sc.model_dump()
    for dotted, value in changes.items():
        node = raw
        *path, last = dotted.split(".")
        for key in path:
            if not isinstance(node, dict) or key not in node:
                raise ScenarioError(source, dotted, "unknown key")
            node = node[key]
        if not isinstance(node, dict) or last not in node:
            raise ScenarioError(source, dotted, "unknown key")
        node[last] = value
    return parse_fwmav_scenario(raw, source)
