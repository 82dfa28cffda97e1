"""Peers for the benchmarks: the thesis closed loop written again in plain Python.

These exist only to be timed against ddmr (``benchmarks/run_all.py``); ddmr itself never imports
them. ``pure_python_run`` is the sampled-data loop of ``ddmr.sim.engine`` (controller every T,
torque held, RK4 substeps) with the thesis cascade of ``ddmr.control`` in scalar ``math`` code;
``continuous_rhs`` is the same cascade as a continuous-time closed loop (the desired wheel angles
and the derivative filter become ODE states) for ``scipy.integrate.solve_ivp`` and
python-control's ``input_output_response``.
"""

from __future__ import annotations

import math
import time

import numpy as np


class _Budget(Exception):
    """Raised inside a right-hand side when the wall-clock budget is spent."""


_SURFACE = ("alpha", "beta", "eta1", "eta2", "epsilon", "delta")


def _surface(table):
    return tuple(getattr(table, name) for name in _SURFACE)


def _params(scenario):
    p = scenario.robot
    n = scenario.controller_model
    M = p.mass_matrix
    det = M[0, 0] ** 2 - M[0, 1] ** 2
    Mn = n.mass_matrix
    ctrl = scenario.controller
    inner = ctrl.inner
    ref = scenario.reference
    return {
        "r": p.r, "D": p.D, "c": p.coriolis_coefficient, "Mi11": M[0, 0] / det,
        "Mi12": -M[0, 1] / det,
        "rn": n.r, "Dn": n.D, "cn": n.coriolis_coefficient, "M11": Mn[0, 0], "M12": Mn[0, 1],
        "rot": _surface(ctrl.outer.rotational), "trans": _surface(ctrl.outer.translational),
        "surf": _surface(inner.surface),
        "reach": (inner.k1, inner.k2, inner.f0, inner.f1, inner.f2, float(inner.rho), inner.lam,
                  inner.rho_max, inner.sigma),
        "floor": ctrl.guard_floor, "tau_f": ctrl.derivative_filter, "limit": ctrl.torque_limit,
        "ref": (ref.center_x, ref.center_y, ref.radius, ref.omega, ref.phase),
        "amp": scenario.disturbance.matched.amplitude,
        "freq": scenario.disturbance.matched.frequency,
    }


def _logistic(z):
    if z >= 0.0:
        return 1.0 / (1.0 + math.exp(-z))
    ez = math.exp(z)
    return ez / (1.0 + ez)


def _sign(x):
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


def _gft(x, sp):
    alpha, beta, eta1, eta2, eps, delta = sp
    u = abs(x)
    return (2.0 * alpha * _logistic(eta1 * (u - eps)) * x
            + 2.0 * beta * _logistic(-eta2 * (u - eps)) * u ** delta * _sign(x))


def _gft_d(x, sp, floor):
    alpha, beta, eta1, eta2, eps, delta = sp
    u = abs(x)
    aw = 2.0 * alpha * _logistic(eta1 * (u - eps))
    bw = 2.0 * beta * _logistic(-eta2 * (u - eps))
    ud = u ** delta
    g = aw * x + bw * ud * _sign(x)
    da = eta1 * aw * (1.0 - aw / (2.0 * alpha))
    db = -eta2 * bw * (1.0 - bw / (2.0 * beta))
    pt = delta * floor ** (delta - 1.0) if u < floor else delta * ud / u
    return g, aw + da * u + db * ud + bw * pt


def _reach(s, rp):
    k1, k2, f0, f1, f2, rho, lam, rho_max, sigma = rp
    u = abs(s)
    if u == 0.0:
        return 0.0
    lu = math.log(u)
    lp = rho * lu
    th = 1.0 if lp > 3.0 else (0.0 if lp < -60.0 else math.tanh(math.exp(lp)))
    g1 = f0 + f1 * th - f2 * math.tanh(lam * u * u)
    g2 = (f0 + f1 - f2) if u >= 1.0 else 1.0
    return (k1 * math.exp(g1 * lu) + k2 * (u if g2 == 1.0 else math.exp(g2 * lu))
            + rho_max + sigma) * _sign(s)


def _wrap(a):
    w = a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))
    if w <= -math.pi:
        w += 2.0 * math.pi
    elif w > math.pi:
        w -= 2.0 * math.pi
    return w


