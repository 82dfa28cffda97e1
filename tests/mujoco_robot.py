"""A MuJoCo model of the ddmr robot, generated from its parameters (tests/test_mujoco.py).

A chassis on a free joint (mass m_c, centre of mass a ahead of the axle centre, yaw inertia
I_c), two wheels on hinge joints (sphere geoms of the wheel radius: one contact point each, under the wheel centre, as the ddmr model has it; a cylinder's two edge contacts would add a scrub torque against turning) about the axle (mass m_w, spin inertia I_w, inertia
I_m about a diameter) driven by torque motors, and a frictionless sphere caster at
``caster_x``. The floor and the caster have condim 1 (a pair takes the larger condim: only the wheels' contacts have friction); those take the elliptic (circle) friction cone with μ.
"""

from __future__ import annotations

import math

import numpy as np

from ddmr.config.params import RobotParams
from ddmr.config.traction import Traction


def mjcf(robot: RobotParams, traction: Traction, timestep: float = 1e-3,
         solref: float = 0.02) -> str:
    """The MJCF text of the robot; ``solref``: the contacts' time constant [s] (smaller:
    stiffer)."""
    m = robot.m_c + 2.0 * robot.m_w
    h_c = (m * traction.com_height - 2.0 * robot.m_w * robot.r) / robot.m_c  # chassis COM
    r, D, rc = robot.r, robot.D, 0.02
    wheel = ('<body name="{n}" pos="0 {y} 0"><joint name="{n}" type="hinge" axis="0 1 0" '
             'damping="0" armature="0"/><inertial pos="0 0 0" mass="{mw}" '
             'diaginertia="{im} {iw} {im}"/><geom type="sphere" size="{r}" '
             'friction="{mu} 0 0" condim="3"/></body>')
    return f"""<mujoco model="ddmr">
  <option timestep="{timestep}" integrator="RK4" cone="elliptic" gravity="0 0 -9.80665"/>
  <default><geom solref="{solref} 1" solimp="0.95 0.99 0.001"/></default>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 1" friction="{traction.mu} 0 0" condim="1"/>
    <body name="chassis" pos="0 0 {r}">
      <freejoint/>
      <inertial pos="{robot.a} 0 {h_c - r}" mass="{robot.m_c}"
                diaginertia="{robot.I_c} {robot.I_c} {robot.I_c}"/>
      <geom type="sphere" size="{rc}" pos="{traction.caster_x} 0 {rc - r}" condim="1"/>
      {wheel.format(n="right", y=-D, mw=robot.m_w, im=robot.I_m, iw=robot.I_w, r=r,
                    mu=traction.mu)}
      {wheel.format(n="left", y=D, mw=robot.m_w, im=robot.I_m, iw=robot.I_w, r=r,
                    mu=traction.mu)}
    </body>
  </worldbody>
  <contact><exclude body1="chassis" body2="right"/><exclude body1="chassis" body2="left"/>
  </contact>
  <actuator><motor joint="right" gear="1"/><motor joint="left" gear="1"/></actuator>
</mujoco>"""


def mujoco_run(robot: RobotParams, traction: Traction, tau_r: float, tau_l: float,
               duration: float, timestep: float = 1e-3, solref: float = 0.02,
               settle: float = 0.5) -> np.ndarray:
    """(x, y, θ) of the axle centre [m, m, rad] at the end of ``duration`` [s] under constant
    torques, after ``settle`` [s] at rest on the floor (the start's pose subtracted, rotated to
    heading 0)."""
    import mujoco

    model = mujoco.MjModel.from_xml_string(mjcf(robot, traction, timestep, solref))
    data = mujoco.MjData(model)
    for _ in range(int(round(settle / timestep))):
        mujoco.mj_step(model, data)
    start = _pose(data)
    data.ctrl[:] = (tau_r, tau_l)
    for _ in range(int(round(duration / timestep))):
        mujoco.mj_step(model, data)
    end = _pose(data)
    c, s = math.cos(start[2]), math.sin(start[2])
    dx, dy = end[0] - start[0], end[1] - start[1]
    return np.array([c * dx + s * dy, -s * dx + c * dy, end[2] - start[2]])


