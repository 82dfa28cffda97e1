"""``[controller] type = "mpc"``: a constrained nonlinear model-predictive controller
(docs/mpc.md).

It plans wheel torques over a horizon of ``horizon`` steps of ``period`` [s] on the controller's
model of the robot (multiple shooting, RK4), minimising the weighted tracking error and effort,
within the torque limit, the wheel-speed and acceleration limits of ``[limits]`` and, with
``[actuators]``, the supply voltage. It runs in ddmr's Python loop (``ddmr.sim.pyloop``), not in
fast mode.

``MPC_GAINS`` declares which of its fields ``ddmr tune`` searches, on which ranges and scales
(the laws' ``Gain`` declaration; docs/tuning.md): the state weights and the terminal factor, on
log scales. ``r_tau`` is the cost's scale and is not searched (the optimum depends only on the
weights' ratios; ``--bound controller.r_tau=LOW:HIGH`` adds it), nor is ``horizon`` (it sets
the solve time; ``--bound controller.horizon=LOW:HIGH`` adds it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from pydantic import field_validator

from ddmr.config.numbers import (GAIN_LIMIT, TORQUE_LIMIT, StrictModel as _Strict, integer,
                                 limit_or_inf, real)
from ddmr.config.params import RobotParams
from ddmr.kernel.laws.declaration import Gain

__all__ = ["MPCController", "MAX_HORIZON", "MPC_GAINS", "MPCGains"]

MAX_HORIZON = 200  # steps: beyond, one solve takes seconds


class MPCController(_Strict):
    """horizon N (steps), period [s] (a whole multiple of the control period, checked against
    the scenario), weights: position q_pos [1/m²], heading q_theta [1/rad²], wheel-speed error
    q_speed [s²/rad²] against the reference's wheel speeds, effort r_tau [1/(N m)²], terminal
    weight factor (times the stage weights at the last step); torque_limit [N m] (inf: the
    scenario's limits only); max_iter of IPOPT per solve; rk4_steps per period of the model's
    discretisation (the plant's RK4 with a step of period/rk4_steps); model: the robot it
    believes in; jit: compile the problem's functions with CasADi's JIT through the system C
    compiler (a few seconds when a run starts; faster solves, docs/mpc.md)."""

    type: Literal["mpc"] = "mpc"
    horizon: integer(ge=2, le=MAX_HORIZON) = 10
    period: real(gt=0.0, le=10.0) = 0.05
    q_pos: real(ge=0.0, le=GAIN_LIMIT) = 100.0
    q_theta: real(ge=0.0, le=GAIN_LIMIT) = 10.0
    q_speed: real(ge=0.0, le=GAIN_LIMIT) = 0.01
    r_tau: real(gt=0.0, le=GAIN_LIMIT) = 0.01
    terminal: real(ge=0.0, le=GAIN_LIMIT) = 10.0
    torque_limit: real(finite=False, gt=0.0) = math.inf
    max_iter: integer(ge=1, le=10_000) = 50
    rk4_steps: integer(ge=1, le=100) = 2
    model: RobotParams | None = None
    jit: bool = False

    @field_validator("torque_limit")
    @classmethod
    def _limit(cls, value: float) -> float:
        return limit_or_inf(value, TORQUE_LIMIT, "N m")


@dataclass(frozen=True)
class MPCGains:
    """The tunable fields of ``MPCController`` as a law declares its gains (``gains``,
    ``gain_names``, ``gain``: what ``ddmr.studies.tune`` reads); scenario keys
    ``controller.<name>``."""

    gains: tuple[Gain, ...]

    @property
    def gain_names(self) -> tuple[str, ...]:
        return tuple(g.name for g in self.gains)

    def gain(self, name: str) -> Gain:
        return next(g for g in self.gains if g.name == name)


def _weight(name: str, unit: str, doc: str, search: tuple[float, float] | None,
            low_open: bool = False) -> Gain:
    field = MPCController.model_fields[name]
    return Gain(name, unit, field.default, doc, low=0.0, high=GAIN_LIMIT, low_open=low_open,
                search=search, scale="log")


# search ranges: two decades either side of the defaults (four for q_speed, whose default
# barely weighs), on log scales
MPC_GAINS = MPCGains((
    _weight("q_pos", "1/m²", "position error weight", (1.0, 1e4)),
    _weight("q_theta", "1/rad²", "heading error weight", (0.1, 1e3)),
    _weight("q_speed", "s²/rad²", "wheel-speed error weight", (1e-4, 10.0)),
    _weight("terminal", "1", "terminal weight factor", (0.1, 1e3)),
    _weight("r_tau", "1/(N m)²", "effort weight (the cost's scale)", None, low_open=True),
    Gain("horizon", "steps", MPCController.model_fields["horizon"].default,
         "prediction horizon", low=2, high=MAX_HORIZON, integer="any"),
))
