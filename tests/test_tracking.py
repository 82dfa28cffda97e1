"""Closed-loop behaviour of the thesis controller (eq 4.18 outer + GFTSMC-QR inner) on the
Table 5.2 circle: a grid of starts and speeds, the Table 5.4 disturbances, the clockwise
limitation, determinism, and the guard-floor / derivative-filter settings.

Run with ``-s`` to see the measured numbers (they are quoted in docs/controller.md).
Reference values: the closed-loop decay rate ω_d on the outer sliding manifold (derived below),
the undisturbed run as the baseline for the disturbed ones, and plain thresholds from the brief.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ddmr.config.schema import CascadeController, CircleReference, Disturbance
from ddmr.config.schema import ExternalTorque, InitialState, MatchedUncertainty, Scenario
from ddmr.sim import simulate

STARTS = [(0.0, 0.0, 0.0), (1.0, 1.0, 0.0), (2.0, 1.0, math.pi / 6), (1.0, 0.0, math.pi / 3)]
SPEEDS = [1.0, 2.0]

MATCHED = MatchedUncertainty(amplitude=1.0, frequency=20.0)  # [rad/s², rad/s] Table 5.4
EXTERNAL = ExternalTorque(variance=10.0, mean=0.0, hold_time=0.1, t_on_right=3.0, t_on_left=5.0)
THESIS_DISTURBED = Disturbance(matched=MATCHED, external=EXTERNAL)


def scenario(start=(0.0, 0.0, 0.0), omega=1.0, disturbance=Disturbance(), seed=0, **ctrl):
    return Scenario(seed=seed, initial=InitialState(x=start[0], y=start[1], theta=start[2]),
                    controller=CascadeController(**ctrl), reference=CircleReference(omega=omega),
                    disturbance=disturbance)


def position_error(r):
    return np.hypot(r.signal("x_e"), r.signal("y_e"))


def heading_error(r):
    return np.abs(r.signal("theta_e"))


def after_transient(r, p):
    """Samples from when the position error first enters 1 cm."""
    inside = np.flatnonzero(p < 0.01)
    assert inside.size, "never within 1 cm"
    return slice(int(inside[0]), None)


@pytest.fixture(scope="module")
def undisturbed():
    return simulate(scenario())


@pytest.mark.parametrize("omega", SPEEDS)
@pytest.mark.parametrize("start", STARTS, ids=["origin", "1-1-0", "2-1-pi6", "1-0-pi3"])
def test_grid_converges(start, omega):
    r = simulate(scenario(start, omega))
    assert not r.diverged
    p, h = position_error(r), heading_error(r)
    tau = np.abs(r.tau).max(axis=1)
    print(f"\nstart {start}, Ω = {omega:g}: at 10 s position error {p[-1]:.3e} m, heading error "
          f"{h[-1]:.3e} rad; τ(0) {tau[0]:.1f} N m, peak after first period {tau[1:].max():.1f}"
          f" N m, peak t>1 s {tau[r.t > 1].max():.2f} N m; guard acts "
          f"{r.signal('guard_count')[-1]:.0f}/{2 * len(r.t)}")
    assert p[-1] < 1e-3
    assert h[-1] < 1e-3


@pytest.mark.parametrize("start", STARTS, ids=["origin", "1-1-0", "2-1-pi6", "1-0-pi3"])
def test_position_error_decays_at_rate_omega_d(start):
    """On the outer sliding manifold (z = x_e − y_e = 0, θ_e = 0, ω = ω_d) eq 4.4 gives
    ẏ_e = −x_e ω_d = −ω_d y_e: the error decays like e^{−ω_d t}. Measured over 4-9 s at Ω = 1
    (at Ω = 2 it reaches the ~1e-8 m chattering floor before 9 s)."""
    r = simulate(scenario(start, 1.0))
    p = position_error(r)
    i4, i9 = np.searchsorted(r.t, [4.0, 9.0])
    rate = math.log(p[i4] / p[i9]) / (r.t[i9] - r.t[i4])
    assert rate == pytest.approx(1.0, rel=0.02)


def test_thesis_disturbed_stays_bounded(undisturbed):
    r = simulate(scenario(disturbance=THESIS_DISTURBED, seed=0))
    assert not r.diverged
    p, p0 = position_error(r), position_error(undisturbed)
    window = after_transient(r, p)
    on = r.t >= EXTERNAL.t_on_right
    print(f"\nthesis-disturbed (seed 0): max position error after entering 1 cm "
          f"{p[window].max():.4f} m (at {r.t[window][np.argmax(p[window])]:.3f} s), at 10 s "
          f"{p[-1]:.3e} m / heading {heading_error(r)[-1]:.3e} rad; undisturbed at 10 s "
          f"{p0[-1]:.3e} m; peak |τ| after 3 s {np.abs(r.tau[on]).max():.2f} N m")
    assert p[window].max() < 0.05
    # measurably larger than without disturbance, once the external torque acts
    assert p[-1] > 100 * p0[-1]
    assert p[on].max() > 1.5 * p0[on].max()
    # the kernel really applied the torque: it is zero before the switch-on times, not after
    assert np.all(r.tau_ext[r.t < EXTERNAL.t_on_right, 0] == 0.0)
    assert np.all(r.tau_ext[r.t < EXTERNAL.t_on_left, 1] == 0.0)
    assert np.all(r.tau_ext[r.t >= EXTERNAL.t_on_left] != 0.0)


def test_matched_uncertainty_alone_barely_matters(undisturbed):
    """The thesis's claim: insensitive to matched uncertainty (|ρ| = 1 < ρ_max + σ = 10.5, so the
    reaching law dominates it and sliding is kept)."""
    r = simulate(scenario(disturbance=Disturbance(matched=MATCHED)))
    p, p0 = position_error(r), position_error(undisturbed)
    ratio = p[-1] / p0[-1]
    w = after_transient(r, p)
    print(f"\nmatched only: position error at 10 s {p[-1]:.4e} m vs undisturbed {p0[-1]:.4e} m "
          f"(ratio {ratio:.4f}); heading {heading_error(r)[-1]:.2e} vs "
          f"{heading_error(undisturbed)[-1]:.2e} rad")
    assert 0.9 < ratio < 1.1
    assert p[w].max() == pytest.approx(p0[w].max(), rel=0.05)
    assert np.abs(p - p0).max() < 1e-3
    assert p[-1] != p0[-1]  # it is applied, and it does act


@pytest.mark.parametrize("omega", [-1.0, -2.0])
@pytest.mark.parametrize("start", STARTS, ids=["origin", "1-1-0", "2-1-pi6", "1-0-pi3"])
def test_clockwise_circle_diverges(start, omega):
    """DO NOT "FIX" THIS BY EDITING THE THESIS LAW. Eq 4.18 is derived with θ_e ≈ 0, ω ≈ ω_d:
    on z = x_e − y_e = 0 eq 4.4 gives ẏ_e = −ω_d y_e, stable only for ω_d > 0. On a clockwise
    circle (ω_d < 0) the error grows like e^{|ω_d| t} from every start: that is what the thesis
    law does. A law that works for any ω_d is a different controller."""
    r = simulate(scenario(start, omega))
    p = position_error(r)
    i2, i4 = np.searchsorted(r.t, [2.0, 4.0])
    rate = math.log(p[i4] / p[i2]) / (r.t[i4] - r.t[i2])
    status = (f"diverged ({r.divergence.signal} at {r.divergence.time:.3f} s)" if r.diverged
              else f"position error at 10 s {p[-1]:.3e} m")
    print(f"\nclockwise Ω = {omega:g} from {start}: {status}; growth rate {rate:.4f} 1/s")
    assert r.diverged or p[-1] > 0.1
    assert rate == pytest.approx(abs(omega), rel=0.01)


def _equal(a, b):
    return all(np.array_equal(x, y, equal_nan=True) for x, y in
               ((a.states, b.states), (a.tau, b.tau), (a.tau_ext, b.tau_ext),
                (a.reports, b.reports), (a.t, b.t)))


def test_same_seed_bit_identical_other_seed_different():
    sc = scenario(disturbance=THESIS_DISTURBED, seed=0)
    a, b = simulate(sc), simulate(sc)
    assert _equal(a, b)
    c = simulate(sc, seed=1)
    d = simulate(scenario(disturbance=THESIS_DISTURBED, seed=1))
    assert _equal(c, d)  # overriding the seed = setting it in the scenario
    on = a.t >= EXTERNAL.t_on_left
    assert np.all(a.tau_ext[on] != c.tau_ext[on])
    assert np.array_equal(a.tau_ext[~(a.t >= EXTERNAL.t_on_right)],
                          c.tau_ext[~(c.t >= EXTERNAL.t_on_right)])  # both zero before
    assert np.abs(position_error(a) - position_error(c))[on].max() > 1e-3
    assert np.array_equal(a.states[a.t < EXTERNAL.t_on_right], c.states[c.t < EXTERNAL.t_on_right])


# ---- guard floor and derivative filter (investigation; defaults unchanged) --------------------

def _summary(r):
    tau = np.abs(r.tau).max(axis=1)
    if r.divergence is not None:  # stopped early: a torque beyond the kernel's 1e6 N m bound
        return dict(diverged=r.divergence, tau0=tau[0], tau_first_100ms=tau[1:101].max(initial=0),
                    final=math.nan, heading=math.nan, tau_after_1s=math.nan,
                    guards=r.signal("guard_count")[-1], n=2 * len(r.t))
    return dict(diverged=None, final=position_error(r)[-1], heading=heading_error(r)[-1],
                tau0=tau[0], tau_first_100ms=tau[1:101].max(), tau_after_1s=tau[r.t > 1].max(),
                guards=r.signal("guard_count")[-1], n=2 * len(r.t))


@pytest.mark.parametrize("start", [STARTS[0], STARTS[3]], ids=["origin", "1-0-pi3"])
def test_guard_floor_effect(start):
    """A too-small floor (1e-12 rad) puts δ floor^{δ−1} ≈ 1.6e7 1/s into G′ at e = 0: torque
    spikes ~1e6 N m. Floors 1e-6 … 1e-3 behave; the final error hardly depends on them."""
    out = {}
    for floor in (1e-12, 1e-6, 1e-4, 1e-3):
        out[floor] = s = _summary(simulate(scenario(start, guard_floor=floor)))
        print(f"\n{start} floor {floor:g}: τ(0) {s['tau0']:.4g} N m, peak 1-100 ms "
              f"{s['tau_first_100ms']:.4g} N m, peak t>1 s {s['tau_after_1s']:.3g} N m, final "
              f"error {s['final']:.3e} m / {s['heading']:.2e} rad, guard acts "
              f"{s['guards']:.0f}/{s['n']}")
    tiny = out[1e-12]
    if tiny["diverged"] is not None:  # the spike passed the 1e6 N m bound: stopped at once
        assert tiny["diverged"].signal in ("tau_r", "tau_l") and tiny["diverged"].time < 0.1
        assert abs(tiny["diverged"].value) > 1e6
    else:
        assert tiny["tau0"] > 5e5 and tiny["tau_first_100ms"] > 5e4
    for floor in (1e-6, 1e-4, 1e-3):
        assert out[floor]["diverged"] is None
        assert out[floor]["tau0"] < 5e3 and out[floor]["tau_first_100ms"] < 1e3
        assert out[floor]["final"] < 1e-4
        assert out[floor]["tau_after_1s"] < 2.0
    # larger floors act more often: in steady sliding |e| mostly sits below 1e-4 rad
    assert out[1e-6]["guards"] < out[1e-4]["guards"]
    assert out[1e-4]["guards"] > 0.8 * out[1e-4]["n"]
    if tiny["diverged"] is None:
        assert tiny["guards"] < out[1e-6]["guards"]
        assert tiny["guards"] == 2  # only the two wheels at t = 0, where e = 0 exactly


def test_derivative_filter_effect():
    """φ̈_d from a plain backward difference (0) or filtered with 2 ms / 5 ms: all track; the
    filter mainly trims the late torque ripple."""
    out = {}
    for tf in (0.0, 0.002, 0.005):
        out[tf] = s = _summary(simulate(scenario(derivative_filter=tf)))
        print(f"\nfilter {tf * 1e3:g} ms: final error {s['final']:.3e} m / {s['heading']:.2e} "
              f"rad, τ(0) {s['tau0']:.4g} N m, peak 1-100 ms {s['tau_first_100ms']:.4g} N m, "
              f"peak t>1 s {s['tau_after_1s']:.3g} N m")
    for s in out.values():
        assert s["final"] < 1e-4 and s["heading"] < 1e-5
    # the first sample has no derivative history: τ(0) does not depend on the filter
    assert out[0.0]["tau0"] == out[0.002]["tau0"] == out[0.005]["tau0"]
    assert out[0.005]["tau_after_1s"] < out[0.0]["tau_after_1s"]


def test_first_period_torque_far_above_thesis_value(undisturbed):
    """The wheel-speed command jumps from 0 to ~361 rad/s at t = 0: the first-period torque is
    ~1 kN m, not the thesis's "about 150 N m"; it falls below 150 N m within ~40 ms and below
    2 N m after 1 s. Saturation is an option (``torque_limit``) and 150 N m still tracks."""
    r = undisturbed
    tau = np.abs(r.tau).max(axis=1)
    last_above = r.t[np.flatnonzero(tau > 150.0).max()]
    print(f"\nτ(0) {tau[0]:.1f} N m; peak after the first period {tau[1:].max():.1f} N m; last "
          f"sample above 150 N m at {last_above:.3f} s; peak after 1 s {tau[r.t > 1].max():.3f}"
          f" N m")
    assert tau[0] > 500.0
    assert last_above < 0.1
    sat = simulate(scenario(torque_limit=150.0))
    assert np.abs(sat.tau).max() == 150.0
    assert position_error(sat)[-1] < 1e-3
    print(f"with torque_limit 150 N m: final error {position_error(sat)[-1]:.3e} m")
