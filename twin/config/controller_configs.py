"""Scenario ``controller`` sections: one validated config per law, and the factory.

Each config is a pydantic model with ``type`` as its tag; ``build(model, period, v_max)``
returns a :class:`controllers.base.Controller`. A new law adds a config class here and
its name to :data:`ControllerConfig`.
"""

from __future__ import annotations

from typing import Annotated, ClassVar, Literal, Union

import numpy as np
from pydantic import Field, NonNegativeFloat, PositiveFloat, field_validator, model_validator

from twin.core.strict import StrictModel, from_mapping
from controllers.base import Controller
from controllers.linear_model import LinearModel
from controllers.adaptive_sta import AdaptiveStaAxis, AdaptiveStaGains
from controllers.axis_law import AxisLawController
from controllers.pd import PDAxis, PDGains
from controllers.pi_observer import axis_poles
from controllers.smc_barrier import BarrierGains, BarrierSMCAxis
from controllers.pi_observer_smc import pi_observer_smc
from controllers.sta import StaAxis, StaGains
from controllers.sta3 import PAPER_GAINS, Sta3Controller, Sta3Gains
from controllers import open_loop as ol

__all__ = ["StrictModel", "ControllerConfigBase", "Sta3Config", "ControllerConfig",
           "PDConfig", "SmcBarrierConfig", "StaConfig", "AdaptiveStaConfig", "PiObserverSmcConfig",
           "OpenLoopConfig", "OPEN_LOOP_LIMIT_V", "PolicyConfig"]

Sta3GainsField = from_mapping(Sta3Gains)
PDGainsField = from_mapping(PDGains)
BarrierGainsField = from_mapping(BarrierGains)
StaGainsField = from_mapping(StaGains)
AdaptiveStaGainsField = from_mapping(AdaptiveStaGains)
"""Each law's gains are its controllers/ dataclass, validated from the file's mapping (one default, one check)."""


class ControllerConfigBase(StrictModel):
    """Settings every law shares.

    Attributes:
        rate: controller rate, Hz; the period 1/rate must be a multiple of the physics step.
        sliding_epsilon: per-axis band (pitch, yaw) of the sliding variable that counts as
            "reached" in the metrics and tests (units of the law's sliding variable).
        voltage_map: ``full`` (invert B's input block, cancel A's known terms) or
            ``decoupled`` (Fellag & Belhocine's per-axis design: diagonal gains only), see
            controllers/voltage_map.py.
    """

    rate: PositiveFloat = 1000.0
    sliding_epsilon: list[PositiveFloat] = Field(default=[0.02, 0.02], min_length=2, max_length=2)
    backend: Literal["python", "compiled"] = "python"  # compiled: twin/sim/compiled.py (every law)
    voltage_map: Literal["full", "decoupled"] = "full"


class Sta3Config(ControllerConfigBase):
    """Luenberger observer + 3-STA (Fellag & Belhocine 2024); defaults are Table 2."""

    type: Literal["sta3"]
    pitch: Sta3GainsField = PAPER_GAINS["pitch"]
    yaw: Sta3GainsField = PAPER_GAINS["yaw"]
    observer_poles: list[Annotated[float, Field(lt=0)]] = Field(
        default=[-20.0, -21.0, -22.0, -23.0], min_length=4, max_length=4)
    initial_estimate: list[float] = Field(default=[0.0, 0.0, 0.0, 0.0], min_length=4, max_length=4)

    def build(self, model: LinearModel, period: float, v_max: float) -> Controller:
        return Sta3Controller(model, pitch=self.pitch, yaw=self.yaw,
                              observer_poles=self.observer_poles, period=period, v_max=v_max,
                              x0=self.initial_estimate, voltage_map=self.voltage_map)


# ---- Park, Kim & Suk's laws: per-axis laws in the frame of controllers/axis_law.py --

PoleSpec = Union[Literal["nominal", "fast", "very_fast"], list[Annotated[float, Field(lt=0)]]]
"""A named set of controllers.pi_observer.POLE_SETS or the per-axis poles (3 for pi, 2 for p)."""


