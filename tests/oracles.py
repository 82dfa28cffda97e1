"""Independent references the tests share: direct transcriptions of the thesis's equations in
numpy, sympy and mpmath, written without the package's code.

Every function states the equation it transcribes. Parameters follow Table 5.1 and Table 5.3.
"""

from __future__ import annotations

import math

import mpmath
import numpy as np
import sympy

# Table 5.3: GFT surfaces (α, β, η₁, η₂, ε, δ) and the quick reaching law
ROT = (5.0, 1.0, 1.2, 1.4, 1.0, 0.6)
TRANS = (10.0, 1.0, 1.2, 1.4, 1.0, 0.6)
INNER = (5.0, 1.0, 1.2, 1.4, 1.0, 0.6)
K1, K2, F0, F1, F2, RHO, LAM, RHO_MAX, SIGMA = 2.0, 3.0, 0.5, 1.3, 0.5, 600, 400.0, 10.0, 0.5
REACHING = (K1, K2, F0, F1, F2, float(RHO), LAM, RHO_MAX, SIGMA)  # the kernel's order
FLOOR = 1e-4  # [rad] the default guard floor

# Table 5.1 (as interpreted in docs/model.md)
M_C, M_W, A, D, R, I_C, I_M, I_W = 6.0, 0.5, 0.1, 0.25, 0.05, 3.0, 0.5, 0.01875


def eq_2_34(x, alpha, beta, eta1, eta2, eps, delta):
    """G(x) = 2α/(1 + e^{−η₁(|x|−ε)}) x + 2β/(1 + e^{η₂(|x|−ε)}) |x|^δ sign x (numpy exp; safe
    for |x| ≲ 500)."""
    x = np.asarray(x, dtype=np.float64)
    ax = np.abs(x)
    return (2 * alpha / (1 + np.exp(-eta1 * (ax - eps))) * x
            + 2 * beta / (1 + np.exp(eta2 * (ax - eps))) * ax**delta * np.sign(x))


def sympy_derivative(gains):
    """G′ from sympy, separately for x > 0 and x < 0 (G is not differentiable at 0)."""
    alpha, beta, eta1, eta2, eps, delta = (sympy.nsimplify(g) for g in gains)
    x = sympy.symbols("x", real=True)
    g = (2 * alpha / (1 + sympy.exp(-eta1 * (sympy.Abs(x) - eps))) * x
         + 2 * beta / (1 + sympy.exp(eta2 * (sympy.Abs(x) - eps))) * sympy.Abs(x)**delta
         * sympy.sign(x))
    pos = sympy.lambdify(x, sympy.diff(g.subs({sympy.Abs(x): x, sympy.sign(x): 1}), x), "math")
    neg = sympy.lambdify(x, sympy.diff(g.subs({sympy.Abs(x): -x, sympy.sign(x): -1}), x), "math")
    return lambda v: pos(v) if v > 0 else neg(v)


def guarded_derivative(gains, floor):
    """G′(e) with |e| floored at ``floor`` in the factor δ|e|^{δ−1} only (sympy pieces)."""
    alpha, beta, eta1, eta2, eps, delta = (sympy.nsimplify(g) for g in gains)
    u = sympy.symbols("u", positive=True)
    a_w = 2 * alpha / (1 + sympy.exp(-eta1 * (u - eps)))
    b_w = 2 * beta / (1 + sympy.exp(eta2 * (u - eps)))
    rest = sympy.lambdify(u, sympy.diff(a_w * u, u) + sympy.diff(b_w, u) * u**delta, "numpy")
    weight = sympy.lambdify(u, b_w, "numpy")
    d = float(delta)

    def g_prime(e):
        v = np.abs(np.asarray(e, dtype=np.float64))
        return rest(v) + weight(v) * d * np.maximum(v, floor) ** (d - 1)
    return g_prime


