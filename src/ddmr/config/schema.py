"""Typed, validated scenario objects (pydantic v2). A scenario is data: TOML in, these out.

Every model forbids unknown keys; every number is strictly a number (no booleans or strings),
finite unless a field says otherwise, and within the bounds of ``ddmr.config.numbers`` (listed
in docs/scenarios.md).
Defaults are the thesis's values (Tables 5.1, 5.3, 5.4) so that a scenario file only states what
differs from the thesis. The tables of the controller's laws are validated by models generated
from the laws' declarations (``ddmr.config.laws``), looked up by their ``law`` name in the
registry (``ddmr.config.registry``), so plug-in laws validate exactly like built-ins.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Annotated, Any, Literal, Union

from pydantic import (AfterValidator, Discriminator, Field, Tag, ValidationInfo, field_validator,
                      model_validator)
from pydantic_core import PydanticCustomError, core_schema

from ddmr.config.numbers import (ACCELERATION_LIMIT, FREQUENCY_LIMIT, GAIN_LIMIT,
                                 MAX_DELAY, MAX_HELD_SAMPLES, MAX_LIST_ITEMS, MAX_STEPS,
                                 MAX_TOTAL_SUBSTEPS, SEED_END, TIME_LIMIT, TORQUE_LIMIT, Angle,
                                 Instant, Position, StrictModel as _Strict, Torque, WheelSpeed,
                                 integer, limit_or_inf, real)
from ddmr.config.actuators import Actuators
from ddmr.config.mpc import MPCController
from ddmr.config.presets import expand_preset
from ddmr.config.saturation import AntiWindup, DriveLimits, Governor
from ddmr.config.sensing import Sensing, check_sensing
from ddmr.config.traction import Traction, check_traction
from ddmr.config.params import RobotParams
from ddmr.config.maps import MapConfig
from ddmr.config.planned import PlannedReference
from ddmr.config.references import (CircleReference, FigureEightReference, LineReference,
                                    WaypointsReference)
from ddmr.errors import shown

__all__ = [
    "Scenario", "InitialState", "SimSettings", "OpenLoopController", "CascadeController",
    "TorqueStep", "CircleReference", "MatchedUncertainty", "ExternalTorque", "Disturbance",
    "LineReference", "FigureEightReference", "WaypointsReference", "Reference", "LawTable",
]

MIN_CONTROL_PERIOD = 1e-6  # [s]: a 1 MHz control loop
MIN_HOLD_TIME = 1e-6  # [s]
MIN_GUARD_FLOOR = 1e-12  # [rad]
MAX_TEXT = 200  # [characters] of a name
MAX_DESCRIPTION = 4000  # [characters] of a description


class LawTable:
    """Annotation of a cascade's ``outer``/``inner`` field: a table validated by the model of
    the law its ``law`` key names (the registry's default law when absent)."""

    def __init__(self, kind: str):
        self.kind = kind

    def __get_pydantic_core_schema__(self, source, handler):
        kind = self.kind

        def validate(value):
            from ddmr.config import registry
            from ddmr.config.laws import LawConfig, law_model
            from ddmr.errors import UserError

            if value is None:
                value = {}
            if isinstance(value, LawConfig):
                value = value.model_dump(mode="python")
            if not isinstance(value, dict):
                raise PydanticCustomError("law_table", "expected a table of the law's gains")
            name = value.get("law", registry.DEFAULT_OUTER if kind == "outer"
                             else registry.DEFAULT_INNER)
            if not isinstance(name, str):
                raise PydanticCustomError("law_name", "law must be the name of a law, got "
                                          "{given}", {"given": shown(name)})
            try:
                law = (registry.outer_law(name) if kind == "outer"
                       else registry.inner_law(name))
            except UserError as exc:  # the message goes through ctx: it may hold braces
                raise PydanticCustomError("unknown_law", "{message}",
                                          {"message": str(exc)}) from None
            if kind == "inner" and name in registry.inner_presets():
                raise PydanticCustomError("law_preset", "{message}", {"message": (
                    f"{name!r} names a preset, not a law: write law = {law.name!r} and set "
                    f"its gains (or use controller_config({name!r}))")})
            return law_model(law).model_validate({**value, "law": law.name})

        return core_schema.no_info_plain_validator_function(
            validate, serialization=core_schema.plain_serializer_function_ser_schema(
                lambda v: v.model_dump(mode="python")))




class InitialState(_Strict):
    """Initial pose [m, m, rad] and wheel angles [rad] and speeds [rad/s]."""

    x: Position = 0.0
    y: Position = 0.0
    theta: Angle = 0.0
    phi_r: Angle = 0.0
    phi_l: Angle = 0.0
    phi_r_dot: WheelSpeed = 0.0
    phi_l_dot: WheelSpeed = 0.0

    def as_tuple(self) -> tuple[float, ...]:
        return (self.x, self.y, self.theta, self.phi_r, self.phi_l, self.phi_r_dot, self.phi_l_dot)


class SimSettings(_Strict):
    """Duration t_final [s], control period [s] (zero-order hold), RK4 substeps per period;
    at most ``MAX_STEPS`` periods and ``MAX_TOTAL_SUBSTEPS`` RK4 steps in all. The digital
    controller's timing (docs/timing.md): ``delay`` whole control periods between a sample and
    the torques computed from it taking effect (0: none); ``jitter`` [s], 0 ≤ jitter < T, the
    largest seeded delay of a control instant (0: none)."""

    t_final: real(gt=0.0, le=TIME_LIMIT) = 10.0
    control_period: real(ge=MIN_CONTROL_PERIOD, le=TIME_LIMIT) = 1e-3
    substeps: integer(ge=1, le=1000) = 4
    delay: integer(ge=0, le=MAX_DELAY) = 0
    jitter: real(ge=0.0) = 0.0

    @field_validator("jitter")
    @classmethod
    def _within_a_period(cls, value: float, info: ValidationInfo) -> float:
        period = info.data.get("control_period")
        if period is not None and value >= period:
            raise ValueError(f"must be below the control period ({period} s), got {value}")
        return value

    @model_validator(mode="after")
    def _whole_number_of_periods(self) -> SimSettings:
        n = self.t_final / self.control_period
        if abs(n - round(n)) > 1e-6 * max(1.0, n):
            raise ValueError(
                f"t_final ({self.t_final}) must be a whole number of control periods "
                f"({self.control_period})")
        if round(n) < 1:
            raise ValueError(f"t_final ({self.t_final}) is shorter than one control period "
                             f"({self.control_period})")
        if round(n) > MAX_STEPS:
            raise ValueError(f"t_final / control_period = {round(n):.3g} exceeds {MAX_STEPS:.0e} "
                             f"steps")
        if round(n) * self.substeps > MAX_TOTAL_SUBSTEPS:
            raise ValueError(f"{round(n):.3g} steps of {self.substeps} substeps exceed "
                             f"{MAX_TOTAL_SUBSTEPS:.0e} RK4 steps in all: lower substeps or "
                             f"t_final")
        return self

    @property
    def n_steps(self) -> int:
        return int(round(self.t_final / self.control_period))


class TorqueStep(_Strict):
    """From time t [s] on, hold torques torque_right, torque_left [N m]."""

    t: Instant
    torque_right: Torque = 0.0
    torque_left: Torque = 0.0


class OpenLoopController(_Strict):
    """Constant wheel torques [N m] from t = 0, optionally changed by later ``steps``."""

    type: Literal["open-loop"] = "open-loop"
    torque_right: Torque = 0.0
    torque_left: Torque = 0.0
    steps: Annotated[list[TorqueStep], Field(max_length=MAX_LIST_ITEMS)] = []


class CascadeController(_Strict):
    """Outer kinematic law feeding an inner dynamic law (thesis Fig 4.1).

    ``outer``, ``inner``: the laws' tables, each with a ``law`` name (default: the thesis's
    laws) and that law's gains (docs/controllers.md).
    ``model``: the robot parameters the controller believes in (default: the plant's).
    ``torque_limit`` [N m]: actuator saturation (inf: none). ``guard_floor``: floor on |e| [rad]
    in G′(e)'s δ|e|^{δ−1}. ``derivative_filter`` [s]: time constant of the filtered derivative
    that gives φ̈_d (0: plain finite difference). ``desired_acceleration``: "filtered" (that
    derivative, the default) or "analytic" (the outer law's own time derivative of its command,
    for laws that declare one: docs/controller.md §5). ``anti_windup``: "none",
    "conditional" or "back-calculation" on the desired wheel angles while the drive cuts the
    torque, with tracking time ``anti_windup_time`` [s] for back-calculation; ``governor``: a
    reference governor (docs/limits.md).
    """

    type: Literal["cascade"] = "cascade"
    outer: Annotated[Any, LawTable("outer")] = None
    inner: Annotated[Any, LawTable("inner")] = None
    model: RobotParams | None = None
    torque_limit: real(finite=False, gt=0.0) = math.inf
    guard_floor: real(ge=MIN_GUARD_FLOOR, le=GAIN_LIMIT) = 1e-4
    derivative_filter: real(ge=0.0, le=TIME_LIMIT) = 0.002
    desired_acceleration: Literal["filtered", "analytic"] = "filtered"
    anti_windup: AntiWindup = "none"
    anti_windup_time: real(gt=0.0, le=TIME_LIMIT) = 0.02
    governor: Governor | None = None

    @field_validator("desired_acceleration")
    @classmethod
    def _analytic_needs_rates(cls, value: str, info: ValidationInfo) -> str:
        outer = info.data.get("outer")
        if value == "analytic" and outer is not None:
            from ddmr.config import registry
            if registry.outer_law(outer.law).rates is None:
                raise ValueError(f"'analytic' needs an outer law that declares its rates; "
                                 f"{outer.law!r} does not (use 'filtered')")
        return value

    @field_validator("torque_limit")
    @classmethod
    def _not_nan(cls, value: float) -> float:
        return limit_or_inf(value, TORQUE_LIMIT, "N m")


class MatchedUncertainty(_Strict):
    """ρ(t) = amplitude · sin(frequency · t) [rad/s²] added to each wheel's acceleration."""

    amplitude: real(ge=-ACCELERATION_LIMIT, le=ACCELERATION_LIMIT) = 0.0
    frequency: real(ge=-FREQUENCY_LIMIT, le=FREQUENCY_LIMIT) = 20.0


class ExternalTorque(_Strict):
    """Gaussian torque [N m] on each wheel, held for hold_time [s], on from t_on_* [s]."""

    variance: real(ge=0.0, le=TORQUE_LIMIT**2) = 0.0
    mean: Torque = 0.0
    hold_time: real(ge=MIN_HOLD_TIME, le=TIME_LIMIT) = 0.1
    t_on_right: Instant = 3.0
    t_on_left: Instant = 5.0

    @property
    def on(self) -> bool:
        """Whether samples are drawn at all (``ddmr.sim.disturbances``)."""
        return self.variance != 0.0 or self.mean != 0.0


class Disturbance(_Strict):
    """Table 5.4's disturbances; both are off by default."""

    matched: MatchedUncertainty = MatchedUncertainty()
    external: ExternalTorque = ExternalTorque()


def _printable(allowed: str) -> AfterValidator:
    """Text of printable characters (and those ``allowed``): no control characters, which
    would reach file names, figure titles and terminals."""

    def check(value: str) -> str:
        bad = next((c for c in value if not (c.isprintable() or c in allowed)), None)
        if bad is not None:
            raise ValueError(f"must be printable text, without {shown(bad)}")
        return value

    return AfterValidator(check)


def check_held_samples(sim: SimSettings, disturbance: Disturbance) -> None:
    """ValueError when the external torque would need more than ``MAX_HELD_SAMPLES`` samples
    per wheel (one per hold_time over t_final) [``ddmr.sim.disturbances``]."""
    ext = disturbance.external
    if ext.on and sim.t_final / ext.hold_time > MAX_HELD_SAMPLES:
        raise ValueError(
            f"disturbance.external.hold_time: {ext.hold_time:g} s over t_final = "
            f"{sim.t_final:g} s needs {sim.t_final / ext.hold_time:.3g} torque samples per "
            f"wheel (at most {MAX_HELD_SAMPLES:.0e}): raise hold_time")


Controller = Annotated[Union[OpenLoopController, CascadeController, MPCController],
                       Field(discriminator="type")]


def _type_discriminator(default: str):
    def pick(value):
        if isinstance(value, dict):
            return value.get("type", default)
        return getattr(value, "type", default)
    return pick


Reference = Annotated[
    Union[Annotated[CircleReference, Tag("circle")], Annotated[LineReference, Tag("line")],
          Annotated[FigureEightReference, Tag("figure-eight")],
          Annotated[WaypointsReference, Tag("waypoints")],
          Annotated[PlannedReference, Tag("planned")]],
    Discriminator(_type_discriminator("circle"))]


class Scenario(_Strict):
    """A complete experiment: robot, start, timing, controller, reference, disturbance, seed."""

    name: Annotated[str, Field(min_length=1, max_length=MAX_TEXT), _printable("")] = "custom"
    description: Annotated[str, Field(max_length=MAX_DESCRIPTION), _printable("\t\n")] = ""
    seed: Annotated[int, Field(ge=0, lt=SEED_END, strict=True)] = 0
    robot: RobotParams = RobotParams()
    initial: InitialState = InitialState()
    sim: SimSettings = SimSettings()
    controller: Controller = OpenLoopController()
    reference: Reference = CircleReference()
    disturbance: Disturbance = Disturbance()
    actuators: Actuators | None = None  # None: the ideal torque source (docs/actuators.md)
    limits: DriveLimits | None = None  # None: no rate, speed or acceleration limit
    map: MapConfig | None = None  # None: no obstacles, no collision checks (docs/navigation.md)
    sensing: Sensing | None = None  # None: the controller sees the exact state (docs/sensing.md)
    traction: Traction | None = None  # None: the wheels roll without slipping (docs/traction.md)

    @model_validator(mode="before")
    @classmethod
    def _robot_preset(cls, data: Any) -> Any:
        return expand_preset(data)  # the preset's motors, limits and torque limit, under ours

    @model_validator(mode="after")
    def _controller_fits(self) -> Scenario:
        ctrl = self.controller
        if self.limits is not None and isinstance(ctrl, OpenLoopController):
            raise ValueError("[limits] needs a cascade or MPC controller (the open loop applies "
                             "its torques as they are)")
        if isinstance(ctrl, MPCController):
            ratio = ctrl.period / self.sim.control_period
            if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
                raise ValueError(f"controller.period = {ctrl.period:g} s must be a whole "
                                 f"multiple of sim.control_period = "
                                 f"{self.sim.control_period:g} s")
        return self

    @model_validator(mode="after")
    def _held_samples(self) -> Scenario:
        check_held_samples(self.sim, self.disturbance)
        if self.sensing is not None:
            check_sensing(self.sensing, self.sim.control_period)
        if self.traction is not None:
            check_traction(self.traction, self.robot, self.sim)
        return self

    @model_validator(mode="after")
    def _plan_reference(self) -> Scenario:
        if isinstance(self.reference, PlannedReference):
            from ddmr.config.planned import plan_scenario
            plan_scenario(self)
        return self

    @model_validator(mode="after")
    def _reference_feasible(self) -> Scenario:
        from ddmr.config.references import kernel_kind
        from ddmr.kernel.references import check_feasible
        ref = self.reference
        if isinstance(ref, (WaypointsReference, PlannedReference)):
            vec = ref.as_vector()
            end = float(vec[2 + int(vec[0])])
            if self.sim.t_final > end + 1e-9:
                raise ValueError(
                    f"reference '{ref.type}' in scenario {shown(self.name)} ends at t = {end:g} s, "
                    f"before t_final = {self.sim.t_final:g} s: add waypoints, lower t_final or "
                    f"(without times) lower the speed")
        check_feasible(kernel_kind(ref), ref.as_vector(), self.sim.t_final,
                       name=ref.type, context=f" in scenario {shown(self.name)}")
        return self

    def with_overrides(self, overrides: str | Iterable[str] = (), /, **fields: Any) -> Scenario:
        """A validated copy: top-level ``fields`` replaced (``controller=ctrl``, models or
        plain data), then ``overrides`` applied (one ``"dotted.key=value"`` string or a list,
        as ``--set``). Raises ``ScenarioError`` naming the field, as loading a file does;
        unlike pydantic's ``model_copy(update=…)``, which skips validation."""
        from ddmr.config.loader import override_scenario

        return override_scenario(self, overrides, fields)

    @property
    def controller_model(self) -> RobotParams:
        """The robot parameters the controller uses (its ``model``, else the plant's)."""
        model = getattr(self.controller, "model", None)
        return model if model is not None else self.robot
