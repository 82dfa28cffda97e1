"""Symbolic derivation of the DDMR dynamics from first principles (thesis §3.2.2, eqs 3.15-3.53).

This module is the independent reference the tests check the compiled model against. It starts
from geometry, not from the thesis's printed equations:

1. positions of the body's centre of mass and of the two wheel centres as functions of the
   generalised coordinates q (eq 3.26, with the wheels' lateral offsets derived, see below);
2. the kinetic energy T(q, q̇) of body and wheels (eqs 3.22-3.25), potential energy zero;
3. the rolling and no-lateral-slip constraints A(q) q̇ = 0 from the wheel-centre velocities
   (eqs 3.15-3.17);
4. the Euler-Lagrange equations with multipliers  M(q) q̈ + c(q, q̇) = E τ + Aᵀ(q) λ  (3.28-3.39);
5. elimination of λ by projection onto the null space S(q) of A (q̇ = S η, A S = 0, eqs 3.43-3.49):
   M̄ = Sᵀ M S,  V̄ = Sᵀ M Ṡ + Sᵀ V S with c = V q̇,  Ē = Sᵀ E, giving  M̄ η̇ + V̄ η = Ē τ;
6. the body form in (v, ω) by η = J (v, ω)ᵀ (eqs 3.52-3.53).

Frames. Heading θ; forward unit vector e_f = (cos θ, sin θ), left unit vector e_l = (−sin θ, cos θ).
The right wheel sits at P − D e_l = (x + D sin θ, y − D cos θ), the left one at P + D e_l. Thesis
eq 3.26 prints y_wr = y + D cos θ and y_wl = y − D cos θ: that point is not rigidly attached to the
body (its forward offset is D sin 2θ), although the kinetic energy happens to be the same because
the cross terms of the two wheels cancel.

Two coordinate choices are supported. ``frame="axle"``: (x, y) is the axle centre P, the choice
of the Lagrangian 3.27 and of M(q) in 3.39. ``frame="com"``: (x, y) is the centre of mass
P + a e_f, the choice of the constraints 3.15-3.16 and of S(q) in 3.18. Both give the same M̄ and
V̄ η. (The thesis combines 3.27 with 3.18, which is inconsistent; eq 3.51 is what the consistent
pair gives.)

sympy is a test extra: it is imported inside the functions. Units are SI throughout.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

__all__ = ["Derivation", "derive", "parameter_symbols", "augmented_accelerations", "canonical"]

PARAM_NAMES = ("m_c", "m_w", "a", "D", "r", "I_c", "I_m", "I_w")


@dataclass(frozen=True)
class Derivation:
    """Result of ``derive``; every field is a sympy object.

    p: parameter symbols by name (``PARAM_NAMES``); q, qd, qdd: 5×1 coordinates
    (x, y, θ, φ_r, φ_l) [m, m, rad, rad, rad], their rates and accelerations (plain symbols);
    tau: (τ_r, τ_l) [N m]; lam: multipliers (λ₁, λ₂, λ₃); eta: (φ̇_r, φ̇_l) [rad/s];
    eta_dot: (φ̈_r, φ̈_l) [rad/s²]; theta_dot: the symbol θ̇ [rad/s] used in ``V_bar``;
    v, omega: body speeds [m/s, rad/s].
    positions: name -> 2×1 position [m] of "body" (centre of mass), "wheel_r", "wheel_l".
    T: kinetic energy [J]. A: 3×5 constraint matrix, A q̇ = 0. S: 5×2 null-space basis, q̇ = S η.
    M: 5×5 inertia matrix, c: 5×1 velocity terms, E: 5×2 input matrix, lagrange: 5×1 residual
    M q̈ + c − E τ − Aᵀ λ of the Euler-Lagrange equations with multipliers.
    M_bar, V_bar (in θ̇), E_bar: the reduced wheel form; coriolis: V̄ η with
    θ̇ = r(φ̇_r − φ̇_l)/(2D), a function of η only [N m]. J: η = J (v, ω)ᵀ.
    body_mass = Jᵀ M̄ J (diag(m_v, I_ω)), body_velocity_terms = Jᵀ V̄ η in (v, ω),
    body_input = Jᵀ; the body form reads body_mass (v̇, ω̇)ᵀ + body_velocity_terms = body_input τ.
    """

    frame: str
    p: dict[str, Any]
    q: Any
    qd: Any
    qdd: Any
    tau: Any
    lam: Any
    eta: Any
    eta_dot: Any
    theta_dot: Any
    v: Any
    omega: Any
    positions: dict[str, Any]
    T: Any
    A: Any
    S: Any
    M: Any
    c: Any
    E: Any
    lagrange: Any
    M_bar: Any
    V_bar: Any
    E_bar: Any
    coriolis: Any
    J: Any
    body_mass: Any
    body_velocity_terms: Any
    body_input: Any


def parameter_symbols() -> dict[str, Any]:
    """Positive real sympy symbols for the base parameters, except ``a`` (any real)."""
    import sympy as sp

    return {name: sp.Symbol(name, real=True) if name == "a" else sp.Symbol(name, positive=True)
            for name in PARAM_NAMES}


def _time_derivative(expr, q, qd, qdd):
    """d/dt of expr(q, q̇) along a motion: Σ ∂expr/∂q_k q̇_k + ∂expr/∂q̇_k q̈_k."""
    import sympy as sp

    out = sp.zeros(*expr.shape) if hasattr(expr, "shape") else sp.Integer(0)
    for k in range(len(q)):
        out += sp.diff(expr, q[k]) * qd[k] + sp.diff(expr, qd[k]) * qdd[k]
    return out


def canonical(expr, theta):
    """A cheap canonical form for the rational-trigonometric expressions met here: expand,
    replace sin²θ by 1 − cos²θ (no higher powers occur), cancel. Zero iff expr ≡ 0."""
    import sympy as sp

    def one(e):
        e = sp.expand(e).subs(sp.sin(theta) ** 2, 1 - sp.cos(theta) ** 2)
        return sp.factor(sp.cancel(sp.expand(e)))

    return expr.applyfunc(one) if hasattr(expr, "applyfunc") else one(expr)


@lru_cache(maxsize=None)
def derive(frame: str = "axle") -> Derivation:
    """Derive the constrained Lagrange dynamics of the DDMR symbolically (see module docstring).

    ``frame`` is "axle" ((x, y) = axle centre) or "com" ((x, y) = centre of mass).
    """
    import sympy as sp

    if frame not in ("axle", "com"):
        raise ValueError(f"frame must be 'axle' or 'com', got {frame!r}")
    p = parameter_symbols()
    m_c, m_w, a, D, r = p["m_c"], p["m_w"], p["a"], p["D"], p["r"]
    I_c, I_m, I_w = p["I_c"], p["I_m"], p["I_w"]

    x, y, th, phr, phl = sp.symbols("x y theta phi_r phi_l", real=True)
    xd, yd, thd, phrd, phld = sp.symbols("x_dot y_dot theta_dot phi_r_dot phi_l_dot", real=True)
    xdd, ydd, thdd, phrdd, phldd = sp.symbols(
        "x_ddot y_ddot theta_ddot phi_r_ddot phi_l_ddot", real=True)
    q = sp.Matrix([x, y, th, phr, phl])
    qd = sp.Matrix([xd, yd, thd, phrd, phld])
    qdd = sp.Matrix([xdd, ydd, thdd, phrdd, phldd])

    # 1. geometry: point P (axle centre) from the coordinates, then body and wheel centres
    e_f = sp.Matrix([sp.cos(th), sp.sin(th)])
    e_l = sp.Matrix([-sp.sin(th), sp.cos(th)])
    origin = sp.Matrix([x, y])
    P = origin if frame == "axle" else origin - a * e_f
    positions = {"body": P + a * e_f, "wheel_r": P - D * e_l, "wheel_l": P + D * e_l}

    def velocity(point):
        return point.jacobian(q) * qd

    # 2. kinetic energy (eqs 3.22-3.24): translation of each mass, yaw of body and wheels
    # (each wheel yaws with the body about a diameter: I_m), spin of the wheels (I_w)
    T = (m_c * (velocity(positions["body"]).T * velocity(positions["body"]))[0] / 2
         + I_c * thd**2 / 2)
    for name, spin in (("wheel_r", phrd), ("wheel_l", phld)):
        vel = velocity(positions[name])
        T += m_w * (vel.T * vel)[0] / 2 + I_m * thd**2 / 2 + I_w * spin**2 / 2
    T = sp.expand(canonical(T, th))

    # 3. constraints from the wheel-centre velocities: rolling (forward speed = r φ̇) for each
    # wheel, no lateral slip (the two wheels' lateral conditions coincide: one row)
    v_r, v_l = velocity(positions["wheel_r"]), velocity(positions["wheel_l"])
    rows = [(e_l.T * v_r)[0], (e_f.T * v_r)[0] - r * phrd, (e_f.T * v_l)[0] - r * phld]
    A = canonical(sp.Matrix(rows).jacobian(qd), th)

    # 5a. null space: solve A q̇ = 0 for (ẋ, ẏ, θ̇) in terms of the independent η = (φ̇_r, φ̇_l)
    sol = sp.solve(list(A * qd), [xd, yd, thd], dict=True)[0]
    S = canonical(sp.Matrix([sol[xd], sol[yd], sol[thd], phrd, phld]).jacobian([phrd, phld]), th)

    # 4. Euler-Lagrange: d/dt ∂T/∂q̇ − ∂T/∂q = M q̈ + c
    dT_dqd = sp.Matrix([sp.diff(T, s) for s in qd])
    dT_dq = sp.Matrix([sp.diff(T, s) for s in q])
    M = canonical(dT_dqd.jacobian(qd), th)
    c = canonical(_time_derivative(dT_dqd, q, qd, qdd) - dT_dq - M * qdd, th)
    # generalised forces: the motor torques do work only on the wheel angles (δW = τ_r δφ_r + ...)
    tau = sp.Matrix(sp.symbols("tau_r tau_l", real=True))
    E = sp.Matrix([[0, 0], [0, 0], [0, 0], [1, 0], [0, 1]])
    lam = sp.Matrix(sp.symbols("lambda_1:4", real=True))
    lagrange = M * qdd + c - E * tau - A.T * lam

    # 5b. projection: q̇ = S η, q̈ = S η̇ + Ṡ η; multiply by Sᵀ (SᵀAᵀ = 0 removes λ)
    eta = sp.Matrix([phrd, phld])
    eta_dot = sp.Matrix([phrdd, phldd])
    on_manifold = dict(zip(qd, S * eta))
    keep_thd = {s: val for s, val in on_manifold.items() if s != thd}
    S_dot = _time_derivative(S, q, qd, qdd).subs(keep_thd)  # in θ̇ (S depends on θ only)
    # c is a quadratic form in q̇, so c = V q̇ with V = ½ ∂c/∂q̇ (Euler's theorem)
    V = c.jacobian(qd) / 2
    M_bar = canonical(S.T * M * S, th)
    # V̄ as a matrix in θ̇ (the thesis's form, eq 3.49): θ̇ kept a symbol, q̇ = S η elsewhere
    V_bar = canonical(S.T * M * S_dot + S.T * V.subs(keep_thd) * S, th)
    E_bar = canonical(S.T * E, th)
    coriolis = canonical((S.T * (M * S_dot * eta + c.subs(on_manifold))).subs(on_manifold), th)

    # 6. body form
    v, omega = sp.symbols("v omega", real=True)
    J = sp.Matrix([[1 / r, D / r], [1 / r, -D / r]])
    body_speeds = dict(zip(eta, J * sp.Matrix([v, omega])))
    body_mass = canonical(J.T * M_bar * J, th)
    body_velocity_terms = canonical((J.T * coriolis).subs(body_speeds), th)
    body_input = J.T * E_bar

    return Derivation(
        frame=frame, p=p, q=q, qd=qd, qdd=qdd, tau=tau, lam=lam, eta=eta, eta_dot=eta_dot,
        theta_dot=thd, v=v, omega=omega, positions=positions, T=T, A=A, S=S, M=M, c=c, E=E,
        lagrange=lagrange, M_bar=M_bar, V_bar=V_bar, E_bar=E_bar, coriolis=coriolis, J=J,
        body_mass=body_mass, body_velocity_terms=body_velocity_terms, body_input=body_input)


def augmented_accelerations(deriv: Derivation):
    """A numeric solver of the full constrained system, without the null-space projection.

    Returns f(params, q, qd, tau) -> (q̈, λ) that solves, at one state,
        [[M, −Aᵀ], [A, 0]] [q̈; λ] = [E τ − c; −Ȧ q̇]
    (the second row is the time derivative of A q̇ = 0). ``params`` maps the names of
    ``PARAM_NAMES`` to floats; q, qd (5,) arrays with qd satisfying A q̇ = 0; tau (2,) [N m].
    The wheel rows of q̈ must equal M̄⁻¹(Ē τ − V̄ η): a second route to the reduced dynamics.
    """
    import numpy as np
    import sympy as sp

    syms = [deriv.p[n] for n in PARAM_NAMES]
    A_dot_qd = _time_derivative(deriv.A, deriv.q, deriv.qd, deriv.qdd) * deriv.qd
    args = (syms, list(deriv.q), list(deriv.qd), list(deriv.tau))
    f_M = sp.lambdify(args, deriv.M, "numpy")
    f_A = sp.lambdify(args, deriv.A, "numpy")
    f_rhs = sp.lambdify(args, deriv.E * deriv.tau - deriv.c, "numpy")
    f_Adq = sp.lambdify(args, A_dot_qd, "numpy")

    def solve(params, q, qd, tau):
        call = ([float(params[n]) for n in PARAM_NAMES], list(q), list(qd), list(tau))
        M = np.asarray(f_M(*call), dtype=float)
        A = np.asarray(f_A(*call), dtype=float)
        K = np.zeros((8, 8))
        K[:5, :5] = M
        K[:5, 5:] = -A.T
        K[5:, :5] = A
        rhs = np.concatenate([np.asarray(f_rhs(*call), dtype=float).ravel(),
                              -np.asarray(f_Adq(*call), dtype=float).ravel()])
        sol = np.linalg.solve(K, rhs)
        return sol[:5], sol[5:]

    return solve