def reaching(s, gains=REACHING):
    """R(s) = k₁|s|^{g₁} sign s + k₂|s|^{g₂} sign s + (ρ_max + σ) sign s (eq 2.45 corrected),
    g₁ = f₀ + f₁ tanh(s^ρ) − f₂ tanh(λs²), g₂ = f₀ + f₁ − f₂ for |s| ≥ 1 else 1 (numpy)."""
    k1, k2, f0, f1, f2, rho, lam, rho_max, sigma = gains
    s = np.asarray(s, dtype=np.float64)
    a = np.abs(s)
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        t1 = np.where(a > 0, np.tanh(np.exp(rho * np.log(np.where(a > 0, a, 1.0)))), 0.0)
        g1 = f0 + f1 * t1 - f2 * np.tanh(lam * s**2)
        g2 = np.where(a >= 1, f0 + f1 - f2, 1.0)
        return (k1 * a**g1 + k2 * a**g2 + rho_max + sigma) * np.sign(s)


def mp_exponents(s, gains=REACHING):
    """(g₁, g₂) of the quick reaching law in 50-digit mpmath."""
    k1, k2, f0, f1, f2, rho, lam, rho_max, sigma = gains
    with mpmath.workdps(50):
        s = mpmath.mpf(s)
        g1 = f0 + f1 * mpmath.tanh(s**int(rho)) - f2 * mpmath.tanh(lam * s**2)
        g2 = (f0 + f1 - f2) if abs(s) >= 1 else 1
        return g1, g2


def mp_reaching(s, gains=REACHING):
    """R(s) in 50-digit mpmath."""
    k1, k2, f0, f1, f2, rho, lam, rho_max, sigma = gains
    with mpmath.workdps(50):
        s = mpmath.mpf(s)
        if s == 0:
            return mpmath.mpf(0)
        g1, g2 = mp_exponents(s, gains)
        return (k1 * abs(s)**g1 + k2 * abs(s)**g2 + rho_max + sigma) * mpmath.sign(s)


def rotation_error(x, y, theta, x_d, y_d, theta_d):
    """Posture error (eq 4.2) by a rotation matrix and a complex-exponential wrap."""
    rot = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    xe, ye = rot.T @ np.array([x_d - x, y_d - y])
    return xe, ye, float(np.angle(np.exp(1j * (theta_d - theta))))


def eq_4_18(x_e, y_e, theta_e, v_d, omega_d, rot=ROT, trans=TRANS):
    """The thesis outer law (eq 4.18) with z = x_e − y_e (eq 4.11)."""
    z = x_e - y_e
    v = y_e * omega_d + v_d + x_e * omega_d + eq_2_34(z, *trans)
    w = omega_d + eq_2_34(theta_e, *rot)
    return v, w


def error_rates(x_e, y_e, theta_e, v_d, omega_d, v, omega):
    """The posture-error dynamics (eq 4.4): (ẋ_e, ẏ_e, θ̇_e)."""
    return (y_e * omega - v + v_d * np.cos(theta_e), -x_e * omega + v_d * np.sin(theta_e),
            omega_d - omega)


def mass_matrix(m_c=M_C, m_w=M_W, a=A, half_track=D, r=R, i_c=I_C, i_m=I_M, i_w=I_W):
    """M̄ of eq 3.51 (with Table 5.1's parameters by default) [kg m²]."""
    m = m_c + 2 * m_w
    inertia = 2 * m_w * half_track**2 + m_c * a**2 + 2 * i_m + i_c
    diag = i_w + r**2 * (m * half_track**2 + inertia) / (4 * half_track**2)
    off = r**2 * (m * half_track**2 - inertia) / (4 * half_track**2)
    return np.array([[diag, off], [off, diag]])


def coriolis_matrix(theta_dot, m_c=M_C, a=A, half_track=D, r=R):
    """V̄(θ̇) = [[0, cθ̇], [−cθ̇, 0]], c = r² m_c a/(2D) (eq 3.51, sign corrected)."""
    c = r**2 * m_c * a / (2 * half_track)
    return np.array([[0.0, c * theta_dot], [-c * theta_dot, 0.0]])


def yaw_rate(eta, r=R, half_track=D):
    """θ̇ = r(φ̇_r − φ̇_l)/(2D)."""
    return r * (eta[0] - eta[1]) / (2 * half_track)


def wrap(angle: float) -> float:
    """angle wrapped into (−π, π] by atan2 of its sine and cosine (then −π moved to π)."""
    w = math.atan2(math.sin(angle), math.cos(angle))
    return math.pi if w == -math.pi else w
