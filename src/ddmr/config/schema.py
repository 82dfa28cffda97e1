"""Typed, validated scenario objects (pydantic v2). A scenario is data: TOML in, these out.

Every model forbids unknown keys; every float must be finite unless a field says otherwise.
Defaults are the thesis's values (Tables 5.1, 5.3, 5.4) so that a scenario file only states what
differs from the thesis. The tables of the controller's laws are validated by models generated
from the laws' declarations (``ddmr.config.laws``), looked up by their ``law`` name in the
registry (``ddmr.config.registry``), so plug-in laws validate exactly like built-ins.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Annotated, Any, Literal, Union

from pydantic import (BaseModel, ConfigDict, Discriminator, Field, Tag, ValidationInfo,
                      field_validator, model_validator)
from pydantic_core import PydanticCustomError, core_schema

from ddmr.config.params import RobotParams

__all__ = [
    "Scenario", "InitialState", "SimSettings", "OpenLoopController", "CascadeController",
    "TorqueStep", "CircleReference", "MatchedUncertainty", "ExternalTorque", "Disturbance",
    "LineReference", "FigureEightReference", "WaypointsReference", "Reference", "LawTable",
]

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
PositiveFloat = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
NonNegFloat = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]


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
            try:
                law = (registry.outer_law(name) if kind == "outer"
                       else registry.inner_law(str(name)))
            except UserError as exc:
                raise PydanticCustomError("unknown_law", str(exc)) from None
            if kind == "inner" and name in registry.inner_presets():
                raise PydanticCustomError(
                    "law_preset", f"{name!r} names a preset, not a law: write law = "
                    f"{law.name!r} and set its gains (or use controller_config({name!r}))")
            return law_model(law).model_validate({**value, "law": law.name})

        return core_schema.no_info_plain_validator_function(
            validate, serialization=core_schema.plain_serializer_function_ser_schema(
                lambda v: v.model_dump(mode="python")))


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)


class InitialState(_Strict):
    """Initial pose [m, m, rad] and wheel angles [rad] and speeds [rad/s]."""

    x: FiniteFloat = 0.0
    y: FiniteFloat = 0.0
    theta: FiniteFloat = 0.0
    phi_r: FiniteFloat = 0.0
    phi_l: FiniteFloat = 0.0
    phi_r_dot: FiniteFloat = 0.0
    phi_l_dot: FiniteFloat = 0.0

    def as_tuple(self) -> tuple[float, ...]:
        return (self.x, self.y, self.theta, self.phi_r, self.phi_l, self.phi_r_dot, self.phi_l_dot)


class SimSettings(_Strict):
    """Duration t_final [s], control period [s] (zero-order hold), RK4 substeps per period."""

    t_final: PositiveFloat = 10.0
    control_period: PositiveFloat = 1e-3
    substeps: Annotated[int, Field(ge=1, le=1000)] = 4

    @model_validator(mode="after")
    def _whole_number_of_periods(self) -> SimSettings:
        n = self.t_final / self.control_period
        if abs(n - round(n)) > 1e-6 * max(1.0, n):
            raise ValueError(
                f"t_final ({self.t_final}) must be a whole number of control periods "
                f"({self.control_period})")
        if round(n) > 50_000_000:
            raise ValueError("t_final / control_period exceeds 5e7 steps")
        return self

    @property
    def n_steps(self) -> int:
        return int(round(self.t_final / self.control_period))


class TorqueStep(_Strict):
    """From time t [s] on, hold torques torque_right, torque_left [N m]."""

    t: Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
    torque_right: FiniteFloat = 0.0
    torque_left: FiniteFloat = 0.0


class OpenLoopController(_Strict):
    """Constant wheel torques [N m] from t = 0, optionally changed by later ``steps``."""

    type: Literal["open-loop"] = "open-loop"
    torque_right: FiniteFloat = 0.0
    torque_left: FiniteFloat = 0.0
    steps: list[TorqueStep] = []


class CascadeController(_Strict):
    """Outer kinematic law feeding an inner dynamic law (thesis Fig 4.1).

    ``outer``, ``inner``: the laws' tables, each with a ``law`` name (default: the thesis's
    laws) and that law's gains (docs/controllers.md).
    ``model``: the robot parameters the controller believes in (default: the plant's).
    ``torque_limit`` [N m]: actuator saturation (inf: none). ``guard_floor``: floor on |e| [rad]
    in G′(e)'s δ|e|^{δ−1}. ``derivative_filter`` [s]: time constant of the filtered derivative
    that gives φ̈_d (0: plain finite difference). ``desired_acceleration``: "filtered" (that
    derivative, the default) or "analytic" (the outer law's own time derivative of its command,
    for laws that declare one: docs/controller.md §5).
    """

    type: Literal["cascade"] = "cascade"
    outer: Annotated[Any, LawTable("outer")] = None
    inner: Annotated[Any, LawTable("inner")] = None
    model: RobotParams | None = None
    torque_limit: Annotated[float, Field(gt=0.0)] = math.inf
    guard_floor: PositiveFloat = 1e-4
    derivative_filter: Annotated[float, Field(ge=0.0, allow_inf_nan=False)] = 0.002
    desired_acceleration: Literal["filtered", "analytic"] = "filtered"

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
        if math.isnan(value):
            raise ValueError("must be a number (inf for no limit), got nan")
        return value


class CircleReference(_Strict):
    """x_d = c_x + R cos(Ωt + φ₀), y_d = c_y + R sin(Ωt + φ₀); Ω > 0 is counter-clockwise."""

    type: Literal["circle"] = "circle"
    center_x: FiniteFloat = 1.0
    center_y: FiniteFloat = 1.0
    radius: PositiveFloat = 1.0
    omega: FiniteFloat = 1.0
    phase: FiniteFloat = 0.0

    @field_validator("omega")
    @classmethod
    def _moving(cls, value: float) -> float:
        if value == 0.0:
            raise ValueError("must be non-zero: a circle with Ω = 0 is a point, not a trajectory")
        return value

    def as_vector(self):
        """The kernel's parameter vector (``ddmr.trajectories.circle_vector``)."""
        from ddmr.kernel.references import circle_vector
        return circle_vector(self.center_x, self.center_y, self.radius, self.omega, self.phase)


class LineReference(_Strict):
    """Straight line p_d = (x0, y0) + speed · t · (cos heading, sin heading); speed [m/s] > 0."""

    type: Literal["line"] = "line"
    x0: FiniteFloat = 0.0
    y0: FiniteFloat = 0.0
    heading: FiniteFloat = 0.0
    speed: PositiveFloat = 0.5

    def as_vector(self):
        from ddmr.kernel.references import line_vector
        return line_vector(self.x0, self.y0, self.heading, self.speed)


class FigureEightReference(_Strict):
    """Lemniscate of Gerono x_d = c_x + A sin(Ωt), y_d = c_y + A sin(Ωt) cos(Ωt);
    v_d ≥ 0.66 |AΩ| > 0 everywhere. A [m] > 0, Ω [rad/s] ≠ 0 (sign sets the direction)."""

    type: Literal["figure-eight"] = "figure-eight"
    center_x: FiniteFloat = 0.0
    center_y: FiniteFloat = 0.0
    amplitude: PositiveFloat = 2.0
    omega: FiniteFloat = 0.5

    @field_validator("omega")
    @classmethod
    def _moving(cls, value: float) -> float:
        if value == 0.0:
            raise ValueError("must be non-zero: a figure-eight with Ω = 0 does not move")
        return value

    def as_vector(self):
        from ddmr.kernel.references import figure_eight_vector
        return figure_eight_vector(self.center_x, self.center_y, self.amplitude, self.omega)


class WaypointsReference(_Strict):
    """A smooth path through ``points`` [(x, y) m] with a time law: ``times`` [s] per waypoint,
    or (when omitted) constant ``speed`` [m/s] along the chords. Interpolated by a spline of
    odd ``degree`` (5: continuous third derivative), starting/ending at ``speed`` along the
    first/last chord with zero acceleration."""

    type: Literal["waypoints"] = "waypoints"
    points: list[tuple[FiniteFloat, FiniteFloat]] = [(0.0, 0.0), (2.0, 1.0), (4.0, 0.0),
                                                     (6.0, 1.0)]
    times: list[FiniteFloat] | None = None
    speed: PositiveFloat = 0.5
    degree: Literal[3, 5, 7] = 5

    @model_validator(mode="after")
    def _buildable(self) -> WaypointsReference:
        self.as_vector()  # raises ValueError with the reason
        return self

    def as_vector(self):
        from ddmr.kernel.references import spline_vector
        return spline_vector(self.points, self.times, speed=self.speed, degree=self.degree)


class MatchedUncertainty(_Strict):
    """ρ(t) = amplitude · sin(frequency · t) [rad/s²] added to each wheel's acceleration."""

    amplitude: FiniteFloat = 0.0
    frequency: FiniteFloat = 20.0


class ExternalTorque(_Strict):
    """Gaussian torque [N m] on each wheel, held for hold_time [s], on from t_on_* [s]."""

    variance: Annotated[float, Field(ge=0.0, allow_inf_nan=False)] = 0.0
    mean: FiniteFloat = 0.0
    hold_time: PositiveFloat = 0.1
    t_on_right: Annotated[float, Field(ge=0.0, allow_inf_nan=False)] = 3.0
    t_on_left: Annotated[float, Field(ge=0.0, allow_inf_nan=False)] = 5.0


class Disturbance(_Strict):
    """Table 5.4's disturbances; both are off by default."""

    matched: MatchedUncertainty = MatchedUncertainty()
    external: ExternalTorque = ExternalTorque()


Controller = Annotated[Union[OpenLoopController, CascadeController], Field(discriminator="type")]
def _type_discriminator(default: str):
    def pick(value):
        if isinstance(value, dict):
            return value.get("type", default)
        return getattr(value, "type", default)
    return pick


Reference = Annotated[
    Union[Annotated[CircleReference, Tag("circle")], Annotated[LineReference, Tag("line")],
          Annotated[FigureEightReference, Tag("figure-eight")],
          Annotated[WaypointsReference, Tag("waypoints")]],
    Discriminator(_type_discriminator("circle"))]


class Scenario(_Strict):
    """A complete experiment: robot, start, timing, controller, reference, disturbance, seed."""

    name: str = "custom"
    description: str = ""
    seed: Annotated[int, Field(ge=0, strict=True)] = 0
    robot: RobotParams = RobotParams()
    initial: InitialState = InitialState()
    sim: SimSettings = SimSettings()
    controller: Controller = OpenLoopController()
    reference: Reference = CircleReference()
    disturbance: Disturbance = Disturbance()

    @model_validator(mode="after")
    def _reference_feasible(self) -> Scenario:
        from ddmr.kernel.references import REFERENCE_KINDS, check_feasible
        ref = self.reference
        if isinstance(ref, WaypointsReference):
            vec = ref.as_vector()
            end = float(vec[2 + int(vec[0])])
            if self.sim.t_final > end + 1e-9:
                raise ValueError(
                    f"reference 'waypoints' in scenario {self.name!r} ends at t = {end:g} s, "
                    f"before t_final = {self.sim.t_final:g} s: add waypoints, lower t_final or "
                    f"(without times) lower the speed")
        check_feasible(REFERENCE_KINDS[ref.type], ref.as_vector(), self.sim.t_final,
                       name=ref.type, context=f" in scenario {self.name!r}")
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