class _AxisLawConfig(ControllerConfigBase):
    """Fields shared by the per-axis laws: the state source and its observer poles.

    Attributes:
        observer: ``none`` (measured angles and rates; the rates carry
            ``plant.sensors.rate_noise_std_deg_s``), ``p`` or ``pi`` (per-axis observers of
            controllers/pi_observer.py, fed with the clipped command).
        poles: per-axis observer poles (a set name or a list), see controllers/pi_observer.py.
        initial_estimate: initial observer state [theta, psi, theta', psi'] (rad, rad/s).
    """

    observer: Literal["none", "p", "pi"] = "none"
    poles: PoleSpec = "fast"
    initial_estimate: list[float] = Field(default=[0.0, 0.0, 0.0, 0.0], min_length=4, max_length=4)

    @model_validator(mode="after")
    def _check_poles(self):
        if self.observer != "none":
            try:
                axis_poles(self.poles, integral=self.observer == "pi")
            except ValueError as err:
                raise ValueError(f"poles: {err}") from None
        return self

    axis_law: ClassVar[type]
    """The per-axis law (controllers/*.py) built from each axis's gains, one per axis."""

    def build(self, model: LinearModel, period: float, v_max: float) -> Controller:
        laws = [self.axis_law(g) for g in (self.pitch, self.yaw)]
        return AxisLawController(model, laws, observer=self.observer, poles=self.poles,
                                 h_feedback=False, period=period, v_max=v_max,
                                 x0=self.initial_estimate, voltage_map=self.voltage_map)


class PDConfig(_AxisLawConfig):
    """PD baseline of Park, Kim & Suk (controllers/pd.py)."""

    type: Literal["pd"]
    pitch: PDGainsField = PDGains(kp=2.25, kd=3.0)
    yaw: PDGainsField = PDGains(kp=2.25, kd=3.0)
    axis_law: ClassVar[type] = PDAxis


class SmcBarrierConfig(_AxisLawConfig):
    """Classical SMC with the barrier-function gain (Park, Kim & Suk's baseline, eqs. 42-43 without h)."""

    type: Literal["smc_barrier"]
    pitch: BarrierGainsField = BarrierGains()
    yaw: BarrierGainsField = BarrierGains()
    axis_law: ClassVar[type] = BarrierSMCAxis


class PiObserverSmcConfig(_AxisLawConfig):
    """Park, Kim & Suk's proposed law: PI observer (20-21, poles 40-41) + SMC on the estimate (26, 42, 43) + h."""

    type: Literal["pi_observer_smc"]
    observer: Literal["none", "p", "pi"] = "pi"
    h_feedback: bool = True
    pitch: BarrierGainsField = BarrierGains(eps=0.05)
    yaw: BarrierGainsField = BarrierGains(eps=0.05)

    def build(self, model: LinearModel, period: float, v_max: float) -> Controller:
        return pi_observer_smc(model, pitch=self.pitch, yaw=self.yaw, poles=self.poles,
                               observer=self.observer, h_feedback=self.h_feedback, period=period,
                               v_max=v_max, x0=self.initial_estimate, voltage_map=self.voltage_map)


class StaConfig(_AxisLawConfig):
    """Second-order super-twisting (controllers/sta.py)."""

    type: Literal["sta"]
    pitch: StaGainsField = StaGains()
    yaw: StaGainsField = StaGains()
    axis_law: ClassVar[type] = StaAxis


class AdaptiveStaConfig(_AxisLawConfig):
    """Adaptive-gain super-twisting (Shtessel, Taleb & Plestan 2012; Park, Kim & Suk's third baseline)."""

    type: Literal["adaptive_sta"]
    pitch: AdaptiveStaGainsField = AdaptiveStaGains()
    yaw: AdaptiveStaGainsField = AdaptiveStaGains()
    axis_law: ClassVar[type] = AdaptiveStaAxis


class PolicyConfig(ControllerConfigBase):
    """A learned policy (controllers/policy.py): ``policy`` is "module:function" or an SB3 .zip;
    ``rate`` must be the rate it was trained at (1 / the environment's control_timestep).

    A policy is code: validating the scenario checks the reference's form only
    (:meth:`check_build` builds the controller around a stand-in), and :meth:`build` loads
    it only when the user trusts it (``--allow-code``, ``AERO2_TRUST_POLICIES=1``)."""

    type: Literal["policy"]
    rate: PositiveFloat = 100.0
    policy: str
    algorithm: Literal["PPO", "SAC", "TD3", "A2C", "DDPG"] = "PPO"
    observer: bool = False
    observer_poles: list[Annotated[float, Field(lt=0)]] = Field(
        default=[-20.0, -21.0, -22.0, -23.0], min_length=4, max_length=4)

    runs_code: ClassVar[bool] = True
    """Building it imports or unpickles what ``policy`` names."""

    @field_validator("policy")
    @classmethod
    def _reference(cls, ref: str) -> str:
        from controllers.policy import reference_problem

        if (problem := reference_problem(ref)) is not None:
            raise ValueError(problem)
        return ref

    def check_build(self, model: LinearModel, period: float, v_max: float) -> Controller:
        """The controller around a stand-in policy (observer gains and all), nothing loaded."""
        from controllers.policy import PolicyController

        return PolicyController(lambda obs: (0.0, 0.0), model, period, v_max, observer=self.observer,
                                observer_poles=self.observer_poles, checked=True)

    def build(self, model: LinearModel, period: float, v_max: float) -> Controller:
        from controllers.policy import PolicyController, checked_policy  # gymnasium and torch only when used

        policy = checked_policy(self.policy, algorithm=self.algorithm, observer=self.observer)
        return PolicyController(policy, model, period, v_max, observer=self.observer,
                                observer_poles=self.observer_poles, checked=True)


