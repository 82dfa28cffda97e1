"""Verdicts that state their assumptions: the finite-time-or-exponential rule, the sensitivity of
the verdicts to the guard floor and the band, the analytic φ̈_d option, and figures whose titles
and labels lie inside the canvas."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ddmr.analysis.report import Claim, Provenance, claims_to_json, render_report
from ddmr.config import load_scenario
from ddmr.config.registry import outer_law
from ddmr.errors import UserError
from ddmr.kernel import mvec
from ddmr.sim import simulate
from ddmr.sim.inputs import build_inputs
from ddmr.studies import reproduce as R
from ddmr.studies.reproduce.convergence import classify_decay, tail
from ddmr.studies.reproduce.figures import build_figures
from ddmr.studies.reproduce.sensitivity import guard_variant

PROV = Provenance("0", "x", "now", "test", 0.0, "3", "linux")


# --- the decay rule ---------------------------------------------------------------------------

def test_exact_finite_time_signal_is_classified_finite_time():
    t = np.arange(0.0, 2.0, 1e-3)
    d = classify_decay(t, 0.3 * (2.0005 - t) ** 2.5)
    assert d.model == "finite-time"
    assert d.power == pytest.approx(2.5, rel=1e-6) and d.t_zero == pytest.approx(2.0005, rel=1e-6)
    assert d.rms_finite < 1e-8 < 0.5 < d.rms_exponential


def test_exact_exponential_is_classified_exponential():
    t = np.arange(0.0, 5.0, 1e-3)
    d = classify_decay(t, 2.0 * np.exp(-1.0 * t))
    assert d.model == "exponential"
    assert d.rate == pytest.approx(1.0, rel=1e-9) and d.rms_exponential < 1e-9 < d.rms_finite


def test_noisy_finite_time_signal_and_short_tails():
    rng = np.random.default_rng(0)
    t = np.arange(0.0, 1.0, 1e-3)
    noisy = (1.01 - t) ** 1.5 * (1.0 + 0.05 * rng.standard_normal(t.size))
    assert classify_decay(t, noisy).model == "finite-time"
    assert classify_decay(t[:5], np.exp(-t[:5])).model == "undecided"  # too few samples
    assert classify_decay(t, np.exp(-0.1 * t)).model == "undecided"  # under a decade of decay


def test_tail_stops_at_the_floor():
    t = np.arange(10) * 0.1
    e = np.array([1.0, 0.5, 0.2, 0.1, 0.05, 0.01, 0.02, 0.005, 0.001, 0.001])
    assert np.nonzero(tail(t, e, 0.2, 0.01))[0].tolist() == [2, 3, 4]


def test_posture_error_tail_is_exponential_and_surfaces_finite_time():
    runs = R.run_experiments(("circle_origin", "circle_2_1_30", "circle_omega2", "circle_1_0_60",
                              "circle_1_1"))
    posture = R.claim_posture_finite_time(runs)
    assert posture.verdict == "refuted"
    assert posture.measured["circle_origin:finite_time"] == 0.0  # exponential at rate ω_d
    assert posture.measured["circle_origin:rate"] == pytest.approx(1.0, rel=0.01)
    surfaces = R.claim_finite_time(runs)
    assert surfaces.measured["tails_exponential"] == 0
    assert surfaces.measured["tails_finite_time"] >= 8
    assert surfaces.measured["circle_origin:inner_r:finite_time"] == 1.0
    assert surfaces.verdict == "confirmed"
    assert "decay rule" in surfaces.assumptions and "guard floor" in surfaces.assumptions


# --- assumptions and sensitivity --------------------------------------------------------------

def test_fig_5_13_verdict_flips_at_a_guard_floor_of_1e_3():
    runs = R.run_experiments(("circle_2_1_30",))
    base = R.claim_torque_5_13(runs)
    assert base.verdict == "refuted" and base.assumptions["guard floor"] == "0.0001 rad"
    coarse = R.claim_torque_5_13(R.run_experiments(("circle_2_1_30",), guard_floor=1e-3))
    assert coarse.verdict == "confirmed"
    assert coarse.assumptions["guard floor"] == "0.001 rad"
    assert abs(coarse.measured["first_period_torque_Nm"] - 150.0) <= 0.25 * 150.0


def test_band_changes_the_reach_path_without_simulating_again():
    runs = R.run_experiments(("circle_origin", "circle_2_1_30"))
    wide = runs.remeasured(0.2)
    assert wide.results is not runs.results and wide["circle_origin"] is runs["circle_origin"]
    narrow, broad = R.claim_two_metres(runs), R.claim_two_metres(wide)
    assert narrow.assumptions["position band"] == "0.01 m"
    assert broad.assumptions["position band"] == "0.2 m"
    assert narrow.measured["path_to_band_origin_m"] > 4.0
    assert 2.0 < broad.measured["path_to_band_origin_m"] < 2.8
    assert 2.2 < broad.measured["path_to_circle_origin_m"] < 2.5


def test_guard_variant_reruns_closed_loop_and_reuses_open_loop():
    runs = R.run_experiments(("forward",))
    runs.results["cw"] = runs["forward"]  # placeholders: only the reuse is checked here
    runs.metrics["cw"] = runs.metrics["forward"]
    assert guard_variant(runs, runs.guard_floor) is runs


def test_depends_on_and_the_report_mark_flipped_verdicts():
    flip = Claim("a", "5.13", "c", "t", "m", "refuted", "rule", "why", {"x": 1.0},
                 {"guard floor": "0.0001 rad"},
                 {"guard floor [rad]": {"0.0001": "refuted", "0.001": "confirmed"}})
    steady = Claim("b", "5.2", "c", "t", "m", "confirmed", "rule", "why", {"x": 1.0},
                   {"tolerance": "1e-09"}, {"guard floor [rad]": {"0.0001": "confirmed",
                                                                   "0.001": "confirmed"}})
    assert flip.depends_on == ("guard floor [rad]",) and steady.depends_on == ()
    html = render_report([], [flip, steady], provenance=PROV)
    assert "depends on the choice: guard floor [rad]" in html
    assert "1 of 2 verdicts depend on the choice: a." in html
    assert "same verdict at every value tried" in html
    data = claims_to_json([flip, steady], PROV)
    assert data["depends_on_the_choice"] == ["a"]
    assert data["claims"][0]["assumptions"] == {"guard floor": "0.0001 rad"}


# --- analytic φ̈_d ----------------------------------------------------------------------------

def _outer_inputs():
    law = outer_law("thesis-gftsm")
    inputs = build_inputs(load_scenario("thesis-circle"))
    return law, tuple(float(g) for g in inputs.outer_gains)


def _command(law, g, state, v_d, omega_d, v, omega):
    x_e, y_e, theta_e = state
    x = (x_e, y_e, theta_e, math.cos(theta_e), math.sin(theta_e), v_d, omega_d, v, omega)
    v_c, omega_c, _, _ = law.step(mvec.PACKED, g, (), x, (), (0.0, 1e-3))
    return x, v_c, omega_c


@pytest.mark.parametrize("state", [(0.3, -0.2, 0.4), (-0.05, 0.02, -0.2), (1.5, 0.7, 1.2)])
def test_outer_rates_equal_the_derivative_along_eq_4_4(state):
    """v̇_c, ω̇_c of ``rates`` against a central difference of eq 4.18 along the exact error
    dynamics (eq 4.4) at fixed v, ω and a circle's constant v_d, ω_d."""
    law, g = _outer_inputs()
    v_d, omega_d, v, omega = 1.0, 1.0, 0.8, 1.3

    def moved(h):
        x_e, y_e, th = state
        # eq 4.4 integrated by RK4 over h (exact to O(h⁵))
        def f(s):
            return (s[1] * omega - v + v_d * math.cos(s[2]), -s[0] * omega + v_d * math.sin(s[2]),
                    omega_d - omega)
        s0 = (x_e, y_e, th)
        k1 = f(s0)
        k2 = f(tuple(a + h / 2 * b for a, b in zip(s0, k1)))
        k3 = f(tuple(a + h / 2 * b for a, b in zip(s0, k2)))
        k4 = f(tuple(a + h * b for a, b in zip(s0, k3)))
        return tuple(a + h / 6 * (b + 2 * c + 2 * d + e)
                     for a, b, c, d, e in zip(s0, k1, k2, k3, k4))

    h = 1e-6
    x, _, _ = _command(law, g, state, v_d, omega_d, v, omega)
    _, vp, wp = _command(law, g, moved(h), v_d, omega_d, v, omega)
    _, vm, wm = _command(law, g, moved(-h), v_d, omega_d, v, omega)
    v_dot, w_dot = law.rates(mvec.PACKED, g, (), x, (0.0, 0.0), (), (0.0, 1e-3, 1e-4))
    assert v_dot == pytest.approx((vp - vm) / (2 * h), rel=1e-6, abs=1e-6)
    assert w_dot == pytest.approx((wp - wm) / (2 * h), rel=1e-6, abs=1e-6)


