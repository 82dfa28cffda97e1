"""Open-loop runs of the traction plant beside the ideal one (docs/traction.md).

``traction_run`` drives ``ddmr.kernel.traction`` under held wheel torques; ``ideal_states``
drives the ideal plant under the same torques, for comparisons. Each returns the states at the
control instants 0, T, …, n T.
"""

from __future__ import annotations

import numpy as np

from ddmr.config.params import RobotParams
from ddmr.config.traction import Traction, traction_vector
from ddmr.kernel import traction as kernel

__all__ = ["held_torques", "traction_states", "ideal_states", "traction_energy"]


def held_torques(tau_r: float, tau_l: float, n_steps: int) -> np.ndarray:
    """Constant torques (n_steps, 2) [N m]."""
    return np.tile(np.array([tau_r, tau_l], dtype=np.float64), (int(n_steps), 1))


def traction_states(robot: RobotParams, traction: Traction, tau: np.ndarray, T: float,
                    substeps: int = 1, X0: np.ndarray | None = None) -> np.ndarray:
    """(n + 1, 10) states Z of the traction plant from X0 (at rest by default), each control
    period T [s] in ``substeps`` × ``traction.substeps`` RK4 steps."""
    P = robot.as_array()
    x0 = np.zeros(7) if X0 is None else np.asarray(X0, dtype=np.float64)
    TP = kernel.traction_constants(P, traction_vector(traction))
    return kernel.traction_run(P, TP, kernel.initial_traction(P, x0),
                               np.ascontiguousarray(tau, dtype=np.float64), float(T),
                               int(substeps) * traction.substeps)


def ideal_states(robot: RobotParams, tau: np.ndarray, T: float, substeps: int = 1,
                 X0: np.ndarray | None = None) -> np.ndarray:
    """(n + 1, 7) states X of the ideal (rolling, no-slip) plant under the same torques."""
    x0 = np.zeros(7) if X0 is None else np.asarray(X0, dtype=np.float64)
    return kernel.ideal_run(robot.as_array(), x0, np.ascontiguousarray(tau, dtype=np.float64),
                            float(T), int(substeps))


def traction_energy(robot: RobotParams, Z: np.ndarray) -> np.ndarray:
    """The kinetic energy [J] of each state of ``Z`` (n, 10): body (mass m, centre of mass
    m_c a/m ahead of the axle centre, inertia I about it) and wheel spins."""
    m = robot.m_c + 2.0 * robot.m_w
    c_g = robot.m_c * robot.a / m
    u, w, om = Z[:, 7], Z[:, 8], Z[:, 9]
    return (0.5 * m * (u * u + w * w) + m * c_g * w * om + 0.5 * robot.I * om * om
            + 0.5 * robot.I_w * (Z[:, 5] ** 2 + Z[:, 6] ** 2))