# ---- open-loop voltage programs (controllers/open_loop.py) -------------------------------

OPEN_LOOP_LIMIT_V = 18.0
"""Largest |V| an open-loop program may ask for: the vendor's recommended limit."""


class StepItem(StrictModel):
    type: Literal["step"]
    time: NonNegativeFloat = 0.0
    value_V: float

    def build(self):
        return ol.Step(self.time, self.value_V)


class PulseItem(StrictModel):
    type: Literal["pulse"]
    start: NonNegativeFloat = 0.0
    width_s: PositiveFloat
    value_V: float

    def build(self):
        return ol.Pulse(self.start, self.width_s, self.value_V)


class ChirpItem(StrictModel):
    type: Literal["chirp"]
    amplitude_V: float
    f0_hz: NonNegativeFloat
    f1_hz: NonNegativeFloat
    start: NonNegativeFloat = 0.0
    duration_s: PositiveFloat
    offset_V: float = 0.0

    def build(self):
        return ol.Chirp(self.amplitude_V, self.f0_hz, self.f1_hz, self.start, self.duration_s, self.offset_V)


class PrbsItem(StrictModel):
    type: Literal["prbs"]
    amplitude_V: float
    bit_s: PositiveFloat
    start: NonNegativeFloat = 0.0
    duration_s: PositiveFloat
    seed: Annotated[int, Field(ge=0)] = 0
    offset_V: float = 0.0

    def build(self):
        return ol.Prbs(self.amplitude_V, self.bit_s, self.start, self.duration_s, self.seed, self.offset_V)


class MultisineItem(StrictModel):
    type: Literal["multisine"]
    amplitude_V: float
    frequencies_hz: list[PositiveFloat] = Field(min_length=1)
    start: NonNegativeFloat = 0.0
    duration_s: PositiveFloat
    offset_V: float = 0.0

    def build(self):
        return ol.Multisine(self.amplitude_V, tuple(self.frequencies_hz), self.start, self.duration_s,
                            self.offset_V)


class SamplesItem(StrictModel):
    """Recorded volts held between samples (``aero2-twin replay`` embeds the measurement so)."""

    type: Literal["samples"]
    times: list[float] = Field(min_length=1)
    values_V: list[float] = Field(min_length=1)

    @model_validator(mode="after")
    def _check(self):
        if len(self.times) != len(self.values_V):
            raise ValueError("times and values_V: expected lists of the same length")
        if any(b <= a for a, b in zip(self.times, self.times[1:])):
            raise ValueError("times: expected strictly increasing sample times")
        return self

    def build(self):
        return ol.Samples(tuple(self.times), tuple(self.values_V))


ProgramItem = Annotated[Union[StepItem, PulseItem, ChirpItem, PrbsItem, MultisineItem, SamplesItem],
                        Field(discriminator="type")]


class OpenLoopConfig(ControllerConfigBase):
    """Open-loop voltage programs per motor (controllers/open_loop.py): the sum of the items.
    ``limit_V``: the largest |V| a program may ask for, the vendor's recommended 18 V unless
    raised towards the amplifier's 24 V (a replay of recorded volts)."""

    type: Literal["open_loop"]
    front: list[ProgramItem] = Field(default_factory=list)
    back: list[ProgramItem] = Field(default_factory=list)
    limit_V: Annotated[float, Field(gt=0.0, le=24.0)] = OPEN_LOOP_LIMIT_V

    def programs(self) -> tuple[ol.Program, ol.Program]:
        return (ol.Program(tuple(i.build() for i in self.front)),
                ol.Program(tuple(i.build() for i in self.back)))

    def check_duration(self, duration: float) -> str | None:
        """The one-line problem if a program leaves +-limit_V within ``duration`` s (sampled at the rate)."""
        times = np.arange(int(np.floor(duration * self.rate + 1e-9))) / self.rate
        for name, program in zip(("front", "back"), self.programs()):
            peak = float(np.max(np.abs(program.sample(times)))) if len(times) else 0.0
            if peak > self.limit_V + 1e-9:
                return f"{name}: the program reaches {peak:.2f} V; expected |V| <= {self.limit_V:g} V"
        return None

    def build(self, model: LinearModel, period: float, v_max: float) -> Controller:
        return ol.OpenLoopController(*self.programs())


ControllerConfig = Annotated[
    Union[Sta3Config, PDConfig, SmcBarrierConfig, StaConfig, AdaptiveStaConfig, PiObserverSmcConfig,
          OpenLoopConfig, PolicyConfig],
    Field(discriminator="type")]