def test_analytic_option_tracks_as_well_and_matches_the_difference_of_its_command():
    filtered = simulate(load_scenario("thesis-circle"))
    analytic = simulate(load_scenario("thesis-circle",
                                      ["controller.desired_acceleration=analytic"]))
    assert filtered.scenario.controller.desired_acceleration == "filtered"  # the default
    pos_f = np.hypot(filtered.signal("x_e"), filtered.signal("y_e"))[-1]
    pos_a = np.hypot(analytic.signal("x_e"), analytic.signal("y_e"))[-1]
    assert pos_a < 2e-5 and pos_a == pytest.approx(pos_f, rel=0.1)
    t = analytic.t
    late = t > 1.0
    assert np.abs(analytic.tau[late]).max() < 2.0 * np.abs(filtered.tau[late]).max()
    # in the reaching transient (before θ_e's kink at 0.30 s, where φ̇_d changes by thousands of
    # rad/s²) the analytic φ̈_d equals the centred difference of φ̇_d; the filtered one lags
    smooth = (t > 0.01) & (t < 0.28)
    for result, most in ((analytic, 1e-3), (filtered, None)):
        acc = result.signal("phi_r_d_ddot")
        diff = np.gradient(result.signal("phi_r_d_dot"), t)
        share = np.median(np.abs(acc - diff)[smooth]) / np.median(np.abs(diff)[smooth])
        assert share < most if most else share > 1e-2


