"""The traction plant: the DDMR with longitudinal and lateral wheel slip (docs/traction.md).

State Z = (x, y, θ, φ_r, φ_l, φ̇_r, φ̇_l, u, w, ω) [m, m, rad, rad, rad, rad/s, rad/s, m/s, m/s,
rad/s]: the first seven are the ideal plant's X (``ddmr.kernel.plant``, what a controller
reads), then the body's own velocities, independent of the wheels once they may slip: u and w
the forward and leftward velocity of the axle centre P in the body frame, ω the yaw rate.

Rigid body (mass m, centre of mass c_g = m_c a/m ahead of P, yaw inertia I about P), in the
body frame, with the ground forces F = (F_x, F_y) and their moment M_z about P:
    m (u̇ − ω w − c_g ω²) = F_x,
    m (ẇ + u ω + c_g ω̇) = F_y,      I ω̇ + m c_g (ẇ + u ω) = M_z,
    I_w φ̈_i = τ_i − r F_x,i.
Each wheel's contact point slides with s = (u ∓ ω D − r φ̇_i, w) (right: +, left: −) and the
ground pushes back with F_i = −N_i (k_x s_x, k_y s_y), the linear law cut to the friction circle
|F_i| ≤ μ N_i (``contact_force``). N_i come from the centre of mass, the caster and the height
of the centre of mass, with the load transfer of the present acceleration (``normal_loads``).
The caster swivels freely: it carries load, no horizontal force.

``TP`` is the traction vector (``TRACTION_NAMES``, then ``DERIVED_NAMES``): μ (of the right wheel's floor), k_x [s/m],
k_y [s/m], the caster's forward position x_k [m] from P, the centre of mass's height h [m],
g [m/s²] and the left wheel's μ (the same as the right's but on a split-μ floor).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ddmr.kernel.jit import kernel_function
from ddmr.kernel.model.parameters import A, D, I, I_W, M, M_C, R
from ddmr.kernel.actuators import stage_torques
from ddmr.kernel.model.dynamics import sincos_shift
from ddmr.kernel.plant import rk4_step

__all__ = ["TRACTION_NAMES", "N_TRACTION", "N_Z", "contact_force", "normal_loads",
           "traction_rates", "traction_increments", "traction_step", "body_channels",
           "TRACTION_CHANNELS", "traction_run", "ideal_run", "initial_traction",
           "ground_forces", "consistent_loads", "traction_constants", "DERIVED_NAMES"]

TRACTION_NAMES = ("mu", "k_x", "k_y", "caster_x", "com_height", "g", "mu_left")
# constants of the robot and the table, so that an RK4 stage divides once (``traction_constants``)
DERIVED_NAMES = ("inv_m", "c_g", "m_det", "i_det", "mc_det", "inv_iw", "h_2d", "weight", "x_kc")
N_TRACTION = len(TRACTION_NAMES) + len(DERIVED_NAMES)
N_Z = 10
(MU, K_X, K_Y, CASTER_X, COM_HEIGHT, G, MU_L, INV_M, C_G, M_DET, I_DET, MC_DET, INV_IW, H_2D,
 WEIGHT, X_KC) = range(N_TRACTION)


def traction_constants(P: np.ndarray, base: np.ndarray) -> np.ndarray:
    """The kernel's traction vector TP: the table's ``base`` (``TRACTION_NAMES``, from
    ``ddmr.config.traction.traction_vector``) and what follows from it and the plant's P:
    1/m, c_g = m_c a/m [m], m/Δ, I/Δ, m_c a/Δ with Δ = m I − (m_c a)², 1/I_w, h/(2D), the
    weight m g [N] and x_k − c_g [m]."""
    m, mc = P[M], P[M_C] * P[A]
    det = m * P[I] - mc * mc
    c_g = mc / m
    derived = (1.0 / m, c_g, m / det, P[I] / det, mc / det, 1.0 / P[I_W],
               0.5 * base[COM_HEIGHT] / P[D], m * base[G], base[CASTER_X] - c_g)
    return np.concatenate([np.asarray(base[:len(TRACTION_NAMES)], dtype=np.float64),
                           np.array(derived, dtype=np.float64)])


@kernel_function
def contact_force(n_z, mu, k_x, k_y, s_x, s_y):
    """The ground's force (F_x, F_y) [N] on a wheel with normal load n_z [N] whose contact point
    slides at (s_x, s_y) [m/s]: −n_z (k_x s_x, k_y s_y), scaled onto the friction circle
    μ n_z where it would leave it. Antiparallel to s (k_x = k_y) or within 90° of −s: F·s ≤ 0."""
    f_x = -n_z * k_x * s_x
    f_y = -n_z * k_y * s_y
    size2 = f_x * f_x + f_y * f_y
    bound = mu * n_z
    if size2 > bound * bound:  # sliding (the square root only then)
        scale = bound / math.sqrt(size2)
        f_x *= scale
        f_y *= scale
    return f_x, f_y


@kernel_function
def normal_loads(P, TP, a_x, a_y):
    """(N_r, N_l, N_k) [N] of the wheels and the caster under a centre-of-mass acceleration
    (a_x, a_y) [m/s²] in the body frame: pitch balance about the axle, N_k x_k = m(g c_g −
    a_x h); roll balance, N_r − N_l = m a_y h/D; each clamped at 0 (a lifted wheel)."""
    m = P[M]
    c_g = P[M_C] * P[A] / m
    n_k = m * (TP[G] * c_g - a_x * TP[COM_HEIGHT]) / TP[CASTER_X]
    n_k = min(max(n_k, 0.0), m * TP[G])
    share = 0.5 * (m * TP[G] - n_k)
    shift = 0.5 * m * a_y * TP[COM_HEIGHT] / P[D]
    return max(share + shift, 0.0), max(share - shift, 0.0), n_k


@kernel_function
def consistent_loads(P, TP, g_rx, g_ry, g_lx, g_ly):
    """(N_r, N_l, N_k) [N] consistent with the forces they cause: each wheel's force is its
    load times its force per unit load g_i = (g_ix, g_iy) (the law is proportional to the load,
    on and inside the circle), so the acceleration a = Σ N_i g_i / m is linear in the loads
    and ``normal_loads``' balances become two linear equations in S = N_r + N_l and
    Δ = N_r − N_l:
        (x_k − h (g_rx + g_lx)/2) S − h (g_rx − g_lx)/2 · Δ = m g (x_k − c_g),
        −h (g_ry + g_ly)/(2D) · S + (1 − h (g_ry − g_ly)/(2D)) Δ = 0.
    Where they put a load below 0 (the caster or a wheel lifting), it is clamped at 0 and the
    rest carries the weight; where they have no solution of the static loads' sign (a friction
    that could tip the robot over, μ h beyond |x_k| or D), the static loads hold. x_k < 0 is a
    caster behind the axle (a centre of mass behind it too)."""
    half_h, x_k, weight = 0.5 * TP[COM_HEIGHT], TP[CASTER_X], TP[WEIGHT]
    a11 = x_k - half_h * (g_rx + g_lx)
    a12 = half_h * (g_rx - g_lx)
    a21 = TP[H_2D] * (g_ry + g_ly)
    a22 = 1.0 - TP[H_2D] * (g_ry - g_ly)
    det = a11 * a22 - a12 * a21
    if not (det * x_k > 0.0 and a22 > 0.0):  # static: det = x_k
        return normal_loads(P, TP, 0.0, 0.0)
    scale = weight * TP[X_KC] / det
    total = scale * a22
    diff = scale * a21
    if not 0.0 <= total <= weight:  # the caster or both wheels lift
        total = min(max(total, 0.0), weight)
        diff = a21 * total / a22
    diff = min(max(diff, -total), total)  # a wheel lifts
    return 0.5 * (total + diff), 0.5 * (total - diff), weight - total


@kernel_function
def ground_forces(P, TP, u, w, om, wr, wl):
    """(F_xr, F_yr, F_xl, F_yl, N_r, N_l, N_k) [N]: the contact forces of the slip velocities
    with the loads they cause (``consistent_loads``)."""
    r, d = P[R], P[D]
    g_rx, g_ry = contact_force(1.0, TP[MU], TP[K_X], TP[K_Y], u + om * d - r * wr, w)
    g_lx, g_ly = contact_force(1.0, TP[MU_L], TP[K_X], TP[K_Y], u - om * d - r * wl, w)
    n_r, n_l, n_k = consistent_loads(P, TP, g_rx, g_ry, g_lx, g_ly)
    return n_r * g_rx, n_r * g_ry, n_l * g_lx, n_l * g_ly, n_r, n_l, n_k


@kernel_function
def traction_rates(P, TP, c, s, u, w, om, wr, wl, tau_r, tau_l, rho_r, rho_l):
    """(ẋ, ẏ, θ̇, u̇, ẇ, ω̇, φ̈_r, φ̈_l) at a state with heading trig c, s = cos θ, sin θ
    (module docstring); ρ_r, ρ_l [rad/s²] are matched terms added to the wheel accelerations, as
    in the ideal plant."""
    f_xr, f_yr, f_xl, f_yl, _, _, _ = ground_forces(P, TP, u, w, om, wr, wl)
    m, r, c_g = P[M], P[R], TP[C_G]
    u_om = u * om
    b1 = f_yr + f_yl - m * u_om  # the sideways force and the moment about P, less the
    b2 = P[D] * (f_xr - f_xl) - m * c_g * u_om  # body's own u ω terms
    u_dot = (f_xr + f_xl) * TP[INV_M] + om * w + c_g * om * om
    w_dot = TP[I_DET] * b1 - TP[MC_DET] * b2
    om_dot = TP[M_DET] * b2 - TP[MC_DET] * b1
    return (u * c - w * s, u * s + w * c, om, u_dot, w_dot, om_dot,
            (tau_r - r * f_xr) * TP[INV_IW] + rho_r, (tau_l - r * f_xl) * TP[INV_IW] + rho_l)


@kernel_function
def traction_increments(P, TP, c1, s1, Z, tau_r, tau_l, rho, h, drive=None):
    """One classical RK4 step of length h [s] from the state Z (N_Z values; heading trig c1,
    s1) under held torques τ [N m], with the matched terms rho = (ρ_r, ρ_l at t, at t + h/2, at
    t + h) [rad/s²]; with a ``drive`` (``ddmr.kernel.actuators``) the motors make the torques at
    each stage, as in ``ddmr.kernel.plant.rk4_increments``. The stages' heading trig comes by
    angle addition (``sincos_shift``). Returns (the new Z as N_Z values, cos θ′, sin θ′, i_r′,
    i_l′ [A])."""
    half = 0.5 * h
    wr, wl = Z[5], Z[6]
    q_r, q_l, _, _ = stage_torques(drive, tau_r, tau_l, wr, wl, 0.0, 0.0, 0, h)
    k1 = traction_rates(P, TP, c1, s1, Z[7], Z[8], Z[9], wr, wl, q_r, q_l, rho[0], rho[1])
    c, s = sincos_shift(c1, s1, half * k1[2])
    z2 = _advance(Z, k1, half)
    q_r, q_l, _, _ = stage_torques(drive, tau_r, tau_l, wr, wl, k1[6], k1[7], 1, h)
    k2 = traction_rates(P, TP, c, s, z2[7], z2[8], z2[9], z2[5], z2[6], q_r, q_l, rho[2], rho[3])
    c, s = sincos_shift(c1, s1, half * k2[2])
    z3 = _advance(Z, k2, half)
    q_r, q_l, _, _ = stage_torques(drive, tau_r, tau_l, wr, wl, k2[6], k2[7], 2, h)
    k3 = traction_rates(P, TP, c, s, z3[7], z3[8], z3[9], z3[5], z3[6], q_r, q_l, rho[2], rho[3])
    c, s = sincos_shift(c1, s1, h * k3[2])
    z4 = _advance(Z, k3, h)
    q_r, q_l, _, _ = stage_torques(drive, tau_r, tau_l, wr, wl, k3[6], k3[7], 3, h)
    k4 = traction_rates(P, TP, c, s, z4[7], z4[8], z4[9], z4[5], z4[6], q_r, q_l, rho[4], rho[5])
    sixth = h / 6.0
    k = (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0], k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1],
         k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2], k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3],
         k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4], k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5],
         k1[6] + 2.0 * k2[6] + 2.0 * k3[6] + k4[6], k1[7] + 2.0 * k2[7] + 2.0 * k3[7] + k4[7])
    d_wr, d_wl = sixth * k[6], sixth * k[7]
    _, _, i_r, i_l = stage_torques(drive, tau_r, tau_l, wr, wl, d_wr / h, d_wl / h, 4, h)
    wr_sum = wr + 2.0 * z2[5] + 2.0 * z3[5] + z4[5]
    wl_sum = wl + 2.0 * z2[6] + 2.0 * z3[6] + z4[6]
    d_theta = sixth * k[2]
    c_next, s_next = sincos_shift(c1, s1, d_theta)
    return ((Z[0] + sixth * k[0], Z[1] + sixth * k[1], Z[2] + d_theta, Z[3] + sixth * wr_sum,
             Z[4] + sixth * wl_sum, wr + d_wr, wl + d_wl, Z[7] + sixth * k[3],
             Z[8] + sixth * k[4], Z[9] + sixth * k[5]), c_next, s_next, i_r, i_l)


@kernel_function
def _advance(Z, k, h):
    """Z + h k with k = (ẋ, ẏ, θ̇, u̇, ẇ, ω̇, φ̈_r, φ̈_l) (φ̇ comes from Z)."""
    return (Z[0] + h * k[0], Z[1] + h * k[1], Z[2] + h * k[2], Z[3] + h * Z[5],
            Z[4] + h * Z[6], Z[5] + h * k[6], Z[6] + h * k[7], Z[7] + h * k[3],
            Z[8] + h * k[4], Z[9] + h * k[5])


_NO_RHO = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@kernel_function
def traction_step(P, TP, Z, c, s, tau_r, tau_l, h):
    """One RK4 step of length h [s] of Z (heading trig c, s) under held torques and no matched
    term; returns (the new Z, cos θ′, sin θ′)."""
    Z_next, c_next, s_next, _, _ = traction_increments(P, TP, c, s, Z, tau_r, tau_l, _NO_RHO, h)
    return Z_next, c_next, s_next


@kernel_function
def body_channels(P, TP, X, u, w, om):
    """The traction report at a sample (``TRACTION_CHANNELS``): u, w [m/s], ω [rad/s], the
    wheels' longitudinal slip velocities r φ̇_i − (u ± ω D) [m/s] (> 0: spinning, < 0:
    skidding) and 1.0 when either wheel slides (its linear law beyond the friction circle:
    |(k_x s_x, k_y s_y)| > μ, whatever its load), else 0.0."""
    r, d = P[R], P[D]
    s_r = u + om * d - r * X[5]
    s_l = u - om * d - r * X[6]
    lat = (TP[K_Y] * w) ** 2
    sliding = ((TP[K_X] * s_r) ** 2 + lat > TP[MU] ** 2
               or (TP[K_X] * s_l) ** 2 + lat > TP[MU_L] ** 2)
    return u, w, om, -s_r, -s_l, 1.0 if sliding else 0.0


TRACTION_CHANNELS = (("u", "m/s"), ("w", "m/s"), ("omega_body", "rad/s"), ("slip_r", "m/s"),
                     ("slip_l", "m/s"), ("slipping", "1"))


def initial_traction(P: np.ndarray, X0: np.ndarray) -> np.ndarray:
    """The traction state of an ideal state X0: rolling, no sideways motion."""
    r, d = P[R], P[D]
    u = 0.5 * r * (X0[5] + X0[6])
    om = 0.5 * r * (X0[5] - X0[6]) / d
    return np.concatenate([np.asarray(X0, dtype=np.float64), [u, 0.0, om]])


@njit(cache=True, error_model="numpy")
def traction_run(P, TP, Z0, tau, T, substeps):
    """The traction plant from Z0 under the torques tau (n, 2) [N m], each held one control
    period T [s] and integrated by ``substeps`` RK4 steps: the states (n + 1, N_Z)."""
    n = tau.shape[0]
    out = np.empty((n + 1, N_Z))
    out[0] = Z0
    h = T / substeps
    Z = (Z0[0], Z0[1], Z0[2], Z0[3], Z0[4], Z0[5], Z0[6], Z0[7], Z0[8], Z0[9])
    c, s = math.cos(Z0[2]), math.sin(Z0[2])
    for k in range(n):
        for _ in range(substeps):
            Z, c, s = traction_step(P, TP, Z, c, s, tau[k, 0], tau[k, 1], h)
        for j in range(N_Z):
            out[k + 1, j] = Z[j]
    return out


@njit(cache=True, error_model="numpy")
def ideal_run(P, X0, tau, T, substeps):
    """The ideal (no-slip) plant, ``ddmr.kernel.plant.rk4_step``, under the same held torques:
    the states (n + 1, 7)."""
    n = tau.shape[0]
    out = np.empty((n + 1, 7))
    out[0] = X0
    X = X0.copy()
    h = T / substeps
    c, s = math.cos(X[2]), math.sin(X[2])
    for k in range(n):
        for _ in range(substeps):
            c, s = rk4_step(P, X, c, s, tau[k, 0], tau[k, 1], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, h)
        out[k + 1] = X
    return out
