"""Scenario ``controller`` sections: one validated config per law, and the factory.

Each config is a pydantic model with ``type`` as its tag; ``build(model, period, v_max)``
returns a :class:`controllers.base.Controller`. A new law adds a config class here and
its name to :data:`ControllerConfig`.
"""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, PositiveFloat

from controllers.base import Controller
from controllers.linear_model import LinearModel
from controllers.sta3 import PAPER_GAINS, Sta3Controller, Sta3Gains

__all__ = ["StrictModel", "ControllerConfigBase", "Sta3Config", "ControllerConfig", "Sta3GainsConfig"]


class StrictModel(BaseModel):
    """Unknown keys, wrong types and non-finite numbers are errors."""

    model_config = ConfigDict(strict=True, extra="forbid", allow_inf_nan=False, frozen=True)


class ControllerConfigBase(StrictModel):
    """Settings every law shares.

    Attributes:
        rate: controller rate, Hz; the period 1/rate must be a multiple of the physics step.
        sliding_epsilon: per-axis band (pitch, yaw) of the sliding variable that counts as
            "reached" in the metrics and tests (units of the law's sliding variable).
    """

    rate: PositiveFloat = 1000.0
    sliding_epsilon: list[PositiveFloat] = Field(default=[0.02, 0.02], min_length=2, max_length=2)
    backend: Literal["python", "compiled"] = "python"  # compiled: twin/compiled.py (sta3 only)


class Sta3GainsConfig(StrictModel):
    k1: PositiveFloat
    k2: PositiveFloat
    k3: PositiveFloat

    def gains(self) -> Sta3Gains:
        return Sta3Gains(self.k1, self.k2, self.k3)


def _paper(axis: str) -> Sta3GainsConfig:
    g = PAPER_GAINS[axis]
    return Sta3GainsConfig(k1=g.k1, k2=g.k2, k3=g.k3)


class Sta3Config(ControllerConfigBase):
    """Luenberger observer + 3-STA (Fellag & Belhocine 2024); defaults are Table 2."""

    type: Literal["sta3"]
    pitch: Sta3GainsConfig = Field(default_factory=lambda: _paper("pitch"))
    yaw: Sta3GainsConfig = Field(default_factory=lambda: _paper("yaw"))
    observer_poles: list[Annotated[float, Field(lt=0)]] = Field(
        default=[-20.0, -21.0, -22.0, -23.0], min_length=4, max_length=4)
    initial_estimate: list[float] = Field(default=[0.0, 0.0, 0.0, 0.0], min_length=4, max_length=4)

    def build(self, model: LinearModel, period: float, v_max: float) -> Controller:
        return Sta3Controller(model, pitch=self.pitch.gains(), yaw=self.yaw.gains(),
                              observer_poles=self.observer_poles, period=period, v_max=v_max,
                              x0=self.initial_estimate)


ControllerConfig = Annotated[Union[Sta3Config], Field(discriminator="type")]
