"""Typed, validated scenario objects (pydantic v2). A scenario is data: TOML in, these out.

Every model forbids unknown keys; every float must be finite unless a field says otherwise.
Defaults are the thesis's values (Tables 5.1, 5.3, 5.4) so that a scenario file only states what
differs from the thesis.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal, Union

from pydantic import (BaseModel, ConfigDict, Discriminator, Field, Tag, field_validator,
                      model_validator)

from ddmr.params import RobotParams

__all__ = [
    "Scenario", "InitialState", "SimSettings", "Surface", "ThesisOuter", "GftsmcQrInner",
    "OpenLoopController", "CascadeController", "TorqueStep", "CircleReference",
    "MatchedUncertainty", "ExternalTorque", "Disturbance",
    "KanayamaOuter", "SmcOuter", "GftsmAnyOuter", "OuterLaw",
    "PidInner", "ComputedTorqueInner", "SmcInner", "TsmcInner", "NtsmcInner", "GftExpInner",
    "SuperTwistingInner", "BacksteppingInner", "InnerLaw",
    "LineReference", "FigureEightReference", "WaypointsReference", "Reference",
]

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
PositiveFloat = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
NonNegFloat = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
OddInt = Annotated[int, Field(gt=0)]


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


class Surface(_Strict):
    """GFT sliding-surface gains (eq 2.34): α, β, η₁, η₂ > 0, ε ≥ 0, 0 < δ < 1."""

    alpha: PositiveFloat = 5.0
    beta: PositiveFloat = 1.0
    eta1: PositiveFloat = 1.2
    eta2: PositiveFloat = 1.4
    epsilon: Annotated[float, Field(ge=0.0, allow_inf_nan=False)] = 1.0
    delta: Annotated[float, Field(gt=0.0, lt=1.0)] = 0.6

    def as_tuple(self) -> tuple[float, ...]:
        return (self.alpha, self.beta, self.eta1, self.eta2, self.epsilon, self.delta)


class ThesisOuter(_Strict):
    """The thesis's GFTSM kinematic law (eq 4.18)."""

    law: Literal["thesis-gftsm"] = "thesis-gftsm"
    rotational: Surface = Surface()
    translational: Surface = Surface(alpha=10.0)


class GftsmcQrInner(_Strict):
    """The thesis's per-wheel GFTSMC with the quick reaching law (eqs 4.23-4.30, corrected)."""

    law: Literal["gftsmc-qr"] = "gftsmc-qr"
    variant: Literal["corrected", "thesis-literal"] = "corrected"
    surface: Surface = Surface()
    k1: PositiveFloat = 2.0
    k2: PositiveFloat = 3.0
    f0: PositiveFloat = 0.5
    f1: PositiveFloat = 1.3
    f2: PositiveFloat = 0.5
    rho: Annotated[int, Field(gt=0)] = 600
    lam: PositiveFloat = 400.0
    sigma: Annotated[float, Field(ge=0.0, allow_inf_nan=False)] = 0.5
    rho_max: Annotated[float, Field(ge=0.0, allow_inf_nan=False)] = 10.0

    @field_validator("rho")
    @classmethod
    def _even(cls, value: int) -> int:
        if value % 2:
            raise ValueError(f"must be a positive even integer, got {value}")
        return value


class KanayamaOuter(_Strict):
    """Kanayama et al. (1990): v_c = v_d cos θ_e + k_x x_e, ω_c = ω_d + v_d (k_y y_e + k_θ sin θ_e).

    Gains k_x [1/s], k_y [1/m²], k_θ [1/m]; defaults tuned once on the thesis circle
    (docs/controllers.md)."""

    law: Literal["kanayama"] = "kanayama"
    k_x: PositiveFloat = 5.0
    k_y: PositiveFloat = 6.25
    k_theta: PositiveFloat = 5.0


