"""Wheel slip (docs/traction.md): the ``[traction]`` table of the traction plant.

Each wheel's contact force is the linear slip law −N_z (k_x s_x, k_y s_y) of its slip velocity
s [m/s], cut to the friction circle μ N_z (a brush model with its parabolic pressure replaced by
the linear-then-sliding simplification, Pacejka, *Tire and Vehicle Dynamics*, §3.2). The normal
loads N_z come from the robot's centre of mass (``RobotParams.a``), the caster's position and the
centre of mass's height, which the thesis does not give: the defaults below are documented
guesses for its robot. The caster carries load and swivels freely.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import ValidationError

from ddmr.config.numbers import (MAX_TOTAL_SUBSTEPS, POSITION_LIMIT, StrictModel as _Strict,
                                 integer, real)
from ddmr.config.params import RobotParams
from ddmr.errors import ScenarioError

__all__ = ["Traction", "traction_vector", "parse_traction", "check_traction", "plant_substeps",
           "STANDARD_GRAVITY"]

STANDARD_GRAVITY = 9.80665  # [m/s²]
STIFFNESS_LIMIT = 1e9  # [s/m]


class Traction(_Strict):
    """mu: friction coefficient (> 0); stiffness_long, stiffness_lat [s/m]: the force per unit
    load per unit slip velocity, forward and sideways (> 0); caster_x [m]: the caster's contact
    point ahead of the axle centre (negative: behind it), on the side of the centre of mass
    (offset m_c a/m) and beyond it, so that the wheels and the caster each carry a share;
    com_height [m]: the centre of mass above the ground (≥ 0: 0 means no load transfer);
    substeps: RK4 steps of the contact per plant step of the ideal model (≥ 1); mu_left: the
    left wheel's friction coefficient on a split-μ floor (the two wheels on different surfaces;
    default: mu)."""

    mu: real(gt=0.0, le=100.0) = 0.8
    mu_left: real(gt=0.0, le=100.0) | None = None
    stiffness_long: real(gt=0.0, le=STIFFNESS_LIMIT) = 50.0
    stiffness_lat: real(gt=0.0, le=STIFFNESS_LIMIT) = 50.0
    caster_x: real(ge=-POSITION_LIMIT, le=POSITION_LIMIT) = 0.3
    com_height: real(ge=0.0, le=POSITION_LIMIT) = 0.1
    substeps: integer(ge=1, le=10_000) = 1


class _Table(_Strict):
    traction: Traction


def parse_traction(data: dict[str, Any], robot: RobotParams | None = None,
                   origin: str = "") -> Traction:
    """``data`` (the table's keys) as a ``Traction``; ``ScenarioError`` naming ``traction.FIELD``
    for a bad value, or ``traction.caster_x`` when the caster would carry no load."""
    from ddmr.config.messages import describe_validation_error  # it imports the schema, ours

    try:
        table = _Table.model_validate({"traction": data}).traction
    except ValidationError as exc:
        raise ScenarioError(describe_validation_error(exc, data, origin)) from None
    try:
        check_traction(table, robot or RobotParams())
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    return table


def check_traction(table: Traction, robot: RobotParams, sim: Any = None) -> None:
    """ValueError naming ``traction.caster_x`` when the caster would not share the weight with
    the wheels (it must lie on the centre of mass's side of the axle and beyond it), or
    ``traction.substeps`` when the contact's RK4 steps over the run (``sim``: its
    ``SimSettings``) exceed ``MAX_TOTAL_SUBSTEPS``."""
    offset = robot.m_c * robot.a / (robot.m_c + 2.0 * robot.m_w)
    x_k = table.caster_x
    if not (x_k != 0.0 and 0.0 <= offset / x_k < 1.0):
        raise ValueError(f"traction.caster_x: the caster must lie on the centre of mass's side "
                         f"of the axle and beyond it (the centre of mass is {offset:g} m from "
                         f"the axle, + ahead), got {x_k:g} m")
    if sim is not None and sim.n_steps * plant_substeps(sim, table) > MAX_TOTAL_SUBSTEPS:
        raise ValueError(f"traction.substeps: {table.substeps} contact steps per plant step "
                         f"give {sim.n_steps * plant_substeps(sim, table):.3g} RK4 steps "
                         f"over the run (at most {MAX_TOTAL_SUBSTEPS:.0e}): lower it")


def plant_substeps(sim: Any, table: Traction | None) -> int:
    """RK4 steps of the plant per control period: ``sim.substeps``, times the contact's
    ``substeps`` when the wheels may slip (``table`` not None)."""
    return int(sim.substeps) * (1 if table is None else int(table.substeps))


def traction_vector(table: Traction, g: float = STANDARD_GRAVITY) -> np.ndarray:
    """The kernel's traction vector (``ddmr.kernel.traction.TRACTION_NAMES``)."""
    mu_left = table.mu if table.mu_left is None else table.mu_left
    return np.array([table.mu, table.stiffness_long, table.stiffness_lat, table.caster_x,
                     table.com_height, g, mu_left], dtype=np.float64)