def _pose(data) -> tuple[float, float, float]:
    w, x, y, z = data.qpos[3:7]
    return (float(data.qpos[0]), float(data.qpos[1]),
            math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


class LoopController:
    """ddmr's controller of ``scenario``, stepped from outside: the composed loop's own
    controller stage (``ddmr.kernel.loop._controller_stage``) on a state given each period."""

    def __init__(self, scenario):
        from ddmr.sim.inputs import build_inputs

        k = build_inputs(scenario)
        self.inputs, self.loop = k, k.composition(lanes=1)
        self.W = np.zeros(self.loop.N_W)
        self.loop.pack_lane(self.W, 0, k.P, k.Pn, k.X0, k.outer_gains, k.inner_gains,
                            k.cascade, k.T)
        self.schedule = np.ascontiguousarray(k.schedule[None, :, :])
        self.n_sched = np.array([k.schedule.shape[0]], dtype=np.int64)
        self.sense = np.zeros((1, 0, 7))

    def step(self, k: int, X) -> tuple[float, float]:
        """The torques [N m] at sample k for the state X (x, y, θ, φ_r, φ_l, φ̇_r, φ̇_l)."""
        from ddmr.kernel.references import tracking_reference

        loop, inp, W = self.loop, self.inputs, self.W
        for j in range(7):
            W[loop.W_X + j] = X[j]
        t = k * inp.T
        ref = tracking_reference(inp.ref_kind, inp.refp, t)
        loop._controller_stage(W, t, inp.T, ref, self.schedule, self.n_sched, inp.ref_kind,
                               inp.refp, k, self.sense)
        return float(W[loop.W_TAU]), float(W[loop.W_TAU + 1])


def mujoco_closed_loop(scenario, solref: float = 0.02, settle: float = 0.5
                       ) -> tuple[np.ndarray, np.ndarray]:
    """The states X (n + 1, 7) of the MuJoCo robot (``scenario``'s robot and ``[traction]``)
    under ddmr's controller of ``scenario``, every control period T, the plant stepped at
    T / substeps; poses and wheel angles from the settled start, the heading's frame that of
    ``scenario.initial``; and the axle centre's sideways velocity w [m/s] (n + 1,)."""
    import mujoco

    sim = scenario.sim
    h = sim.control_period / sim.substeps
    model = mujoco.MjModel.from_xml_string(mjcf(scenario.robot, scenario.traction, h, solref))
    data = mujoco.MjData(model)
    for _ in range(int(round(settle / h))):
        mujoco.mj_step(model, data)
    start, wheels0 = _pose(data), (float(data.qpos[7]), float(data.qpos[8]))
    controller = LoopController(scenario)
    x0, y0, th0 = scenario.initial.x, scenario.initial.y, scenario.initial.theta
    turn = th0 - start[2]  # the engine's settled frame onto the scenario's start
    c, s = math.cos(turn), math.sin(turn)
    out, lateral = np.empty((sim.n_steps + 1, 7)), np.empty(sim.n_steps + 1)
    for k in range(sim.n_steps + 1):
        x, y, th = _pose(data)
        dx, dy = x - start[0], y - start[1]
        out[k] = (x0 + c * dx - s * dy, y0 + s * dx + c * dy, th + turn,
                  data.qpos[7] - wheels0[0], data.qpos[8] - wheels0[1], data.qvel[6],
                  data.qvel[7])
        lateral[k] = -math.sin(th) * data.qvel[0] + math.cos(th) * data.qvel[1]
        data.ctrl[:] = controller.step(k, out[k])
        for _ in range(sim.substeps):
            mujoco.mj_step(model, data)
    return out, lateral
