"""The nonlinear MPC law (docs/mpc.md), formulated with CasADi and solved with IPOPT.

State z = (x, y, θ, φ̇_r, φ̇_l) [m, m, rad, rad/s, rad/s], input u = (τ_r, τ_l) [N m]; the
plant's own equations (wheel form: φ̈ = M̄⁻¹(τ − V̄(θ̇)φ̇), ẋ = v cos θ, …) on the controller's
model, discretised by ``substeps`` RK4 steps per MPC period, as the plant is. Multiple
shooting: the states of every step are decision variables tied by the discretised dynamics.

Cost, over the horizon k = 1…N against the reference at t + k·period: q_pos |p − p_d|² +
q_theta (2 sin((θ − θ_d)/2))² + q_speed |φ̇ − φ̇_d|² + r_tau |u|², the last step's state terms
times ``terminal``. Constraints: |τ| ≤ the torque limit (hard); |φ̇| ≤ the wheel-speed limit,
|Δφ̇| ≤ the acceleration limit × period and, with motors, |R i + K_e N φ̇| ≤ V_s for the
current i = τ/(η N K_t) a torque needs (soft: slacks with a penalty 1e4 times the largest
weight, so that a start beyond them, or a reference the robot cannot follow, stays feasible and
the violation is reported). Every solve is warm-started from the last one, shifted by a step.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

__all__ = ["MPCLimits", "MPCSolver", "SolveReport"]


@dataclass(frozen=True)
class MPCLimits:
    """torque [N m], wheel speed [rad/s], wheel acceleration [rad/s²] (inf: none), and the
    motor for the voltage limit: (R [Ω], K [N m/A], N, η, V_s [V]) or None."""

    torque: float = math.inf
    speed: float = math.inf
    acceleration: float = math.inf
    motor: tuple[float, float, float, float, float] | None = None


@dataclass(frozen=True)
class SolveReport:
    """One solve: torques [N m], IPOPT's iterations, wall time [s], success, and the largest
    slack [rad/s or V] (> 0: a soft limit could not be met)."""

    tau: tuple[float, float]
    iterations: int
    seconds: float
    ok: bool
    slack: float


def _dynamics(ca, p):
    """ż(z, u) on the model p (a ``RobotParams``) as a CasADi function."""
    z, u = ca.SX.sym("z", 5), ca.SX.sym("u", 2)
    M = np.asarray(p.mass_matrix)
    Minv = np.linalg.inv(M)
    kc = p.coriolis_rate_coefficient
    wr, wl = z[3], z[4]
    v = p.r * (wr + wl) / 2.0
    omega = p.r * (wr - wl) / (2.0 * p.D)
    ct = kc * (wr - wl)
    br, bl = u[0] - ct * wl, u[1] + ct * wr
    dz = ca.vertcat(v * ca.cos(z[2]), v * ca.sin(z[2]), omega,
                    Minv[0, 0] * br + Minv[0, 1] * bl, Minv[1, 0] * br + Minv[1, 1] * bl)
    return ca.Function("f", [z, u], [dz])


def _rk4(ca, f, h: float, steps: int):
    z, u = ca.SX.sym("z", 5), ca.SX.sym("u", 2)
    x = z
    dt = h / steps
    for _ in range(steps):
        k1 = f(x, u)
        k2 = f(x + dt / 2 * k1, u)
        k3 = f(x + dt / 2 * k2, u)
        k4 = f(x + dt * k3, u)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("F", [z, u], [x])


class MPCSolver:
    """The MPC of ``config`` (an ``MPCController``) on the model ``model`` (``RobotParams``),
    with ``limits`` and ``substeps`` RK4 steps per period."""

    def __init__(self, config, model, limits: MPCLimits, substeps: int):
        import casadi as ca

        self.N, self.h = int(config.horizon), float(config.period)
        self.model, self.limits = model, limits
        F = _rk4(ca, _dynamics(ca, model), self.h, substeps)
        self.model_step = F  # z_{k+1} = F(z_k, u_k): the model the MPC predicts with
        self._build(ca, config, F)
        self._guess = None

    def _build(self, ca, cfg, F) -> None:
        N, lim = self.N, self.limits
        Z, U = ca.SX.sym("Z", 5, N + 1), ca.SX.sym("U", 2, N)
        S = ca.SX.sym("S", 3, N)  # slacks: speed, acceleration, voltage
        ref = ca.SX.sym("ref", 5, N + 1)  # x_d, y_d, θ_d, φ̇_rd, φ̇_ld at each step
        z0 = ca.SX.sym("z0", 5)
        weight = max(cfg.q_pos, cfg.q_theta, cfg.q_speed, cfg.r_tau, 1.0)
        cost, g, lbg, ubg = 0, [Z[:, 0] - z0], [0.0] * 5, [0.0] * 5
        for k in range(N):
            g.append(Z[:, k + 1] - F(Z[:, k], U[:, k]))
            lbg += [0.0] * 5
            ubg += [0.0] * 5
            e = Z[:, k + 1] - ref[:, k + 1]
            w = cfg.terminal if k == N - 1 else 1.0
            cost += w * (cfg.q_pos * (e[0] ** 2 + e[1] ** 2)
                         + cfg.q_theta * (2 * ca.sin(e[2] / 2)) ** 2
                         + cfg.q_speed * (e[3] ** 2 + e[4] ** 2))
            cost += cfg.r_tau * ca.sumsqr(U[:, k]) + 1e4 * weight * ca.sumsqr(S[:, k])
            for j in (3, 4):  # |φ̇| ≤ limit + slack, |Δφ̇| ≤ a h + slack
                g += [Z[j, k + 1] - S[0, k], Z[j, k + 1] + S[0, k],
                      Z[j, k + 1] - Z[j, k] - S[1, k], Z[j, k + 1] - Z[j, k] + S[1, k]]
                lbg += [-ca.inf, -lim.speed, -ca.inf, -lim.acceleration * self.h]
                ubg += [lim.speed, ca.inf, lim.acceleration * self.h, ca.inf]
            if lim.motor is not None:
                R, K, Ng, eta, Vs = lim.motor
                for j in (0, 1):  # the voltage a torque needs at the step's start speed
                    volt = R * U[j, k] / (eta * Ng * K) + K * Ng * Z[3 + j, k]
                    g += [volt - S[2, k], volt + S[2, k]]
                    lbg += [-ca.inf, -Vs]
                    ubg += [Vs, ca.inf]
        x = ca.vertcat(ca.vec(Z), ca.vec(U), ca.vec(S))
        self._nz, self._nu = 5 * (N + 1), 2 * N
        tau = lim.torque if math.isfinite(lim.torque) else 1e20
        self._lbx = np.concatenate([np.full(self._nz, -1e20), np.full(self._nu, -tau),
                                    np.zeros(3 * N)])
        self._ubx = np.concatenate([np.full(self._nz, 1e20), np.full(self._nu, tau),
                                    np.full(3 * N, 1e20)])
        self._lbg, self._ubg = np.array(lbg, dtype=float), np.array(ubg, dtype=float)
        nlp = {"x": x, "f": cost, "g": ca.vertcat(*g), "p": ca.vertcat(z0, ca.vec(ref))}
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                "ipopt.max_iter": int(cfg.max_iter), "ipopt.tol": 1e-8,
                "ipopt.warm_start_init_point": "yes"}
        if cfg.jit:  # the functions IPOPT calls as C, compiled once per solver
            opts.update({"jit": True, "compiler": "shell", "jit_cleanup": True,
                         "jit_options": {"flags": ["-O2"], "verbose": False}})
        self._solver = ca.nlpsol("mpc", "ipopt", nlp, opts)

    def solve(self, z0: np.ndarray, ref: np.ndarray) -> SolveReport:
        """Torques for the state z0 (5,) and the reference ``ref`` (5, N + 1) at t + k·period."""
        N = self.N
        if self._guess is None:
            Z = np.repeat(np.asarray(z0, dtype=float)[:, None], N + 1, axis=1)
            guess = np.concatenate([Z.T.ravel(), np.zeros(2 * N), np.zeros(3 * N)])
        else:  # shift the last solution by one step
            last = self._guess
            Z = last[:self._nz].reshape(N + 1, 5)
            U = last[self._nz:self._nz + self._nu].reshape(N, 2)
            Z = np.vstack([np.asarray(z0)[None], Z[2:], Z[-1:]])
            U = np.vstack([U[1:], U[-1:]])
            guess = np.concatenate([Z.ravel(), U.ravel(), np.zeros(3 * N)])
        p = np.concatenate([np.asarray(z0, dtype=float), np.asarray(ref, dtype=float).T.ravel()])
        start = time.perf_counter()
        sol = self._solver(x0=guess, p=p, lbx=self._lbx, ubx=self._ubx, lbg=self._lbg,
                           ubg=self._ubg)
        seconds = time.perf_counter() - start
        stats = self._solver.stats()
        x = np.asarray(sol["x"]).ravel()
        self._guess = x
        u = x[self._nz:self._nz + 2]
        return SolveReport((float(u[0]), float(u[1])), int(stats.get("iter_count", -1)),
                           seconds, bool(stats.get("success", False)),
                           float(np.max(x[self._nz + self._nu:])) if N else 0.0)