class SmcOuter(_Strict):
    """Classical kinematic SMC with boundary layers (Yang & Kim 1999 style): surfaces
    s₁ = x_e, s₂ = θ_e + arctan(k₀ y_e), reaching ṡᵢ = −qᵢ sᵢ − pᵢ sat(sᵢ/φᵢ).

    k₀ [1/m], q₁, q₂ [1/s], p₁ [m/s], p₂ [rad/s], φ₁ [m], φ₂ [rad] (boundary-layer widths;
    φ = 0 gives sign)."""

    law: Literal["smc"] = "smc"
    k0: PositiveFloat = 2.5
    q1: PositiveFloat = 2.5
    p1: NonNegFloat = 0.5
    phi1: NonNegFloat = 0.05
    q2: PositiveFloat = 2.5
    p2: NonNegFloat = 1.0
    phi2: NonNegFloat = 0.05


class GftsmAnyOuter(_Strict):
    """GFTSM kinematic law for any ω_d (new; docs/controllers.md): surfaces σ_x = x_e,
    σ_θ = θ_e + arctan(k₀ y_e), N = 1 + (k₀ y_e)²,
    v_c = v_d cos θ_e + G_trans(x_e), ω_c = ω_d + k₀(v_d sin θ_e − ω_d x_e)/N + G_rot(σ_θ).
    k₀ [1/m]; the surfaces default to the thesis's (Table 5.3)."""

    law: Literal["gftsm-any"] = "gftsm-any"
    rotational: Surface = Surface()
    translational: Surface = Surface(alpha=10.0)
    k0: PositiveFloat = 4.0


class PidInner(_Strict):
    """Model-free PID on each wheel's speed error ė = φ̇_d − φ̇:
    τ = k_p ė + k_i ∫ė dt + k_d (φ̈_d − φ̈_filtered), with clamping anti-windup at the torque
    limit. k_p [N m s/rad], k_i [N m/rad], k_d [N m s²/rad], filter [s] on the measured φ̈."""

    law: Literal["pid"] = "pid"
    kp: PositiveFloat = 1.5
    ki: NonNegFloat = 9.375
    kd: NonNegFloat = 0.0
    filter: NonNegFloat = 0.002


class ComputedTorqueInner(_Strict):
    """Computed-torque PD: τ = M̄(φ̈_d + k_d ė + k_p e) + V̄η; k_p [1/s²], k_d [1/s]."""

    law: Literal["computed-torque"] = "computed-torque"
    kp: PositiveFloat = 400.0
    kd: PositiveFloat = 40.0


class SmcInner(_Strict):
    """Classical SMC (Slotine & Li 1991): s = ė + λe,
    τ = M̄(φ̈_d + λė + k s + η sat(s/φ)) + V̄η; φ = boundary_layer [rad/s], 0 gives sign(s).
    λ [1/s], k [1/s], η [rad/s²]."""

    law: Literal["smc"] = "smc"
    lam: PositiveFloat = 40.0
    k: NonNegFloat = 10.0
    eta: NonNegFloat = 10.5
    boundary_layer: NonNegFloat = 0.05


class TsmcInner(_Strict):
    """Terminal SMC: s = ė + β|e|^{q/p} sign e (q < p odd),
    τ = M̄(φ̈_d + β(q/p)|e|^{q/p−1}ė + k s + η sat(s/φ)) + V̄η, |e| floored at the cascade's
    guard_floor in |e|^{q/p−1} (counted like the GFT guard)."""

    law: Literal["tsmc"] = "tsmc"
    beta: PositiveFloat = 20.0
    q: OddInt = 3
    p: OddInt = 5
    k: NonNegFloat = 10.0
    eta: NonNegFloat = 10.5
    boundary_layer: NonNegFloat = 0.0

    @model_validator(mode="after")
    def _exponent(self) -> TsmcInner:
        if self.q % 2 == 0 or self.p % 2 == 0 or not self.q < self.p:
            raise ValueError(f"q and p must be odd with q < p, got q={self.q}, p={self.p}")
        return self


class NtsmcInner(_Strict):
    """Non-singular terminal SMC (Feng, Yu & Man 2002): s = e + (1/β)|ė|^{p/q} sign ė,
    1 < p/q < 2 (p, q odd); τ = M̄(φ̈_d + β(q/p)|ė|^{2−p/q} sign ė + k s + η sat(s/φ)) + V̄η."""

    law: Literal["ntsmc"] = "ntsmc"
    beta: PositiveFloat = 40.0
    p: OddInt = 5
    q: OddInt = 3
    k: NonNegFloat = 20.0
    eta: NonNegFloat = 10.5
    boundary_layer: NonNegFloat = 0.0

    @model_validator(mode="after")
    def _exponent(self) -> NtsmcInner:
        if self.q % 2 == 0 or self.p % 2 == 0 or not 1.0 < self.p / self.q < 2.0:
            raise ValueError(f"p and q must be odd with 1 < p/q < 2, got p={self.p}, q={self.q}")
        return self