def _reference(t, ref):
    cx, cy, R, om, ph = ref
    a = om * t + ph
    c, s = math.cos(a), math.sin(a)
    x1, y1 = -R * om * s, R * om * c
    x2, y2 = -R * om * om * c, -R * om * om * s
    v2 = x1 * x1 + y1 * y1
    return cx + R * c, cy + R * s, math.atan2(y1, x1), math.sqrt(v2), (x1 * y2 - y1 * x2) / v2


def _outer(t, x, y, th, q):
    xd, yd, thd, vd, wd = _reference(t, q["ref"])
    dx, dy = xd - x, yd - y
    c, s = math.cos(th), math.sin(th)
    xe, ye, the = c * dx + s * dy, -s * dx + c * dy, _wrap(thd - th)
    vc = vd + wd * (xe + ye) + _gft(xe - ye, q["trans"])
    wc = wd + _gft(the, q["rot"])
    return (vc + q["Dn"] * wc) / q["rn"], (vc - q["Dn"] * wc) / q["rn"]


def _inner(er, el, edr, edl, accr, accl, wr, wl, q):
    gr, gpr = _gft_d(er, q["surf"], q["floor"])
    gl, gpl = _gft_d(el, q["surf"], q["floor"])
    ur = accr + gpr * edr + _reach(edr + gr, q["reach"])
    ul = accl + gpl * edl + _reach(edl + gl, q["reach"])
    ct = q["cn"] * 0.5 * q["rn"] * (wr - wl) / q["Dn"]
    lim = q["limit"]
    tr = q["M11"] * ur + q["M12"] * ul + ct * wl
    tl = q["M12"] * ur + q["M11"] * ul - ct * wr
    return min(max(tr, -lim), lim), min(max(tl, -lim), lim)


def _plant(th, wr, wl, tr, tl, rho, q):
    r, D = q["r"], q["D"]
    v = 0.5 * r * (wr + wl)
    om = 0.5 * r * (wr - wl) / D
    ct = q["c"] * om
    br, bl = tr - ct * wl, tl + ct * wr
    return (v * math.cos(th), v * math.sin(th), om,
            q["Mi11"] * br + q["Mi12"] * bl + rho, q["Mi12"] * br + q["Mi11"] * bl + rho)


def pure_python_run(scenario) -> np.ndarray:
    """One sampled-data run of the thesis cascade in plain Python; returns the final state
    (x, y, θ, φ_r, φ_l, φ̇_r, φ̇_l). No external torque (the thesis-circle scenario)."""
    q = _params(scenario)
    T = scenario.sim.control_period
    m = scenario.sim.substeps
    h = T / m
    X = list(scenario.initial.as_tuple())
    amp, freq = q["amp"], q["freq"]
    tau_f = q["tau_f"]
    prd = pld = acc_r = acc_l = 0.0
    first = True
    for k in range(scenario.sim.n_steps):
        t = k * T
        rd, ld = _outer(t, X[0], X[1], X[2], q)
        if first:
            phrd, phld, prd, pld, first = X[3], X[4], rd, ld, False
        gain = T / (tau_f + T)
        acc_r += gain * ((rd - prd) / T - acc_r)
        acc_l += gain * ((ld - pld) / T - acc_l)
        prd, pld = rd, ld
        tr, tl = _inner(phrd - X[3], phld - X[4], rd - X[5], ld - X[6], acc_r, acc_l,
                        X[5], X[6], q)
        phrd += T * rd
        phld += T * ld
        for j in range(m):
            ts = t + j * h
            x, y, th, pr, pl, wr, wl = X
            r0, rh, r1 = (amp * math.sin(freq * ts), amp * math.sin(freq * (ts + 0.5 * h)),
                          amp * math.sin(freq * (ts + h))) if amp else (0.0, 0.0, 0.0)
            k1 = _plant(th, wr, wl, tr, tl, r0, q)
            k2 = _plant(th + 0.5 * h * k1[2], wr + 0.5 * h * k1[3], wl + 0.5 * h * k1[4], tr, tl,
                        rh, q)
            k3 = _plant(th + 0.5 * h * k2[2], wr + 0.5 * h * k2[3], wl + 0.5 * h * k2[4], tr, tl,
                        rh, q)
            k4 = _plant(th + h * k3[2], wr + h * k3[3], wl + h * k3[4], tr, tl, r1, q)
            s6 = h / 6.0
            X = [x + s6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]),
                 y + s6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]),
                 th + s6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2]),
                 pr + s6 * (wr + 2 * (wr + 0.5 * h * k1[3]) + 2 * (wr + 0.5 * h * k2[3])
                            + wr + h * k3[3]),
                 pl + s6 * (wl + 2 * (wl + 0.5 * h * k1[4]) + 2 * (wl + 0.5 * h * k2[4])
                            + wl + h * k3[4]),
                 wr + s6 * (k1[3] + 2 * k2[3] + 2 * k3[3] + k4[3]),
                 wl + s6 * (k1[4] + 2 * k2[4] + 2 * k3[4] + k4[4])]
    return np.array(X)


