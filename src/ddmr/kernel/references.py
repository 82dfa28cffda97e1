"""Reference trajectories with analytic derivatives.

A reference is a kind id and a float parameter vector; ``position_derivatives`` gives the point
p_d(t) and its first three time derivatives, and ``reference_state`` turns them into the unicycle
reference (x_d, y_d, θ_d, v_d, ω_d, v̇_d, ω̇_d) via the flat-output relations

    θ_d = atan2(ẏ_d, ẋ_d),  v_d = |ṗ_d|,  ω_d = (ẋ_d ÿ_d − ẏ_d ẍ_d)/v_d²,
    v̇_d = (ẋ_d ẍ_d + ẏ_d ÿ_d)/v_d,  ω̇_d = (ẋ_d y⃛_d − ẏ_d x⃛_d)/v_d² − 2 ω_d v̇_d / v_d.

Kinds (parameter vectors from the ``*_vector`` builders):

* ``CIRCLE``: x_d = c_x + R cos(Ωt + φ₀), y_d = c_y + R sin(Ωt + φ₀); Ω < 0 is clockwise.
* ``LINE``: p_d = p₀ + V t (cos ψ, sin ψ), V > 0.
* ``FIGURE_EIGHT``: lemniscate of Gerono x_d = c_x + A sin(Ωt), y_d = c_y + A sin(Ωt) cos(Ωt);
  v_d² = A²Ω²(cos²Ωt + cos²2Ωt) ≥ (7/16) A²Ω² > 0, so θ_d is defined everywhere.
* ``SPLINE``: a piecewise polynomial through waypoints (quintic interpolating spline, so x⃛ is
  continuous), coefficients precomputed in Python (``spline_vector``) and evaluated by Horner's
  rule in the kernel; outside its breakpoints the end pieces are extrapolated.

θ_d needs v_d > 0: ``check_feasible`` samples a reference densely and raises ``ValueError`` naming
the reference and the time where v_d falls below ``V_MIN``.

Units: positions [m], time [s], angles [rad].
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ddmr.kernel.jit import kernel_function

__all__ = ["CIRCLE", "LINE", "FIGURE_EIGHT", "SPLINE", "REFERENCE_KINDS", "V_MIN",
           "position_derivatives", "reference_state", "tracking_reference", "circle_vector", "line_vector",
           "figure_eight_vector", "spline_vector", "evaluate_reference", "check_feasible"]

CIRCLE = 0
LINE = 1
FIGURE_EIGHT = 2
SPLINE = 3
REFERENCE_KINDS = {"circle": CIRCLE, "line": LINE, "figure-eight": FIGURE_EIGHT,
                   "waypoints": SPLINE}
V_MIN = 1e-3  # [m/s] smallest reference speed at which θ_d is considered defined


def circle_vector(center_x: float = 1.0, center_y: float = 1.0, radius: float = 1.0,
                  omega: float = 1.0, phase: float = 0.0) -> np.ndarray:
    """Circle x_d = c_x + R cos(Ωt + φ₀), y_d = c_y + R sin(Ωt + φ₀) (Ω > 0: counter-clockwise)."""
    return np.array([center_x, center_y, radius, omega, phase], dtype=np.float64)


def line_vector(x0: float = 0.0, y0: float = 0.0, heading: float = 0.0,
                speed: float = 0.5) -> np.ndarray:
    """Straight line from (x0, y0) [m] along ``heading`` [rad] at ``speed`` [m/s]."""
    return np.array([x0, y0, heading, speed], dtype=np.float64)


def figure_eight_vector(center_x: float = 0.0, center_y: float = 0.0, amplitude: float = 2.0,
                        omega: float = 0.5) -> np.ndarray:
    """Lemniscate of Gerono with half-width ``amplitude`` A [m] and rate Ω [rad/s]."""
    return np.array([center_x, center_y, amplitude, omega], dtype=np.float64)


def spline_vector(points, times=None, *, speed: float = 0.5, degree: int = 5) -> np.ndarray:
    """Interpolating spline through waypoints ``points`` (n × 2) [m] at ``times`` [s].

    Without ``times`` the time law is uniform speed along the chords: t_i = Σ|p_j − p_{j−1}|/speed.
    The spline (``scipy.interpolate.make_interp_spline``, odd ``degree`` ≥ 3; 5 gives a
    continuous third derivative) starts and ends with velocity ``speed`` along the first/last
    chord and zero acceleration. Layout: (n_seg, degree, t_0 … t_n, x coefficients, y
    coefficients), each piece's coefficients from the highest power down in (t − t_i).
    """
    from scipy.interpolate import BSpline, PPoly, make_interp_spline

    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2:
        raise ValueError("waypoints must be a list of at least two (x, y) pairs")
    if degree not in (3, 5, 7):
        raise ValueError(f"spline degree must be 3, 5 or 7, got {degree}")
    chords = np.diff(pts, axis=0)
    lengths = np.hypot(chords[:, 0], chords[:, 1])
    if np.any(lengths <= 0.0):
        raise ValueError("consecutive waypoints must differ")
    if times is None:
        t = np.concatenate([[0.0], np.cumsum(lengths) / speed])
    else:
        t = np.asarray(times, dtype=np.float64)
        if t.shape != (pts.shape[0],) or np.any(np.diff(t) <= 0.0):
            raise ValueError("waypoint times must be strictly increasing, one per waypoint")
    v0 = speed * chords[0] / lengths[0]
    v1 = speed * chords[-1] / lengths[-1]
    coefs = []
    breaks = None
    for dim in range(2):
        n_end = (degree - 1) // 2
        left = [(1, v0[dim])] + [(j, 0.0) for j in range(2, n_end + 1)]
        right = [(1, v1[dim])] + [(j, 0.0) for j in range(2, n_end + 1)]
        spl = make_interp_spline(t, pts[:, dim], k=degree, bc_type=(left, right))
        pp = PPoly.from_spline(BSpline(spl.t, spl.c, spl.k))
        keep = np.diff(pp.x) > 0.0
        coefs.append(pp.c[:, keep].T.ravel())
        breaks = np.concatenate([pp.x[:-1][keep], [pp.x[1:][keep][-1]]])
    n_seg = len(breaks) - 1
    return np.concatenate([[float(n_seg), float(degree)], breaks, coefs[0], coefs[1]])


@kernel_function
def _horner3(c, base, k, tau):
    """(p, p′, p″, p‴) of the polynomial Σ c[base + j] τ^{k−j} at τ."""
    p = 0.0
    d1 = 0.0
    d2 = 0.0
    d3 = 0.0
    for j in range(k + 1):
        d3 = d3 * tau + d2
        d2 = d2 * tau + d1
        d1 = d1 * tau + p
        p = p * tau + c[base + j]
    return p, d1, 2.0 * d2, 6.0 * d3


@kernel_function
def _spline(rp, t):
    n = int(rp[0])
    k = int(rp[1])
    b0 = 2
    lo = 0
    hi = n - 1
    while lo < hi:  # last piece whose left breakpoint is ≤ t (clamped to the first/last piece)
        mid = (lo + hi + 1) // 2
        if rp[b0 + mid] <= t:
            lo = mid
        else:
            hi = mid - 1
    tau = t - rp[b0 + lo]
    cx0 = b0 + n + 1
    cy0 = cx0 + n * (k + 1)
    x, x1, x2, x3 = _horner3(rp, cx0 + lo * (k + 1), k, tau)
    y, y1, y2, y3 = _horner3(rp, cy0 + lo * (k + 1), k, tau)
    return x, x1, x2, x3, y, y1, y2, y3


@kernel_function
def position_derivatives(kind, rp, t):
    """(x, ẋ, ẍ, x⃛, y, ẏ, ÿ, y⃛) of reference ``kind`` at time t [s]."""
    if kind == CIRCLE:
        cx, cy, radius, om, ph = rp[0], rp[1], rp[2], rp[3], rp[4]
        angle = om * t + ph
        c = math.cos(angle)
        s = math.sin(angle)
        return (cx + radius * c, -radius * om * s, -radius * om * om * c,
                radius * om * om * om * s, cy + radius * s, radius * om * c,
                -radius * om * om * s, -radius * om * om * om * c)
    if kind == LINE:
        c = math.cos(rp[2])
        s = math.sin(rp[2])
        return (rp[0] + rp[3] * c * t, rp[3] * c, 0.0, 0.0, rp[1] + rp[3] * s * t, rp[3] * s,
                0.0, 0.0)
    if kind == FIGURE_EIGHT:
        cx, cy, amp, om = rp[0], rp[1], rp[2], rp[3]
        a1 = om * t
        s1 = math.sin(a1)
        c1 = math.cos(a1)
        s2 = math.sin(2.0 * a1)
        c2 = math.cos(2.0 * a1)
        return (cx + amp * s1, amp * om * c1, -amp * om * om * s1, -amp * om * om * om * c1,
                cy + 0.5 * amp * s2, amp * om * c2, -2.0 * amp * om * om * s2,
                -4.0 * amp * om * om * om * c2)
    if kind == SPLINE:
        return _spline(rp, t)
    nan = math.nan
    return nan, nan, nan, nan, nan, nan, nan, nan


@kernel_function
def reference_state(kind, rp, t):
    """(x_d, y_d, θ_d, v_d, ω_d, v̇_d, ω̇_d, ẋ_d, ẏ_d) at time t [s]."""
    x, x1, x2, x3, y, y1, y2, y3 = position_derivatives(kind, rp, t)
    v2 = x1 * x1 + y1 * y1
    v = math.sqrt(v2)
    theta = math.atan2(y1, x1)
    if v2 > 0.0:
        omega = (x1 * y2 - y1 * x2) / v2
        v_dot = (x1 * x2 + y1 * y2) / v
        omega_dot = (x1 * y3 - y1 * x3) / v2 - 2.0 * omega * v_dot / v
    else:
        omega = 0.0
        v_dot = math.sqrt(x2 * x2 + y2 * y2)
        omega_dot = 0.0
    return x, y, theta, v, omega, v_dot, omega_dot, x1, y1


@kernel_function
def tracking_reference(kind, rp, t):
    """(x_d, y_d, θ_d, v_d, ω_d, cos θ_d, sin θ_d, v̇_d, ω̇_d) at t [s]: what the cascade tracks.
    cos and sin are of the reference's direction of motion, from ṗ_d/v_d (no library call while
    v_d > 0)."""
    x_d, y_d, theta_d, v_d, omega_d, v_dot, omega_dot, x1, y1 = reference_state(kind, rp, t)
    if v_d > 0.0:
        cos_d = x1 / v_d
        sin_d = y1 / v_d
    else:
        cos_d = math.cos(theta_d)
        sin_d = math.sin(theta_d)
    return x_d, y_d, theta_d, v_d, omega_d, cos_d, sin_d, v_dot, omega_dot


@njit(cache=True)
def _speeds(kind, rp, ts):
    out = np.empty(ts.shape[0])
    for i in range(ts.shape[0]):
        _, x1, _, _, _, y1, _, _ = position_derivatives(kind, rp, ts[i])
        out[i] = math.sqrt(x1 * x1 + y1 * y1)
    return out


def check_feasible(kind: int, rp: np.ndarray, t_final: float, *, name: str = "reference",
                   context: str = "", v_min: float = V_MIN, step: float = 1e-3) -> None:
    """Raise ``ValueError`` if v_d < ``v_min`` [m/s] anywhere on a grid of spacing ``step`` [s]
    (coarser for runs longer than 2000 s: at most 2e6 samples) over [0, t_final]:
    θ_d = atan2(ẏ_d, ẋ_d) is undefined where the reference stops."""
    n = min(max(2, int(math.ceil(t_final / step)) + 1), 2_000_001)  # ≤ 16 MB of samples
    ts = np.linspace(0.0, t_final, n)
    speeds = _speeds(kind, np.asarray(rp, dtype=np.float64), ts)
    bad = np.flatnonzero(~(speeds >= v_min))
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"reference '{name}'{context} is infeasible: v_d = {speeds[i]:.3g} m/s at t = {ts[i]:.6g} s "
            f"(needs v_d >= {v_min:g} m/s on [0, {t_final:g}] s, because the heading "
            f"θ_d = atan2(ẏ_d, ẋ_d) is undefined where the reference stops)")


def evaluate_reference(kind: int, rp: np.ndarray, t: np.ndarray) -> dict[str, np.ndarray]:
    """Reference signals on a time grid, as named arrays (for plots and tests)."""
    names = ("x_d", "y_d", "theta_d", "v_d", "omega_d", "v_d_dot", "omega_d_dot")
    values = _states(kind, np.asarray(rp, dtype=np.float64), np.asarray(t, dtype=np.float64))
    return {name: values[:, j] for j, name in enumerate(names)}


@njit(cache=True)
def _states(kind, rp, ts):
    out = np.empty((ts.shape[0], 7))
    for i in range(ts.shape[0]):
        state = reference_state(kind, rp, ts[i])
        for j in range(7):
            out[i, j] = state[j]
    return out
