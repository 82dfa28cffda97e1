"""Translate a validated ``Scenario`` into the arrays the compiled loop takes.

``build_inputs`` resolves the scenario's laws in the registry, lays out their gains, draws the
seeded disturbance samples and returns a ``RunInputs``; ``RunInputs.composition`` names the
compiled loop it needs (``ddmr.kernel.assemble``) and ``shared_key`` what runs must have in
common to share a lane group (time axis, reference, matched uncertainty).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from types import ModuleType

import numpy as np

from ddmr.config import registry
from ddmr.config.actuators import Actuators, motor_vector
from ddmr.config.laws import kernel_gains
from ddmr.config.params import RobotParams
from ddmr.config.saturation import limits_vector
from ddmr.config.sensing import ESTIMATORS, fix_lag, sensing_vector
from ddmr.config.traction import plant_substeps, traction_vector
from ddmr.config.schema import CascadeController, OpenLoopController, Scenario
from ddmr.errors import ScenarioError
from ddmr.kernel import assemble
from ddmr.kernel.traction import traction_constants
from ddmr.kernel.laws.declaration import InnerLaw, OuterLaw
from ddmr.config.references import kernel_kind
from ddmr.sim.disturbances import external_torque_samples, matched_vector
from ddmr.sim.sensing import sensing_draws
from ddmr.sim.timing import jitter_substeps

__all__ = ["RunInputs", "build_inputs", "with_rotor"]


@dataclass(frozen=True, eq=False)
class RunInputs:
    """Everything one run's kernel call needs, as arrays (SI units).

    P, Pn: plant and controller-model parameters (``ddmr.kernel.model.parameters``); X0: initial
    state; outer_gains, inner_gains: the laws' gains in declaration order; cascade: (guard
    floor [rad], torque limit [N m], derivative filter [s]); T [s], substeps, n_steps; the
    reference kind and vector; matched: (A_r, f_r, A_l, f_l) of ρ(t); ext_samples (2, n) [N m]
    and ext_cfg (hold [s], t_on_r [s], t_on_l [s]); schedule (rows, 3) of an open loop;
    actuators: whether the motors and drivers run (their constants then follow ``cascade``);
    limits: whether the drive's limits, anti-windup or governor run (their constants last);
    delay: the computation delay [control periods]; jitter: the substep (n_steps + 1,) int64 at
    which each period's torques take over, (0,) without jitter (``ddmr.sim.timing``); sensing:
    0 none, 1 odometry, 2 EKF (its constants last in ``cascade``), fix_lag: the fix's latency
    [control periods], sense: the sensors' draws (n_steps + 1, 7), (0, 7) without
    (``ddmr.sim.sensing``); traction: whether the wheels may slip (the traction vector last in
    ``cascade``, docs/traction.md; ``substeps`` then counts the contact's RK4 steps).
    """

    outer: OuterLaw
    inner: InnerLaw
    open_loop: bool
    P: np.ndarray
    Pn: np.ndarray
    X0: np.ndarray
    outer_gains: np.ndarray
    inner_gains: np.ndarray
    cascade: np.ndarray
    T: float
    substeps: int
    n_steps: int
    ref_kind: int
    refp: np.ndarray
    matched: np.ndarray
    ext_samples: np.ndarray
    ext_cfg: np.ndarray
    schedule: np.ndarray
    actuators: bool = False
    limits: bool = False
    delay: int = 0
    jitter: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    sensing: int = 0
    fix_lag: int = 0
    sense: np.ndarray = field(default_factory=lambda: np.zeros((0, 7)))
    traction: bool = False

    @property
    def jittered(self) -> bool:
        """Whether the control instants are jittered (a compiled-in choice)."""
        return self.jitter.shape[0] > 0

    @property
    def analytic(self) -> bool:
        """Whether φ̈_d comes from the outer law's rates (``cascade[3]``), a compiled-in choice."""
        return bool(self.cascade[3] != 0.0)

    def composition(self, lanes: int = 1) -> ModuleType:
        """The compiled loop of this run's controller with ``lanes`` lanes."""
        return assemble.composition(self.outer, self.inner, open_loop=self.open_loop,
                                    lanes=lanes, actuators=self.actuators,
                                    analytic=self.analytic, limits=self.limits,
                                    delay=self.delay, jitter=self.jittered,
                                    sensing=self.sensing, fix_lag=self.fix_lag,
                                    traction=self.traction)

    def compile_estimate(self, lanes: int = 1) -> float | None:
        """About how long a first call of this run's loop compiles [s], None when compiled."""
        return assemble.needs_compiling(self.outer, self.inner, open_loop=self.open_loop,
                                        lanes=lanes, actuators=self.actuators,
                                        analytic=self.analytic, limits=self.limits,
                                        delay=self.delay, jitter=self.jittered,
                                        sensing=self.sensing, fix_lag=self.fix_lag,
                                    traction=self.traction)

    @property
    def controller_name(self) -> str:
        """``OUTER+INNER`` (or ``open-loop``) for messages."""
        return "open-loop" if self.open_loop else f"{self.outer.name}+{self.inner.name}"

    @cached_property
    def composition_key(self) -> tuple:
        return (id(self.outer), id(self.inner), self.open_loop, self.actuators, self.analytic,
                self.limits, self.delay, self.jittered, self.sensing, self.fix_lag, self.traction)

    @cached_property
    def shared_key(self) -> tuple:
        """What the runs of one kernel call must share."""
        return (self.composition_key, self.T, self.substeps, self.n_steps, self.ref_kind,
                self.refp.tobytes(), self.matched.tobytes())

    def shared(self) -> tuple:
        return (self.T, self.substeps, self.n_steps, self.ref_kind, self.refp, self.matched)


def _schedule(ctrl: OpenLoopController) -> np.ndarray:
    rows = [(0.0, ctrl.torque_right, ctrl.torque_left)]
    rows += [(s.t, s.torque_right, s.torque_left) for s in sorted(ctrl.steps, key=lambda s: s.t)]
    return np.array(rows, dtype=np.float64)


def with_rotor(params: RobotParams, act: Actuators | None) -> RobotParams:
    """``params`` with N² J_m [kg m²] added to the wheel's spin inertia I_w (as they are without
    actuators)."""
    if act is None:
        return params
    motor = act.motor
    return params.model_copy(update={"I_w": params.I_w
                                     + motor.gear_ratio ** 2 * motor.rotor_inertia})


def _limited(scenario: Scenario) -> bool:
    """Whether the run needs the loop with limits: a ``[limits]`` table, an anti-windup or a
    governor (a cascade's; the configuration refuses them for an open loop)."""
    ctrl = scenario.controller
    return isinstance(ctrl, CascadeController) and (
        scenario.limits is not None or ctrl.anti_windup != "none" or ctrl.governor is not None)


def build_inputs(scenario: Scenario, seed: int | np.random.SeedSequence | None = None
                 ) -> RunInputs:
    """Kernel inputs for ``scenario``; ``seed`` overrides the scenario's seed (sweeps pass a
    spawned ``SeedSequence``)."""
    ctrl = scenario.controller
    if getattr(ctrl, "type", None) == "mpc":
        raise ScenarioError("controller type 'mpc' runs in ddmr's Python loop "
                            "(ddmr.simulate, docs/mpc.md), not in the compiled kernel")
    if isinstance(ctrl, CascadeController):
        outer = registry.outer_law(ctrl.outer.law)
        inner = registry.inner_law(ctrl.inner.law)
        og = kernel_gains(outer, ctrl.outer)
        ig = kernel_gains(inner, ctrl.inner)
        cascade = np.array([ctrl.guard_floor, ctrl.torque_limit, ctrl.derivative_filter,
                            float(ctrl.desired_acceleration == "analytic")])
        schedule = np.zeros((0, 3))
        open_loop = False
    else:
        outer = registry.outer_law(registry.DEFAULT_OUTER)
        inner = registry.inner_law(registry.DEFAULT_INNER)
        og = np.zeros(len(outer.gains))
        ig = np.zeros(len(inner.gains))
        cascade = np.array([1e-4, math.inf, 0.0, 0.0])
        schedule = _schedule(ctrl)
        open_loop = True
    robot, model = scenario.robot, scenario.controller_model
    act = scenario.actuators
    sim = scenario.sim
    traction = scenario.traction
    substeps = plant_substeps(sim, traction)
    if act is not None:  # the rotor's inertia, reflected through the gearbox, spins with the wheel
        cascade = np.concatenate([cascade, motor_vector(act, sim.control_period, substeps)])
        robot, model = with_rotor(robot, act), with_rotor(model, act)
    limited = _limited(scenario)
    if limited:
        cascade = np.concatenate([cascade, limits_vector(
            scenario.limits, ctrl.anti_windup, ctrl.anti_windup_time, ctrl.governor)])
    sensing = scenario.sensing
    if sensing is not None:
        cascade = np.concatenate([cascade, sensing_vector(sensing, scenario.sim.control_period)])
    if traction is not None:
        cascade = np.concatenate([cascade, traction_constants(robot.as_array(),
                                                              traction_vector(traction))])
    ref = scenario.reference
    ext = scenario.disturbance.external
    matched = scenario.disturbance.matched
    seed = scenario.seed if seed is None else seed
    samples = external_torque_samples(ext.variance, ext.mean, ext.hold_time, sim.t_final, seed)
    return RunInputs(
        outer=outer, inner=inner, open_loop=open_loop, P=robot.as_array(), Pn=model.as_array(),
        X0=np.array(scenario.initial.as_tuple(), dtype=np.float64), outer_gains=og,
        inner_gains=ig, cascade=cascade, T=float(scenario.sim.control_period),
        substeps=substeps, n_steps=int(scenario.sim.n_steps),
        ref_kind=kernel_kind(ref), refp=np.asarray(ref.as_vector(), dtype=np.float64),
        matched=matched_vector(matched.amplitude, matched.frequency), ext_samples=samples,
        ext_cfg=np.array([ext.hold_time, ext.t_on_right, ext.t_on_left]), schedule=schedule,
        actuators=act is not None, limits=limited, delay=int(sim.delay),
        jitter=jitter_substeps(sim.jitter, sim.control_period, substeps, sim.n_steps + 1, seed),
        sensing=0 if sensing is None else 1 + ESTIMATORS.index(sensing.estimator),
        fix_lag=fix_lag(None if sensing is None else sensing.fix, sim.control_period),
        sense=sensing_draws(sensing, sim.control_period, sim.n_steps + 1, seed),
        traction=traction is not None)
