"""Metrics against closed forms on synthetic traces, and against plain numpy on a real run."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ddmr.analysis.metrics import (
    METRIC_NAMES, SLIDING_METRICS, TRACKING_METRICS, compute_metrics, finite_time_bound,
    metrics_dict, spectral_share,
)
from ddmr.kernel.accumulator import (
    N_ACC, accumulate_trace, metrics_config, metrics_finalize, metrics_finalize_into,
    metrics_init, metrics_initial, metrics_update, tracking_error_sample,
)
from ddmr.kernel.surfaces import gft_libm as gft
from ddmr.config.schema import (
    CascadeController, InitialState, OpenLoopController, Scenario, SimSettings,
)
from ddmr.sim import simulate
from ddmr.sim.results import Divergence, SimResult

CASCADE_REPORTS = ("x_d", "y_d", "theta_d", "x_e", "y_e", "theta_e", "e_r", "e_l", "s_r",
                   "s_l", "guard_count")


def test_initial_accumulator_tuple_equals_the_array():
    np.testing.assert_array_equal(np.array(metrics_initial()), metrics_init())
    assert len(metrics_initial()) == N_ACC


def _run(t_end, T, pos=None, head=None, tau_r=None, tau_l=None, wr=None, wl=None, s_r=None,
         s_l=None, guard=None, cfg=None):
    """Accumulator over synthetic traces; returns name -> value (NaN for none)."""
    t = np.arange(int(round(t_end / T)) + 1) * T
    n = t.size
    z = np.zeros(n)

    def arr(a):
        return z.copy() if a is None else np.ascontiguousarray(a, dtype=np.float64)

    out = accumulate_trace(t, T, arr(pos), arr(head), arr(tau_r), arr(tau_l), arr(wr), arr(wl),
                           arr(s_r), arr(s_l), arr(guard),
                           metrics_config() if cfg is None else cfg)
    return dict(zip(METRIC_NAMES, out))


def _time(t_end, T):
    return np.arange(int(round(t_end / T)) + 1) * T


def test_tracking_error_sample_wraps_heading():
    pos, head = tracking_error_sample(1.0, 2.0, -math.pi + 0.1, 4.0, 6.0, math.pi - 0.1)
    assert pos == pytest.approx(5.0, rel=1e-15)
    assert head == pytest.approx(0.2, rel=1e-12)  # across ±π, not 2π − 0.2
    assert tracking_error_sample(0.0, 0.0, 0.3, 0.0, 0.0, 0.3 + 4 * math.pi)[1] == pytest.approx(
        0.0, abs=1e-12)


# --- tracking integrals ---------------------------------------------------------------------
def test_exponential_error_integrals_match_closed_forms():
    T, t_end = 1e-3, 5.0
    t = _time(t_end, T)
    e = np.exp(-t)
    m = _run(t_end, T, pos=e, head=0.5 * e)
    n = t.size - 1  # periods
    # left rectangle rule: geometric sums (exact) ...
    assert m["iae_position"] == pytest.approx(T * (1 - math.exp(-n * T)) / (1 - math.exp(-T)),
                                              rel=1e-12)
    assert m["ise_position"] == pytest.approx(
        T * (1 - math.exp(-2 * n * T)) / (1 - math.exp(-2 * T)), rel=1e-12)
    # ... and the continuous integrals to O(T)
    assert m["iae_position"] == pytest.approx(1 - math.exp(-t_end), rel=T)
    assert m["ise_position"] == pytest.approx((1 - math.exp(-2 * t_end)) / 2, rel=1.1 * T)
    itae = 1 - (1 + t_end) * math.exp(-t_end)  # ∫ t e^{-t} dt
    assert m["itae_position"] == pytest.approx(itae, rel=2 * T)
    assert m["rms_position_error"] == pytest.approx(math.sqrt(m["ise_position"] / t_end),
                                                    rel=1e-14)
    assert m["duration"] == pytest.approx(t_end, rel=1e-14)
    assert m["final_position_error"] == pytest.approx(math.exp(-t_end), rel=1e-14)
    assert m["final_heading_error"] == pytest.approx(0.5 * math.exp(-t_end), rel=1e-14)
    # e^{-t} ≤ 0.01 from t = ln 100 on; 0.5 e^{-t} ≤ 0.01 from ln 50 on
    assert m["time_position_within"] == pytest.approx(math.log(100), abs=T)
    assert m["time_position_within"] >= math.log(100)
    assert m["time_heading_within"] == pytest.approx(math.log(50), abs=T)


def test_enter_and_stay_moves_when_the_signal_leaves_the_band():
    T, t_end = 1e-3, 4.0
    t = _time(t_end, T)
    pos = np.where(t < 1.0, 0.05, 0.001)
    m = _run(t_end, T, pos=pos, head=pos)
    assert m["time_position_within"] == pytest.approx(1.0, abs=1e-12)
    # leave the band during [2.5, 2.7): the entry moves to the first sample at or after 2.7
    pos2 = pos.copy()
    pos2[(t >= 2.5) & (t < 2.7)] = 0.02
    m2 = _run(t_end, T, pos=pos2, head=pos)
    first_back = t[np.nonzero((t >= 2.7 - 1e-12))[0][0]]
    assert m2["time_position_within"] == pytest.approx(first_back, abs=1e-12)
    assert m2["time_heading_within"] == pytest.approx(1.0, abs=1e-12)
    # outside at the last sample -> never settled
    pos3 = pos.copy()
    pos3[-1] = 0.5
    assert math.isnan(_run(t_end, T, pos=pos3, head=pos)["time_position_within"])
    # never outside -> settled from the first sample
    assert _run(t_end, T, pos=np.full(t.size, 1e-3), head=pos)["time_position_within"] == 0.0
    # exactly at the tolerance counts as within (≤)
    assert _run(t_end, T, pos=np.full(t.size, 0.01), head=pos)["time_position_within"] == 0.0


# --- torques --------------------------------------------------------------------------------
def test_sine_torque_peak_rms_total_variation():
    T, t_end, A, f = 1e-3, 3.0, 2.5, 2.0
    t = _time(t_end, T)
    tau = A * np.sin(2 * np.pi * f * t)  # samples hit the extrema (every 125 samples)
    m = _run(t_end, T, tau_r=tau, tau_l=np.full(t.size, -0.7))
    assert m["peak_tau_r"] == pytest.approx(A, rel=1e-12)
    assert m["peak_tau_l"] == pytest.approx(0.7, rel=1e-15)
    # a whole number of periods: the mean of sin² over uniform samples is exactly 1/2
    assert m["rms_tau_r"] == pytest.approx(A / math.sqrt(2), rel=1e-12)
    assert m["rms_tau_l"] == pytest.approx(0.7, rel=1e-12)
    # total variation of a sine: 4A per period
    assert m["chattering_r"] == pytest.approx(4 * A * f, rel=1e-12)
    assert m["chattering_l"] == 0.0


def test_first_sample_spike_is_separated():
    T, t_end = 1e-3, 1.0
    t = _time(t_end, T)
    tau = 0.3 * np.cos(2 * np.pi * 5 * t)
    tau[0] = 1000.0
    m = _run(t_end, T, tau_r=tau, tau_l=-tau)
    assert m["peak_tau_r"] == 1000.0
    assert m["peak_tau_l"] == 1000.0
    assert m["peak_tau_r_after_first"] == pytest.approx(np.abs(tau[1:]).max(), rel=1e-15)
    tv_all = np.abs(np.diff(tau)).sum()
    tv_after = np.abs(np.diff(tau[1:])).sum()
    assert m["chattering_r"] == pytest.approx(tv_all / t_end, rel=1e-12)
    assert m["chattering_r_after_first"] == pytest.approx(tv_after / (t_end - T), rel=1e-12)
    assert m["chattering_r"] > 1000.0 / t_end
    # cos(2π·5 t) from t = T to 1: TV = 4·0.3·5 minus the piece from cos(0) to cos(2π 5 T)
    expected = (4 * 0.3 * 5 - 0.3 * (1 - math.cos(2 * math.pi * 5 * T))) / (t_end - T)
    assert m["chattering_r_after_first"] == pytest.approx(expected, rel=1e-9)


def test_energy_rectangle_rule_consistent_with_zoh():
    T, t_end, c, b = 1e-3, 2.0, 3.0, 4.0
    t = _time(t_end, T)
    n = t.size - 1
    # τ = c held, φ̇ = b t: ∫ τ φ̇ dt = c b t_end²/2; left rectangles give c b T² n(n−1)/2
    m = _run(t_end, T, tau_r=np.full(t.size, c), tau_l=np.full(t.size, -c), wr=b * t, wl=b * t)
    assert m["energy_r"] == pytest.approx(c * b * T * T * n * (n - 1) / 2, rel=1e-12)
    assert m["energy_r"] == pytest.approx(c * b * t_end ** 2 / 2, rel=T)
    assert m["energy_l"] == pytest.approx(m["energy_r"], rel=1e-15)  # |τ φ̇|: sign-free
    assert m["energy"] == pytest.approx(2 * m["energy_r"], rel=1e-15)


# --- sliding variables ----------------------------------------------------------------------
def test_switching_rate_counts_zero_crossings():
    T, t_end, f, ph = 1e-3, 2.0, 7.0, 0.3
    t = _time(t_end, T)
    s = np.sin(2 * np.pi * f * t + ph)
    # zeros of sin(2π f t + ph) in (0, t_end]: 2π f t + ph = kπ
    k = np.arange(1, 100)
    zeros = (k * np.pi - ph) / (2 * np.pi * f)
    n_zero = int(np.sum((zeros > 0) & (zeros <= t_end)))
    m = _run(t_end, T, s_r=s, s_l=-0.5 * s)
    assert m["switching_rate_r"] == pytest.approx(n_zero / t_end, rel=1e-12)
    assert m["switching_rate_l"] == pytest.approx(n_zero / t_end, rel=1e-12)


def test_switching_skips_exact_zeros():
    T = 0.1
    s = np.array([1.0, 0.0, 0.0, -1.0, 0.0, 2.0, 3.0, 0.0, 4.0])
    m = _run(0.8, T, s_r=s, s_l=np.abs(s))
    assert m["switching_rate_r"] == pytest.approx(2 / 0.8, rel=1e-12)
    assert m["switching_rate_l"] == 0.0


def test_reaching_time_of_band():
    T, t_end = 1e-3, 2.0
    t = _time(t_end, T)
    s = 5.0 * np.exp(-10.0 * t)
    m = _run(t_end, T, s_r=s, s_l=-s)
    t_hit = math.log(5.0 / 0.1) / 10.0  # 5 e^{-10 t} = 0.1
    for w in ("r", "l"):
        assert t_hit <= m[f"reaching_time_{w}"] < t_hit + T
    # a bump back out of the band later moves the entry
    s2 = s.copy()
    s2[t > 1.5 - 1e-12] = 0.0
    s2[(t >= 1.2) & (t < 1.3)] = -0.2
    m2 = _run(t_end, T, s_r=s2, s_l=s)
    assert m2["reaching_time_r"] == pytest.approx(t[np.nonzero(t >= 1.3 - 1e-12)[0][0]])
    # never within -> NaN (None in compute_metrics)
    assert math.isnan(_run(t_end, T, s_r=np.ones(t.size))["reaching_time_r"])


def test_guard_count_is_the_final_counter():
    t = _time(1.0, 0.01)
    m = _run(1.0, 0.01, guard=np.floor(t * 37.0))
    assert m["guard_count"] == 37.0


# --- accumulator API ------------------------------------------------------------------------
def test_accumulator_state_is_small_and_finalize_variants_agree():
    assert N_ACC * 8 <= 2048
    acc = metrics_init()
    assert acc.dtype == np.float64 and acc.size == N_ACC
    cfg = metrics_config()
    rng = np.random.default_rng(3)
    vals = rng.normal(size=(50, 8))
    for k in range(50):
        metrics_update(acc, k, 0.01 * k, 0.01, *np.abs(vals[k, :2]), *vals[k, 2:], 0.0, cfg)
    a = metrics_finalize(acc)
    b = np.empty(len(METRIC_NAMES))
    metrics_finalize_into(acc, b)
    assert a.size == len(METRIC_NAMES)
    np.testing.assert_array_equal(a, b)
    assert a[METRIC_NAMES.index("peak_tau_r")] == np.abs(vals[:, 2]).max()


def test_metrics_dict_converts_and_drops():
    values = np.arange(len(METRIC_NAMES), dtype=float)
    values[METRIC_NAMES.index("time_position_within")] = np.nan
    d = metrics_dict(values)
    assert list(d) == list(METRIC_NAMES)
    assert d["time_position_within"] is None
    assert d["duration"] == 0.0 and d["peak_tau_r"] == float(METRIC_NAMES.index("peak_tau_r"))
    assert d["guard_count"] == len(METRIC_NAMES) - 1 and isinstance(d["guard_count"], int)
    ol = metrics_dict(values, tracking=False, sliding=False)
    assert set(ol) == set(METRIC_NAMES) - set(TRACKING_METRICS) - set(SLIDING_METRICS)


def test_metrics_config_rejects_bad_thresholds():
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError):
            metrics_config(pos_tol=bad)


# --- spectral share -------------------------------------------------------------------------
def test_spectral_share_of_two_tones():
    T, t_end = 1e-3, 4.5
    t = _time(t_end, T)
    a1, a2 = 3.0, 1.0
    # 10 Hz and 120 Hz fall on FFT bins of the 4 s analysed after skip = 0.5 s; a trend and an
    # offset are removed by the detrending
    tau = 7.0 + 2.0 * t + a1 * np.cos(2 * np.pi * 10 * t) + a2 * np.cos(2 * np.pi * 120 * t)
    share = spectral_share(tau[:-1], T, cutoff=50.0, skip=0.5)
    assert share == pytest.approx(a2 ** 2 / (a1 ** 2 + a2 ** 2), abs=1e-4)
    assert spectral_share(tau[:-1], T, cutoff=150.0) == pytest.approx(0.0, abs=1e-4)
    assert spectral_share(tau[:-1], T, cutoff=5.0) == pytest.approx(1.0, abs=1e-4)


def test_spectral_share_none_cases():
    T = 1e-3
    t = _time(2.0, T)
    assert spectral_share(np.full(t.size, 0.78), T) is None  # no variation
    assert spectral_share(3.0 + 2.0 * t, T) is None  # a pure trend
    assert spectral_share(np.sin(t), T, cutoff=500.0) is None  # at Nyquist
    assert spectral_share(np.sin(t[:400]), T) is None  # nothing after 0.5 s


# --- eq 2.40 --------------------------------------------------------------------------------
def test_finite_time_bound_hand_formula_and_none_cases():
    alpha, beta, eps, delta = 5.0, 1.0, 1.0, 0.6
    x0 = math.pi / 2
    hand = (math.log(math.pi / 2) - math.log(1.0)) / 5.0 + 1.0 ** 0.4 / (1.0 * 0.4)
    assert finite_time_bound(x0, alpha, beta, eps, delta) == pytest.approx(hand, rel=1e-15)
    assert finite_time_bound(-x0, alpha, beta, eps, delta) == pytest.approx(hand, rel=1e-15)
    assert finite_time_bound(3.0, 2.0, 0.5, 0.2, 0.5) == pytest.approx(
        math.log(15.0) / 2.0 + 0.2 ** 0.5 / 0.25, rel=1e-15)
    assert finite_time_bound(0.9, alpha, beta, eps, delta) is None
    assert finite_time_bound(1.0, alpha, beta, eps, delta) is None
    assert finite_time_bound(2.0, alpha, beta, 0.0, delta) is None
    assert finite_time_bound(math.nan, alpha, beta, eps, delta) is None


def test_finite_time_bound_holds_for_the_sliding_dynamics():
    # integrate ẋ = −G(x) (the motion on s = 0) by RK4 and check the time to reach |x| < 1e-9
    sp = (5.0, 1.0, 1.2, 1.4, 1.0, 0.6)
    for x0 in (1.5, 4.0, -20.0):
        x, t, h = x0, 0.0, 1e-5
        while abs(x) > 1e-9 and t < 10.0:
            k1 = -gft(x, sp)
            k2 = -gft(x + 0.5 * h * k1, sp)
            k3 = -gft(x + 0.5 * h * k2, sp)
            k4 = -gft(x + h * k3, sp)
            x += h * (k1 + 2 * k2 + 2 * k3 + k4) / 6
            t += h
        assert t < finite_time_bound(x0, 5.0, 1.0, 1.0, 0.6)


# --- whole runs -----------------------------------------------------------------------------
def _synthetic_result(t, pos_xy, ref_xy, tau, diverged=False):
    n = t.size
    T = float(t[1] - t[0])
    scen = Scenario(sim=SimSettings(t_final=round(T * (n - 1), 12), control_period=T),
                    controller=CascadeController())
    states = np.zeros((n, 7))
    states[:, 0], states[:, 1] = pos_xy
    rep = np.zeros((n, len(CASCADE_REPORTS)))
    rep[:, 0], rep[:, 1] = ref_xy
    div = Divergence("x", float(t[-1]), math.nan) if diverged else None
    if diverged:
        states[-1, 0] = math.nan
    return SimResult(scenario=scen, t=t, states=states, tau=tau, tau_ext=np.zeros((n, 2)),
                     reports=rep, report_names=CASCADE_REPORTS,
                     report_units=("m",) * len(CASCADE_REPORTS), divergence=div)


def test_compute_metrics_on_synthetic_result_and_divergence():
    T = 0.01
    t = _time(2.0, T)
    d = np.exp(-t)
    res = _synthetic_result(t, (3.0 + 0.6 * d, 4.0 + 0.8 * d), (np.full(t.size, 3.0),
                            np.full(t.size, 4.0)), np.ones((t.size, 2)))
    m = compute_metrics(res)
    assert m["diverged"] is False
    assert m["final_position_error"] == pytest.approx(math.exp(-2.0), rel=1e-12)
    assert m["iae_position"] == pytest.approx(T * np.sum(d[:-1]), rel=1e-12)
    json.dumps(m, allow_nan=False)
    bad = _synthetic_result(t, (3.0 + 0.6 * d, 4.0 + 0.8 * d), (np.full(t.size, 3.0),
                            np.full(t.size, 4.0)), np.ones((t.size, 2)), diverged=True)
    mb = compute_metrics(bad)
    assert mb["diverged"] is True
    assert mb["n_samples"] == t.size - 1
    assert mb["final_position_error"] == pytest.approx(d[-2], rel=1e-12)
    assert mb["iae_position"] == pytest.approx(T * np.sum(d[:-2]), rel=1e-12)
    json.dumps(mb, allow_nan=False)


@pytest.fixture(scope="module")
def cascade_run():
    return simulate(Scenario(controller=CascadeController(), sim=SimSettings(t_final=3.0)))


def _entry(t, inside):
    """Enter-and-stay time by numpy: the sample after the last outside one."""
    out = np.nonzero(~inside)[0]
    if out.size == 0:
        return float(t[0])
    return None if out[-1] == t.size - 1 else float(t[out[-1] + 1])


def _sign_changes(s):
    g = np.sign(s)
    g = g[g != 0]
    return int(np.sum(g[1:] != g[:-1]))


def test_accumulator_equals_numpy_on_a_cascade_run(cascade_run):
    r = cascade_run
    m = compute_metrics(r)
    T = r.scenario.sim.control_period
    t = r.t
    dur = t[-1] - t[0]
    pos = np.hypot(r.signal("x_d") - r.signal("x"), r.signal("y_d") - r.signal("y"))
    dth = r.signal("theta_d") - r.signal("theta")
    head = np.abs(np.arctan2(np.sin(dth), np.cos(dth)))
    assert m["final_position_error"] == pytest.approx(pos[-1], rel=1e-12)
    assert m["final_heading_error"] == pytest.approx(head[-1], rel=1e-6, abs=1e-12)
    assert m["iae_position"] == pytest.approx(T * pos[:-1].sum(), rel=1e-10)
    assert m["ise_position"] == pytest.approx(T * (pos[:-1] ** 2).sum(), rel=1e-10)
    assert m["itae_position"] == pytest.approx(T * (t[:-1] * pos[:-1]).sum(), rel=1e-10)
    assert m["rms_position_error"] == pytest.approx(
        math.sqrt(T * (pos[:-1] ** 2).sum() / dur), rel=1e-10)
    assert m["time_position_within"] == pytest.approx(_entry(t, pos <= 0.01), abs=1e-12)
    assert m["time_heading_within"] == pytest.approx(_entry(t, head <= 0.01), abs=1e-12)
    for w, col in (("r", 0), ("l", 1)):
        tau = r.tau[:, col]
        wd = r.signal(f"phi_{w}_dot")
        s = r.signal(f"s_{w}")
        assert m[f"peak_tau_{w}"] == np.abs(tau).max()
        assert m[f"peak_tau_{w}_after_first"] == np.abs(tau[1:]).max()
        assert m[f"rms_tau_{w}"] == pytest.approx(math.sqrt(T * (tau[:-1] ** 2).sum() / dur),
                                                  rel=1e-10)
        assert m[f"energy_{w}"] == pytest.approx(T * np.abs(tau[:-1] * wd[:-1]).sum(),
                                                 rel=1e-10)
        assert m[f"chattering_{w}"] == pytest.approx(np.abs(np.diff(tau)).sum() / dur,
                                                     rel=1e-10)
        assert m[f"chattering_{w}_after_first"] == pytest.approx(
            np.abs(np.diff(tau[1:])).sum() / (dur - T), rel=1e-10)
        assert m[f"switching_rate_{w}"] == pytest.approx(_sign_changes(s) / dur, rel=1e-12)
        assert m[f"reaching_time_{w}"] == _entry(t, np.abs(s) < 0.1)
    assert m["energy"] == pytest.approx(m["energy_r"] + m["energy_l"], rel=1e-14)
    assert m["guard_count"] == int(r.signal("guard_count")[-1])
    assert isinstance(m["guard_count"], int)
    assert m["diverged"] is False
    json.dumps(m, allow_nan=False)


def test_finite_time_entries_of_a_cascade_run(cascade_run):
    r = cascade_run
    m = compute_metrics(r)
    ft = m["finite_time"]
    rot = r.scenario.controller.outer.rotational
    th0 = r.signal("theta_e")[0]
    assert ft["outer_rot"]["x0"] == pytest.approx(th0)
    assert ft["outer_rot"]["bound"] == pytest.approx(
        math.log(abs(th0) / rot.epsilon) / rot.alpha
        + rot.epsilon ** (1 - rot.delta) / (rot.beta * (1 - rot.delta)), rel=1e-14)
    assert ft["outer_rot"]["measured"] == _entry(r.t, np.abs(r.signal("theta_e")) < 0.01)
    # z(0) = x_e − y_e = 2 − 1 = 1 = ε: the bound is not defined
    assert ft["outer_trans"]["x0"] == pytest.approx(1.0)
    assert ft["outer_trans"]["bound"] is None
    for w in ("r", "l"):
        entry = ft[f"inner_{w}"]
        t_reach = m[f"reaching_time_{w}"]
        assert entry["t_reach"] == t_reach
        k = int(round(t_reach / r.scenario.sim.control_period))
        assert entry["x0"] == r.signal(f"e_{w}")[k]
        eps = r.scenario.controller.inner.surface.epsilon
        assert (entry["bound"] is None) == (abs(entry["x0"]) <= eps)


def test_open_loop_metrics_have_no_tracking_fields():
    tau = 0.78
    r = simulate(Scenario(controller=OpenLoopController(torque_right=tau, torque_left=tau),
                          sim=SimSettings(t_final=2.0)))
    m = compute_metrics(r)
    for name in TRACKING_METRICS + SLIDING_METRICS + ("finite_time",):
        assert name not in m
    assert m["peak_tau_r"] == tau and m["rms_tau_l"] == pytest.approx(tau, rel=1e-12)
    assert m["chattering_r"] == 0.0
    # work done = τ Δφ (power τ φ̇ ≥ 0 here) to the rectangle rule's O(T)
    dphi = r.signal("phi_r")[-1] - r.signal("phi_r")[0]
    assert m["energy_r"] == pytest.approx(tau * dphi, rel=2e-3)
    # ... which is the kinetic energy ½ (m + 2 I_w/r²) v² shared by the two wheels
    p = r.scenario.robot
    ke = 0.5 * (p.m + 2 * p.I_w / p.r ** 2) * r.v[-1] ** 2
    assert m["energy"] == pytest.approx(ke, rel=2e-3)
    assert m["spectral_share_r"] is None
    json.dumps(m, allow_nan=False)


def test_metric_thresholds_are_applied():
    r = simulate(Scenario(controller=CascadeController(), sim=SimSettings(t_final=1.0),
                          initial=InitialState(x=2.0, y=1.0, theta=math.pi / 2)))
    loose = compute_metrics(r, pos_tol=10.0, head_tol=10.0, s_band=1e6)
    assert loose["time_position_within"] == 0.0
    assert loose["time_heading_within"] == 0.0
    assert loose["reaching_time_r"] == 0.0
    tight = compute_metrics(r, pos_tol=1e-300, head_tol=1e-300, s_band=1e-300)
    assert tight["time_position_within"] is None and tight["reaching_time_l"] is None