def test_analytic_option_refused_for_an_outer_law_without_rates():
    with pytest.raises(UserError, match=r"controller\.desired_acceleration: 'analytic' needs"):
        load_scenario("thesis-circle", ["controller.outer.law=kanayama",
                                        "controller.desired_acceleration=analytic"])
    with pytest.raises(UserError, match="desired_acceleration"):
        load_scenario("thesis-circle", ["controller.desired_acceleration=exact"])


# --- figures inside the canvas ----------------------------------------------------------------

def test_every_reproduce_figure_keeps_titles_and_labels_inside_the_canvas():
    runs = R.run_experiments(tuple(R.RUNS), baselines=False)
    seen = 0
    for entry, fig in build_figures(runs):
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        box = fig.bbox
        texts = [fig._suptitle] + [t for ax in fig.axes for t in
                                   (ax.title, ax.xaxis.label, ax.yaxis.label) if t.get_text()]
        assert fig._suptitle is not None and fig._suptitle.get_text()
        for text in texts:
            ext = text.get_window_extent(renderer)
            assert (ext.x0 >= box.x0 - 0.5 and ext.x1 <= box.x1 + 0.5 and ext.y0 >= box.y0 - 0.5
                    and ext.y1 <= box.y1 + 0.5), (entry.file, text.get_text(), ext, box)
        seen += 1
        fig.clf()
    assert seen == len(R.FIGURES) + len(R.COMPARISONS)


def test_fig_5_18_and_5_19_show_the_errors_their_verdicts_measure():
    runs = R.run_experiments(("disturbed", "undisturbed"))
    specs = {s.file: s for s in R.FIGURES}
    for name, label in (("fig5_18.png", "|v_c − v| [m/s]"), ("fig5_19.png", "|e_r| [rad]")):
        fig = specs[name].render(runs)
        labels = [ax.get_ylabel() for ax in fig.axes]
        assert label in labels, labels
        logs = [ax for ax in fig.axes if ax.get_yscale() == "log"]
        assert len(logs) == 2 and all(len(ax.get_lines()) == 4 for ax in logs)  # 2 runs, 2 marks


def test_a_diverged_run_is_marked_in_its_figure():
    from ddmr.studies.reproduce.figure_plots import mark_diverged
    ok = simulate(load_scenario("thesis-circle", ["sim.t_final=0.2"]))
    bad = simulate(load_scenario("thesis-circle", ["reference.omega=-2", "sim.t_final=8"]))
    assert bad.diverged and not ok.diverged
    fig = R.FIGURES[0].render  # any figure will do: mark a fresh one
    from matplotlib.figure import Figure
    fig = Figure()
    fig.subplots()
    assert not mark_diverged(fig, [ok], ["fine"])
    assert mark_diverged(fig, [ok, bad], ["fine", "clockwise"])
    assert fig._supxlabel.get_text().startswith("DIVERGED (clockwise): simulation diverged")
