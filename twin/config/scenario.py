"""Scenario files: YAML -> validated, frozen :class:`Scenario`.

Top-level keys (unknown keys are errors)::

    name: str                  # required
    description: str           # optional
    duration: 60.0             # s, required
    seed: 0                    # seeds noise and random draws
    physics: {timestep: 0.001, integrator: Euler}
    plant:
      params: fellag2024       # a set of twin/plant/params.py, or a parameter file *.yaml (a
                               # relative path is relative to this scenario file's folder)
      rotor: table1            # or rig (twin/plant/rotor.py); default: the set's (table1)
      overrides: {Dp: 0.0021}  # any PlantParams field but tau_m
      motor_lag: 0.155         # tau_m, s (default: the set's); 0 = no lag
      stiffness: gravity       # or spring
      sensors: {pitch_counts_per_rev: 2880, yaw_counts_per_rev: 4096, noise_std_deg: 0.0,
                rate: measured, rate_noise_std_deg_s: 0.0, rate_filter_hz: 50.0}   # twin/plant/sensors.py
      initial: {pitch_deg: 0, yaw_deg: 0, pitch_rate_deg_s: 0, yaw_rate_deg_s: 0}
      dummy_mass: {mass: 0.089, length: 0.12, attach: [0, 0, -0.01], ...}   # twin/plant/dummy_mass.py
      uncertainty: {percent: 20, parameters: [Dp, Ksp, Kpp, ...]}          # twin/plant/uncertainty.py
      actuator: {delay: 0.028, notch: {...}, second_order: {...}}          # twin/plant/actuator.py
    reference: {pitch: {...}, yaw: {...}}     # see ReferenceConfig
    disturbances: [ {...}, ... ]             # see DisturbanceConfig
    controller: {type: sta3, ...}            # see twin/config/controller_configs.py
    log: {rate: 100}                         # Hz of the MCAP messages
    metrics: {settle_window: 5.0}            # s excluded from the RMSE after t = 0

Every error is raised as :class:`~twin.core.errors.ScenarioError` with one line:
``FILE: key.path: what was expected``.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Annotated, Any, Literal, TypeVar, Union

import numpy as np
import yaml
from pydantic import Field, ValidationError, model_validator

from twin.plant import references as refs
from twin.config.controller_configs import ControllerConfig, ControllerConfigBase
from twin.core.strict import NameField, StrictModel
from twin.plant.actuator import ActuatorConfig
from twin.plant.disturbances import Sinusoid, StepDisturbance
from twin.plant.dummy_mass import DummyMassConfig
from twin.core.errors import KeyedError, ScenarioError
from twin.core.yaml_load import MAX_DEPTH, load_mapping, load_yaml, parse_yaml_text
from twin.plant.params import PARAMETER_SETS, PlantParams, resolve_params
from twin.plant.sensors import PITCH_COUNTS_PER_REV, YAW_COUNTS_PER_REV, EncoderSpec
from twin.plant.uncertainty import UncertaintyConfig

__all__ = ["Scenario", "load_scenario", "parse_scenario", "apply_set", "scenario_to_yaml", "validation_error",
           "validated", "set_value"]

D2R = math.pi / 180.0

# Physical sanity bounds shared by several fields (docs/scenario-format.md lists them all).
MAX_DURATION_S = 1e6       # s of simulated time (about 11.6 days)
ANGLE_DEG = 3600.0         # deg: ten turns, for references and the yaw start
ANGULAR_RATE_DEG_S = 1e5   # deg/s
AngleDeg = Annotated[float, Field(ge=-ANGLE_DEG, le=ANGLE_DEG)]
TimeS = Annotated[float, Field(ge=0.0, le=MAX_DURATION_S)]
PeriodS = Annotated[float, Field(ge=1e-4, le=MAX_DURATION_S)]
DisturbanceValue = Annotated[float, Field(ge=-1e3, le=1e3)]  # V or N m


class PhysicsConfig(StrictModel):
    timestep: Annotated[float, Field(ge=1e-6, le=0.1)] = 0.001  # s
    integrator: Literal["Euler", "implicitfast", "implicit", "RK4"] = "Euler"


class SensorsConfig(StrictModel):
    pitch_counts_per_rev: Annotated[int, Field(ge=0, le=1 << 24)] = PITCH_COUNTS_PER_REV
    yaw_counts_per_rev: Annotated[int, Field(ge=0, le=1 << 24)] = YAW_COUNTS_PER_REV
    noise_std_deg: Annotated[float, Field(ge=0.0, le=90.0)] = 0.0
    rate_noise_std_deg_s: Annotated[float, Field(ge=0.0, le=ANGULAR_RATE_DEG_S)] = 0.0  # on the measured rates of laws with observer: none
    rate: Literal["measured", "differentiated"] = "measured"  # the rate input of laws with observer: none
    rate_filter_hz: Annotated[float, Field(gt=0.0, le=1e6)] = 50.0  # cut-off of the differentiator (rate: differentiated)

    def spec(self) -> EncoderSpec:
        return EncoderSpec(self.pitch_counts_per_rev, self.yaw_counts_per_rev, self.noise_std_deg * D2R)


class InitialConfig(StrictModel):
    pitch_deg: Annotated[float, Field(ge=-180.0, le=180.0)] = 0.0
    yaw_deg: Annotated[float, Field(ge=-ANGLE_DEG, le=ANGLE_DEG)] = 0.0
    pitch_rate_deg_s: Annotated[float, Field(ge=-ANGULAR_RATE_DEG_S, le=ANGULAR_RATE_DEG_S)] = 0.0
    yaw_rate_deg_s: Annotated[float, Field(ge=-ANGULAR_RATE_DEG_S, le=ANGULAR_RATE_DEG_S)] = 0.0


class PlantConfig(StrictModel):
    vehicle: Literal["aero2"] = "aero2"  # plant.vehicle: fwmav is the four-wing MAV (twin/config/fwmav_scenario.py)
    params: str = "fellag2024"
    rotor: Literal["table1", "rig"] | None = None  # None: the set's (twin/plant/params.py SET_ROTOR)
    overrides: dict[str, float] = Field(default_factory=dict)
    motor_lag: Annotated[float, Field(ge=0.0, le=10.0)] | None = None
    stiffness: Literal["gravity", "spring"] = "gravity"
    sensors: SensorsConfig = Field(default_factory=SensorsConfig)
    initial: InitialConfig = Field(default_factory=InitialConfig)
    dummy_mass: DummyMassConfig | None = None        # twin/plant/dummy_mass.py
    uncertainty: UncertaintyConfig | None = None     # twin/plant/uncertainty.py
    actuator: ActuatorConfig = Field(default_factory=ActuatorConfig)  # twin/plant/actuator.py

    @model_validator(mode="after")
    def _check(self) -> "PlantConfig":
        if self.params not in PARAMETER_SETS:
            try:
                resolve_params(self.params)
            except ValueError as err:
                raise _KeyedError("params", str(err)) from None
        fields = set(PlantParams.__dataclass_fields__) - {"tau_m"}
        for key in self.overrides:
            if key == "tau_m":
                raise _KeyedError(f"overrides.{key}", "set the motor lag with plant.motor_lag")
            if key not in fields:
                raise _KeyedError(f"overrides.{key}", f"expected a parameter name, one of {sorted(fields)}")
        try:
            self.resolved_params()
        except ValueError as err:
            raise _KeyedError("overrides", str(err)) from None
        if self.motor_lag is not None and self.resolved_rotor() == "rig":
            raise _KeyedError("motor_lag", "rig mode has no lag filter: the rotor inertia Jr and the motor "
                                           "constants set the speed time constant (plant.overrides.Jr)")
        return self

    def resolved_rotor(self) -> str:
        """``table1`` or ``rig``: this section's, else the parameter set's."""
        return self.rotor or resolve_params(self.params)[1]

    def resolved_params(self) -> PlantParams:
        base = resolve_params(self.params)[0]
        extra = dict(self.overrides)
        if self.motor_lag is not None:
            extra["tau_m"] = self.motor_lag
        return base.replace(**extra)


# ---- references ---------------------------------------------------------------------

class ConstantRef(StrictModel):
    type: Literal["constant"]
    value_deg: AngleDeg = 0.0

    def profile(self) -> refs.Profile:
        return refs.Constant(self.value_deg * D2R)


class StepRef(StrictModel):
    type: Literal["step"]
    initial_deg: AngleDeg = 0.0
    final_deg: AngleDeg
    time: TimeS = 0.0

    def profile(self) -> refs.Profile:
        return refs.Step(self.initial_deg * D2R, self.final_deg * D2R, self.time)


class SquareRef(StrictModel):
    type: Literal["square"]
    amplitude_deg: AngleDeg
    period: PeriodS
    offset_deg: AngleDeg = 0.0

    def profile(self) -> refs.Profile:
        return refs.Square(self.amplitude_deg * D2R, self.period, self.offset_deg * D2R)


class SineRef(StrictModel):
    type: Literal["sine"]
    amplitude_deg: AngleDeg
    frequency_hz: Annotated[float, Field(gt=0.0, le=1e3)]
    phase_deg: AngleDeg = 0.0
    offset_deg: AngleDeg = 0.0

    def profile(self) -> refs.Profile:
        return refs.Sine(self.amplitude_deg * D2R, self.frequency_hz, self.phase_deg * D2R, self.offset_deg * D2R)


class SmoothedSquareRef(StrictModel):
    type: Literal["smoothed_square"]
    amplitude_deg: AngleDeg
    period: PeriodS
    max_rate_deg_s: Annotated[float, Field(gt=0.0, le=ANGULAR_RATE_DEG_S)]
    max_accel_deg_s2: Annotated[float, Field(gt=0.0, le=1e6)]
    offset_deg: AngleDeg = 0.0

    def profile(self) -> refs.Profile:
        return refs.SmoothedSquare(self.amplitude_deg * D2R, self.period, self.max_rate_deg_s * D2R,
                                   self.max_accel_deg_s2 * D2R, self.offset_deg * D2R)

    @model_validator(mode="after")
    def _check(self) -> "SmoothedSquareRef":
        try:
            self.profile()
        except ValueError as err:
            raise _KeyedError("max_rate_deg_s", str(err)) from None
        return self


class WaypointsRef(StrictModel):
    type: Literal["waypoints"]
    points_deg: list[Annotated[list[float], Field(min_length=2, max_length=2)]] = Field(min_length=2, max_length=100_000)
    interpolation: Literal["linear", "pchip", "hold"] = "linear"

    @model_validator(mode="after")
    def _check(self) -> "WaypointsRef":
        times = [p[0] for p in self.points_deg]
        if any(b <= a for a, b in zip(times, times[1:])):
            raise _KeyedError("points_deg", "expected [time s, angle deg] pairs with strictly increasing times")
        for i, (t, angle) in enumerate(self.points_deg):
            if not (0.0 <= t <= MAX_DURATION_S and abs(angle) <= ANGLE_DEG):
                raise _KeyedError(f"points_deg.{i}", f"expected a time in [0, {MAX_DURATION_S:g}] s and an angle "
                                                     f"in [-{ANGLE_DEG:g}, {ANGLE_DEG:g}] deg")
        return self

    def profile(self) -> refs.Profile:
        return refs.Waypoints([p[0] for p in self.points_deg], [p[1] * D2R for p in self.points_deg],
                              self.interpolation)


ReferenceConfig = Annotated[
    Union[ConstantRef, StepRef, SquareRef, SineRef, SmoothedSquareRef, WaypointsRef],
    Field(discriminator="type"),
]


class ReferencesConfig(StrictModel):
    pitch: ReferenceConfig = Field(default_factory=lambda: ConstantRef(type="constant"))
    yaw: ReferenceConfig = Field(default_factory=lambda: ConstantRef(type="constant"))


# ---- disturbances -------------------------------------------------------------------

class SinusoidDist(StrictModel):
    """``amplitude sin(omega_rad_s t + phase_rad) + offset`` (V or N m by channel)."""

    type: Literal["sinusoid"]
    axis: Literal["pitch", "yaw"]
    channel: Literal["voltage", "torque"] = "voltage"
    amplitude: DisturbanceValue = 0.0
    omega_rad_s: Annotated[float, Field(ge=0.0, le=1e4)] = 0.0
    phase_rad: Annotated[float, Field(ge=-1e3, le=1e3)] = 0.0
    offset: DisturbanceValue = 0.0

    def build(self) -> Sinusoid:
        return Sinusoid(self.axis, self.channel, self.amplitude, self.omega_rad_s, self.phase_rad, self.offset)


class StepDist(StrictModel):
    type: Literal["step"]
    axis: Literal["pitch", "yaw"]
    channel: Literal["voltage", "torque"] = "voltage"
    time: TimeS = 0.0
    value: DisturbanceValue

    def build(self) -> StepDisturbance:
        return StepDisturbance(self.axis, self.channel, self.time, self.value)


DisturbanceConfig = Annotated[Union[SinusoidDist, StepDist], Field(discriminator="type")]


class LogConfig(StrictModel):
    """MCAP message rate, Hz: the controller rate divided by a whole number. Left out, the
    divisor nearest to 100 Hz (see :meth:`Scenario._default_log_rate`)."""

    rate: Annotated[float, Field(gt=0.0, le=1e5)] = 100.0


class MetricsConfig(StrictModel):
    settle_window: TimeS = 5.0


class Scenario(StrictModel):
    """A validated scenario (see the module docstring for the keys)."""

    name: NameField  # also the default folder name
    description: str = ""
    duration: Annotated[float, Field(gt=0.0, le=MAX_DURATION_S)]  # s; runs are also sized (twin/config/sizing.py)
    seed: Annotated[int, Field(ge=0)] = 0
    physics: PhysicsConfig = Field(default_factory=PhysicsConfig)
    plant: PlantConfig = Field(default_factory=PlantConfig)
    reference: ReferencesConfig = Field(default_factory=ReferencesConfig)
    disturbances: list[DisturbanceConfig] = Field(default_factory=list)
    controller: ControllerConfig
    log: LogConfig = Field(default_factory=LogConfig)
    metrics: MetricsConfig = Field(default_factory=MetricsConfig)

    @model_validator(mode="before")
    @classmethod
    def _default_log_rate(cls, raw: Any) -> Any:
        """No ``log.rate``: the controller rate over the whole number nearest rate / 100 Hz."""
        if not isinstance(raw, dict):
            return raw
        log, ctrl = raw.get("log", {}), raw.get("controller", {})
        if isinstance(log, dict) and "rate" not in log and isinstance(ctrl, dict):
            rate = ctrl.get("rate", ControllerConfigBase.model_fields["rate"].default)
            if isinstance(rate, (int, float)) and not isinstance(rate, bool) and 0 < rate < math.inf:
                raw = {**raw, "log": {**log, "rate": rate / max(1, round(rate / 100.0))}}
        return raw

    @model_validator(mode="after")
    def _check(self) -> "Scenario":
        ratio = 1.0 / (self.controller.rate * self.physics.timestep)
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            raise _KeyedError("controller.rate", (
                f"expected a control period (1/rate = {1 / self.controller.rate:g} s) that is a whole "
                f"multiple of physics.timestep ({self.physics.timestep:g} s)"))
        per_log = self.controller.rate / self.log.rate
        if per_log < 1 - 1e-9 or abs(per_log - round(per_log)) > 1e-9 * per_log:
            raise _KeyedError("log.rate", f"expected the controller rate ({self.controller.rate:g} Hz) divided "
                                          "by a whole number")
        actuator_problem = self.plant.actuator.check(self.controller.rate)
        if actuator_problem:
            raise _KeyedError("plant.actuator", actuator_problem)
        program_problem = getattr(self.controller, "check_duration", lambda _: None)(self.duration)
        if program_problem:
            raise _KeyedError("controller", program_problem)
        if self.metrics.settle_window >= self.duration:
            raise _KeyedError("metrics.settle_window", "expected less than the duration")
        return self

    @property
    def steps_per_tick(self) -> int:
        return int(round(1.0 / (self.controller.rate * self.physics.timestep)))

    @property
    def control_period(self) -> float:
        return self.steps_per_tick * self.physics.timestep

    @property
    def ticks_per_log(self) -> int:
        """Control ticks per MCAP message (a whole number, checked at validation)."""
        return int(round(self.controller.rate / self.log.rate))

    @property
    def n_ticks(self) -> int:
        return int(math.floor(self.duration / self.control_period + 1e-9))


_KeyedError = KeyedError  # raised inside validators (twin.core.errors)


def _format_loc(loc: tuple, raw: Any) -> str:
    """Key path of a pydantic error, without the discriminator tags pydantic inserts."""
    parts: list[str] = []
    node = raw
    for item in loc:
        if isinstance(node, dict) and isinstance(item, str) and item not in node and "type" in node \
                and node.get("type") == item:
            continue  # a union tag, not a key of the file
        parts.append(str(item))
        if isinstance(node, dict):
            node = node.get(item)
        elif isinstance(node, list) and isinstance(item, int) and item < len(node):
            node = node[item]
        else:
            node = None
    return ".".join(parts)


def _drop_union_tags(loc: tuple, raw: Any) -> tuple:
    """``loc`` without the member tags pydantic inserts for unions (a name that is no key
    of the mapping at that level); :func:`_format_loc` drops the rest."""
    out, node = [], raw
    for n, item in enumerate(loc):
        if isinstance(node, dict) and isinstance(item, str) and item not in node and n < len(loc) - 1 \
                and node.get("type") != item:
            continue
        out.append(item)
        node = node.get(item) if isinstance(node, dict) else (
            node[item] if isinstance(node, list) and isinstance(item, int) and item < len(node) else None)
    return tuple(out)


def validation_error(err: ValidationError, raw: Any, source: str) -> ScenarioError:
    """The one-line ScenarioError of a pydantic error (scenario, compare and sweep files):
    the key path of the file without union tags, what was expected, ``, got ...``."""
    first = err.errors()[0]
    ctx_err = first.get("ctx", {}).get("error")
    loc = tuple(first["loc"]) + ((ctx_err.key,) if isinstance(ctx_err, _KeyedError) and ctx_err.key else ())
    key = _format_loc(_drop_union_tags(loc, raw), raw)
    if isinstance(ctx_err, _KeyedError):
        msg = ctx_err.message
    elif first["type"] == "missing":
        msg = "required key is missing"
    elif first["type"] == "extra_forbidden":
        msg = "unknown key"
    else:
        msg = first["msg"] + (f", got {first['input']!r}" if "input" in first else "")
    return ScenarioError(source, key, msg if len(msg) < 300 else msg[:297] + "...")


M = TypeVar("M", bound=StrictModel)


def validated(model: type[M], raw: Any, source: str) -> M:
    """``model`` validated from the YAML-loaded ``raw`` (scenario, compare and sweep files), or
    the one-line ScenarioError of :func:`validation_error`."""
    try:
        return model.model_validate(raw)
    except ValidationError as err:
        raise validation_error(err, raw, source) from None


def parse_scenario(raw: Any, source: str = "<scenario>") -> Scenario:
    """Validate a YAML-loaded mapping into a :class:`Scenario` (raises ScenarioError)."""
    if not isinstance(raw, dict):
        raise ScenarioError(source, "", "expected a mapping of scenario keys at the top level")
    scenario = validated(Scenario, raw, source)
    check_buildable(scenario, source)
    return scenario


_CONTROLLER_PROBLEMS: dict[tuple, str | None] = {}


def _controller_problem(config, params: PlantParams, period: float) -> str | None:
    """Why the controller of ``config`` cannot be built for ``params`` (None: it can), with
    its ``check_build`` where it has one (a policy: nothing imported); remembered (512
    entries), since the runs of a sweep or compare file mostly share one."""
    key = (type(config).__name__, config.model_dump_json(), params, period)
    if key not in _CONTROLLER_PROBLEMS:
        try:
            getattr(config, "check_build", config.build)(params.linear_model(), period, params.v_max)
            problem = None
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as err:
            problem = str(err) or type(err).__name__
        if len(_CONTROLLER_PROBLEMS) >= 512:
            _CONTROLLER_PROBLEMS.clear()
        _CONTROLLER_PROBLEMS[key] = problem
    return _CONTROLLER_PROBLEMS[key]


def check_buildable(scenario: Scenario, source: str = "<scenario>") -> None:
    """Build what a run builds from the numbers (plant inertias, observer gains, the voltage
    map; the compiled form when asked for) so that bad numbers are a one-line
    ScenarioError at validation, not a failure once the output folder exists."""
    from twin.plant.model import check_params
    from twin.config.sizing import check_size

    check_size(scenario, source)  # ticks, steps and memory, before anything is built
    params = scenario.plant.resolved_params()
    try:
        check_params(params, scenario.plant.stiffness, scenario.plant.resolved_rotor())
    except ValueError as err:
        raise ScenarioError(source, "plant.overrides", str(err)) from None
    problem = _controller_problem(scenario.controller, params, scenario.control_period)
    if problem is not None:
        raise ScenarioError(source, "controller", f"cannot build the controller: {problem}")
    if getattr(scenario.controller, "backend", "python") == "compiled":
        from twin.config.capabilities import check_compilable

        check_compilable(scenario, source)


def set_value(text: str, path: str, source: str) -> Any:
    """The value of ``--set path=text``, parsed as YAML (checked like a file: no alias bombs), a
    number written without a dot (``1e-9``, a string to YAML 1.1) taken as the number."""
    try:
        value = parse_yaml_text(text, "--set") if text.strip() else None
    except ScenarioError as err:
        raise ScenarioError(source, path, f"cannot parse the value {text[:60]!r} of --set ({err.expected})") from None
    if isinstance(value, str):
        try:
            value = float(value) if math.isfinite(float(value)) else value
        except ValueError:
            pass
    return value


def apply_set(raw: dict, assignment: str, source: str) -> dict:
    """Apply one ``key.path=value`` (value parsed as YAML) to a copy of ``raw``."""
    if "=" not in assignment:
        raise ScenarioError(source, assignment, "expected --set key.path=value")
    path, _, text = assignment.partition("=")
    keys = path.strip().split(".")
    if not all(keys) or len(keys) > MAX_DEPTH:
        raise ScenarioError(source, path[:80], f"expected --set key.path=value with at most {MAX_DEPTH} "
                                               "non-empty keys separated by dots")
    value = set_value(text, path, source)
    out = copy.deepcopy(raw)
    node: Any = out
    for i, key in enumerate(keys):
        last = i == len(keys) - 1
        if isinstance(node, list):
            if not key.isdigit() or int(key) >= len(node):
                raise ScenarioError(source, ".".join(keys[:i + 1]), f"expected an index below {len(node)}")
            if last:
                node[int(key)] = value
            else:
                node = node[int(key)]
        elif isinstance(node, dict):
            if last:
                node[key] = value
            else:
                node = node.setdefault(key, {})
        else:
            raise ScenarioError(source, ".".join(keys[:i]), "expected a mapping to set a key in")
    return out


def _params_beside(raw: dict, folder: Path) -> dict:
    """``raw`` with a relative ``plant.params`` file path made relative to ``folder`` (the
    scenario file's); set names and ``--set`` values (relative to the working folder) untouched."""
    plant = raw.get("plant") if isinstance(raw, dict) else None
    params = plant.get("params") if isinstance(plant, dict) else None
    if isinstance(params, str) and params.endswith((".yaml", ".yml")) and not Path(params).is_absolute():
        return {**raw, "plant": {**plant, "params": str(folder / params)}}
    return raw


def load_scenario(path: str | Path, *, sets: list[str] = (), seed: int | None = None) -> Scenario:
    """Load, apply ``--set`` assignments and ``--seed``, and validate a scenario file."""
    source = str(path)
    raw = _params_beside(load_mapping(path, "scenario"), Path(path).parent)
    for assignment in sets:
        raw = apply_set(raw, assignment, source)
    if seed is not None:
        raw = {**raw, "seed": seed}
    return parse_scenario(raw, source)


_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
"""libyaml's emitter where PyYAML has it (the same text as ``yaml.safe_dump``, about 4x faster: a
study writes one scenario.yaml per trial), else PyYAML's own."""


def scenario_to_yaml(scenario: Scenario) -> str:
    """The resolved scenario (every default filled in) as YAML text."""
    return yaml.dump(scenario.model_dump(mode="json"), Dumper=_DUMPER, sort_keys=False)