class GftExpInner(_Strict):
    """The thesis GFT surface s = ė + G(e) with a plain exponential reaching law
    ṡ = −k s − η sign s: τ = M̄(φ̈_d + G′(e)ė + k s + η sign s) + V̄η. k [1/s], η [rad/s²]."""

    law: Literal["gft-exp"] = "gft-exp"
    surface: Surface = Surface()
    k: NonNegFloat = 10.0
    eta: NonNegFloat = 10.5


class SuperTwistingInner(_Strict):
    """Super-twisting (Levant 1993) on s = ė + λe:
    τ = M̄(φ̈_d + λė + k₁|s|^{1/2} sign s + w) + V̄η, ẇ = k₂ sign s.
    λ [1/s], k₁ [(rad/s)^{1/2}/s], k₂ [rad/s³]."""

    law: Literal["super-twisting"] = "super-twisting"
    lam: PositiveFloat = 40.0
    k1: PositiveFloat = 30.0
    k2: PositiveFloat = 220.0


class BacksteppingInner(_Strict):
    """Torque-level backstepping (Fierro & Lewis 1997): computed torque on body velocities,
    a = (v̇_c + k_v (v_c − v), ω̇_c + k_ω (ω_c − ω)) mapped to wheel accelerations, τ = M̄ u + V̄η.
    k_v, k_ω [1/s]."""

    law: Literal["backstepping"] = "backstepping"
    k_v: PositiveFloat = 50.0
    k_omega: PositiveFloat = 50.0


def _law_discriminator(default: str):
    def pick(value):
        if isinstance(value, dict):
            return value.get("law", default)
        return getattr(value, "law", default)
    return pick


OuterLaw = Annotated[
    Union[Annotated[ThesisOuter, Tag("thesis-gftsm")], Annotated[KanayamaOuter, Tag("kanayama")],
          Annotated[SmcOuter, Tag("smc")], Annotated[GftsmAnyOuter, Tag("gftsm-any")]],
    Discriminator(_law_discriminator("thesis-gftsm"))]
InnerLaw = Annotated[
    Union[Annotated[GftsmcQrInner, Tag("gftsmc-qr")], Annotated[PidInner, Tag("pid")],
          Annotated[ComputedTorqueInner, Tag("computed-torque")], Annotated[SmcInner, Tag("smc")],
          Annotated[TsmcInner, Tag("tsmc")], Annotated[NtsmcInner, Tag("ntsmc")],
          Annotated[GftExpInner, Tag("gft-exp")],
          Annotated[SuperTwistingInner, Tag("super-twisting")],
          Annotated[BacksteppingInner, Tag("backstepping")]],
    Discriminator(_law_discriminator("gftsmc-qr"))]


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

    ``model``: the robot parameters the controller believes in (default: the plant's).
    ``torque_limit`` [N m]: actuator saturation (inf: none). ``guard_floor``: floor on |e| [rad]
    in G′(e)'s δ|e|^{δ−1}. ``derivative_filter`` [s]: time constant of the filtered derivative
    that gives φ̈_d (0: plain finite difference).
    """

    type: Literal["cascade"] = "cascade"
    outer: OuterLaw = ThesisOuter()
    inner: InnerLaw = GftsmcQrInner()
    model: RobotParams | None = None
    torque_limit: Annotated[float, Field(gt=0.0)] = math.inf
    guard_floor: PositiveFloat = 1e-4
    derivative_filter: Annotated[float, Field(ge=0.0, allow_inf_nan=False)] = 0.002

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

    @property
    def controller_model(self) -> RobotParams:
        """The robot parameters the controller uses (its ``model``, else the plant's)."""
        model = getattr(self.controller, "model", None)
        return model if model is not None else self.robot