def continuous_rhs(scenario):
    """(f, x0): the closed loop as one ODE ẋ = f(t, x) in 11 states: the plant (7), the desired
    wheel angles φ_rd, φ_ld (φ̇_d integrated), and the filtered wheel-speed commands z_r, z_l
    (ż = (φ̇_d − z)/τ_f, φ̈_d ≈ ż: the continuous form of the kernel's filtered derivative)."""
    q = _params(scenario)
    tau_f = max(q["tau_f"], 1e-4)
    amp, freq = q["amp"], q["freq"]
    X0 = list(scenario.initial.as_tuple())
    rd0, ld0 = _outer(0.0, X0[0], X0[1], X0[2], q)
    x0 = np.array(X0 + [X0[3], X0[4], rd0, ld0])
    calls = [0]

    def f(t, s):
        calls[0] += 1
        x, y, th, pr, pl, wr, wl, phrd, phld, zr, zl = s
        rd, ld = _outer(t, x, y, th, q)
        accr, accl = (rd - zr) / tau_f, (ld - zl) / tau_f
        tr, tl = _inner(phrd - pr, phld - pl, rd - wr, ld - wl, accr, accl, wr, wl, q)
        rho = amp * math.sin(freq * t)
        xd, yd, thd, ar, al = _plant(th, wr, wl, tr, tl, rho, q)
        return [xd, yd, thd, wr, wl, ar, al, rd, ld, accr, accl]

    f.calls = calls
    return f, x0


def solve_ivp_run(scenario, *, budget_s: float, method: str = "RK45"):
    """``solve_ivp`` on the continuous closed loop over [0, t_final] until done or until
    ``budget_s`` [s] of wall time are spent; returns (simulated time reached [s], RHS calls,
    wall [s], finished)."""
    from scipy.integrate import solve_ivp

    f, x0 = continuous_rhs(scenario)
    start = time.perf_counter()
    reached = [0.0]

    def g(t, s):
        if time.perf_counter() - start > budget_s:
            raise _Budget
        reached[0] = t
        return f(t, s)

    try:
        solve_ivp(g, (0.0, scenario.sim.t_final), x0, method=method, rtol=1e-6, atol=1e-9)
        finished = True
        reached[0] = scenario.sim.t_final
    except _Budget:
        finished = False
    return reached[0], f.calls[0], time.perf_counter() - start, finished


def control_run(scenario, *, t_span: float, n_points: int = 101):
    """python-control ``input_output_response`` of the closed loop as a ``NonlinearIOSystem``
    (no inputs, 11 states) over [0, t_span]; returns (RHS calls, wall [s])."""
    import control as ct

    f, x0 = continuous_rhs(scenario)
    sys = ct.nlsys(lambda t, x, u, params: np.asarray(f(t, x)), None, inputs=0,
                   states=len(x0), outputs=len(x0), name="ddmr_closed_loop")
    t = np.linspace(0.0, t_span, n_points)
    start = time.perf_counter()
    ct.input_output_response(sys, t, 0.0, x0, solve_ivp_method="RK45",
                             solve_ivp_kwargs={"rtol": 1e-6, "atol": 1e-9})
    return f.calls[0], time.perf_counter() - start


# --- the same loop compiled with numba: an independent numba implementation ------------------

def _numba_helpers():
    """The scalar helpers above, each compiled by numba from its own source (so that they call
    each other compiled): the building blocks of ``numba_run``."""
    import inspect

    from numba import njit

    ns = {"math": math}
    for fn in (_logistic, _sign, _gft, _gft_d, _reach, _wrap, _reference):
        exec(inspect.getsource(fn), ns)  # noqa: S102 - our own source, re-bound to compiled peers
        ns[fn.__name__] = njit(ns[fn.__name__])
    return ns


_NUMBA = {}


def _numba_loop_factory():
    from numba import njit

    h_ = _numba_helpers()
    gft, gft_d, reach, wrap, reference = (h_["_gft"], h_["_gft_d"], h_["_reach"], h_["_wrap"],
                                          h_["_reference"])

    @njit
    def plant(th, wr, wl, tr, tl, r, D, c, mi11, mi12):
        v = 0.5 * r * (wr + wl)
        om = 0.5 * r * (wr - wl) / D
        ct = c * om
        br, bl = tr - ct * wl, tl + ct * wr
        return (v * math.cos(th), v * math.sin(th), om, mi11 * br + mi12 * bl,
                mi12 * br + mi11 * bl)

    @njit
    def loop(X, T, m, n_steps, plant_p, model_p, rot, trans, surf, rp, floor, tau_f, limit,
             ref):
        r, D, c, mi11, mi12 = plant_p
        rn, Dn, cn, m11, m12 = model_p
        h = T / m
        prd = pld = acc_r = acc_l = phrd = phld = 0.0
        for k in range(n_steps):
            t = k * T
            xd, yd, thd, vd, wd = reference(t, ref)
            dx, dy = xd - X[0], yd - X[1]
            cs, sn = math.cos(X[2]), math.sin(X[2])
            xe, ye, the = cs * dx + sn * dy, -sn * dx + cs * dy, wrap(thd - X[2])
            vc = vd + wd * (xe + ye) + gft(xe - ye, trans)
            wc = wd + gft(the, rot)
            rd, ld = (vc + Dn * wc) / rn, (vc - Dn * wc) / rn
            if k == 0:
                phrd, phld, prd, pld = X[3], X[4], rd, ld
            gain = T / (tau_f + T)
            acc_r += gain * ((rd - prd) / T - acc_r)
            acc_l += gain * ((ld - pld) / T - acc_l)
            prd, pld = rd, ld
            er, el, edr, edl = phrd - X[3], phld - X[4], rd - X[5], ld - X[6]
            gr, gpr = gft_d(er, surf, floor)
            gl, gpl = gft_d(el, surf, floor)
            ur = acc_r + gpr * edr + reach(edr + gr, rp)
            ul = acc_l + gpl * edl + reach(edl + gl, rp)
            ct = cn * 0.5 * rn * (X[5] - X[6]) / Dn
            tr = min(max(m11 * ur + m12 * ul + ct * X[6], -limit), limit)
            tl = min(max(m12 * ur + m11 * ul - ct * X[5], -limit), limit)
            phrd += T * rd
            phld += T * ld
            for _ in range(m):
                th, wr, wl = X[2], X[5], X[6]
                k1 = plant(th, wr, wl, tr, tl, r, D, c, mi11, mi12)
                k2 = plant(th + 0.5 * h * k1[2], wr + 0.5 * h * k1[3], wl + 0.5 * h * k1[4], tr,
                           tl, r, D, c, mi11, mi12)
                k3 = plant(th + 0.5 * h * k2[2], wr + 0.5 * h * k2[3], wl + 0.5 * h * k2[4], tr,
                           tl, r, D, c, mi11, mi12)
                k4 = plant(th + h * k3[2], wr + h * k3[3], wl + h * k3[4], tr, tl, r, D, c, mi11,
                           mi12)
                s6 = h / 6.0
                X[0] += s6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
                X[1] += s6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
                X[2] += s6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
                X[3] += s6 * (wr + 2 * (wr + 0.5 * h * k1[3]) + 2 * (wr + 0.5 * h * k2[3])
                              + wr + h * k3[3])
                X[4] += s6 * (wl + 2 * (wl + 0.5 * h * k1[4]) + 2 * (wl + 0.5 * h * k2[4])
                              + wl + h * k3[4])
                X[5] += s6 * (k1[3] + 2 * k2[3] + 2 * k3[3] + k4[3])
                X[6] += s6 * (k1[4] + 2 * k2[4] + 2 * k3[4] + k4[4])
        return X

    return loop


def numba_run(scenario) -> np.ndarray:
    """``pure_python_run`` compiled by numba (no matched term, no traces, no checks: only the
    final state), an independent numba implementation of the thesis loop."""
    if "loop" not in _NUMBA:
        _NUMBA["loop"] = _numba_loop_factory()
    q = _params(scenario)
    assert q["amp"] == 0.0, "numba_run has no matched disturbance"
    return _NUMBA["loop"](np.array(scenario.initial.as_tuple(), dtype=np.float64),
                          scenario.sim.control_period, scenario.sim.substeps,
                          scenario.sim.n_steps, (q["r"], q["D"], q["c"], q["Mi11"], q["Mi12"]),
                          (q["rn"], q["Dn"], q["cn"], q["M11"], q["M12"]), q["rot"], q["trans"],
                          q["surf"], q["reach"], q["floor"], q["tau_f"], q["limit"], q["ref"])
