"""References: analytic derivatives against finite differences, flat-output consistency,
figure-eight speed bound, waypoint spline interpolation and continuity, feasibility errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError

from ddmr.config.schema import (CircleReference, FigureEightReference, LineReference,
                                   Scenario, SimSettings, WaypointsReference)
from ddmr.kernel.references import (CIRCLE, FIGURE_EIGHT, LINE, REFERENCE_KINDS, SPLINE,
                               check_feasible, evaluate_reference, position_derivatives,
                               spline_vector)

REFERENCES = {
    "circle-ccw": CircleReference(),
    "circle-cw": CircleReference(omega=-2.0, radius=0.5, phase=0.3),
    "line": LineReference(x0=1.0, y0=-2.0, heading=2.5, speed=0.7),
    "figure-eight": FigureEightReference(center_x=1.0, center_y=1.0, amplitude=1.5, omega=0.8),
    "figure-eight-reversed": FigureEightReference(omega=-0.5),
    "waypoints": WaypointsReference(),
    "waypoints-timed": WaypointsReference(points=[(0, 0), (1, 1), (2, 0), (3, 1), (4, 0)],
                                          times=[0, 2, 3.5, 5, 7]),
}


def _derivs(ref, t):
    kind, rp = REFERENCE_KINDS[ref.type], ref.as_vector()
    out = np.empty((len(t), 8))
    for i, ti in enumerate(t):
        out[i] = position_derivatives(kind, rp, ti)
    return out


@pytest.mark.parametrize("name", list(REFERENCES))
def test_position_derivatives_match_finite_differences(name):
    ref = REFERENCES[name]
    t = np.linspace(0.05, 9.95, 397)
    h = 1e-5
    d0, dp, dm = _derivs(ref, t), _derivs(ref, t + h), _derivs(ref, t - h)
    for base in (0, 4):  # x chain, y chain
        for k in range(3):
            fd = (dp[:, base + k] - dm[:, base + k]) / (2 * h)
            scale = max(1.0, np.max(np.abs(d0[:, base + k + 1])))
            np.testing.assert_allclose(fd, d0[:, base + k + 1], atol=2e-6 * scale * 10,
                                       err_msg=f"{name}: d/dt of derivative {k} ({base})")


@pytest.mark.parametrize("name", list(REFERENCES))
def test_reference_state_is_consistent(name):
    ref = REFERENCES[name]
    kind, rp = REFERENCE_KINDS[ref.type], ref.as_vector()
    t = np.linspace(0.0, 10.0, 20001)
    dt = t[1] - t[0]
    sig = evaluate_reference(kind, rp, t)
    theta = np.unwrap(sig["theta_d"])
    for name_int, name_der in (("theta", "omega_d"), ("v_d", "v_d_dot"),
                               ("omega_d", "omega_d_dot")):
        x = theta if name_int == "theta" else sig[name_int]
        fd = np.gradient(x, dt)[2:-2]
        ref_der = sig[name_der][2:-2]
        scale = max(1.0, np.max(np.abs(ref_der)))
        np.testing.assert_allclose(fd, ref_der, atol=1e-4 * scale)
    # ẋ_d = v_d cos θ_d, ẏ_d = v_d sin θ_d
    d = _derivs(ref, t[::100])
    np.testing.assert_allclose(d[:, 1], sig["v_d"][::100] * np.cos(sig["theta_d"][::100]),
                               atol=1e-12)
    np.testing.assert_allclose(d[:, 5], sig["v_d"][::100] * np.sin(sig["theta_d"][::100]),
                               atol=1e-12)


def test_clockwise_circle_has_negative_constant_turn_rate():
    ref = CircleReference(omega=-1.0)
    sig = evaluate_reference(CIRCLE, ref.as_vector(), np.linspace(0, 10, 101))
    np.testing.assert_allclose(sig["omega_d"], -1.0, rtol=1e-12)
    np.testing.assert_allclose(sig["v_d"], 1.0, rtol=1e-12)
    assert sig["theta_d"][0] == pytest.approx(-math.pi / 2)  # at (2, 1) heading south


def test_line_values():
    sig = evaluate_reference(LINE, LineReference(x0=1, y0=2, heading=0.5, speed=0.8).as_vector(),
                             np.array([0.0, 2.5]))
    assert sig["x_d"][1] == pytest.approx(1 + 2.0 * math.cos(0.5))
    assert sig["y_d"][1] == pytest.approx(2 + 2.0 * math.sin(0.5))
    np.testing.assert_allclose(sig["theta_d"], 0.5)
    np.testing.assert_allclose(sig["v_d"], 0.8)
    np.testing.assert_array_equal(sig["omega_d"], 0.0)


def test_figure_eight_speed_is_bounded_away_from_zero():
    amp, om = 2.0, 0.5
    rp = FigureEightReference(amplitude=amp, omega=om).as_vector()
    t = np.linspace(0, 4 * math.pi / om, 200001)
    sig = evaluate_reference(FIGURE_EIGHT, rp, t)
    assert sig["v_d"].min() == pytest.approx(math.sqrt(7 / 16) * amp * om, rel=1e-6)
    assert sig["v_d"].max() == pytest.approx(math.sqrt(2) * amp * om, rel=1e-9)
    # lemniscate of Gerono: y = x sqrt(1 - x²/A²) up to sign, about the centre
    x, y = sig["x_d"], sig["y_d"]
    np.testing.assert_allclose(y**2, x**2 * (1 - x**2 / amp**2), atol=1e-12)
    # both signs of ω_d occur (it is an eight, not a loop)
    assert sig["omega_d"].min() < -0.1 and sig["omega_d"].max() > 0.1


def test_waypoint_spline_interpolates_and_is_C3():
    pts = [(0, 0), (1, 1), (2, 0), (3, 1), (4, 0)]
    times = [0, 2, 3.5, 5, 7]
    rp = spline_vector(pts, times, speed=0.5, degree=5)
    for (x, y), ti in zip(pts, times):
        buf = position_derivatives(SPLINE, rp, float(ti))
        assert buf[0] == pytest.approx(x, abs=1e-12) and buf[4] == pytest.approx(y, abs=1e-12)
    buf = position_derivatives(SPLINE, rp, 0.0)
    assert (buf[1], buf[5]) == pytest.approx((0.5 / math.sqrt(2), 0.5 / math.sqrt(2)))
    assert (buf[2], buf[6]) == pytest.approx((0.0, 0.0), abs=1e-12)
    for ti in times[1:-1]:
        left = position_derivatives(SPLINE, rp, ti - 1e-9)
        right = position_derivatives(SPLINE, rp, ti + 1e-9)
        np.testing.assert_allclose(left, right, atol=1e-6)


def test_waypoint_time_law_from_speed():
    rp = spline_vector([(0, 0), (3, 4), (3, 10)], speed=2.0)
    n = int(rp[0])
    np.testing.assert_allclose(rp[2:3 + n], [0.0, 2.5, 5.5])


@pytest.mark.parametrize("bad", [
    dict(points=[(0, 0)]),
    dict(points=[(0, 0), (0, 0), (1, 1)]),
    dict(points=[(0, 0), (1, 0), (2, 0)], times=[0, 1, 1]),
    dict(points=[(0, 0), (1, 0), (2, 0)], times=[0, 1]),
])
def test_waypoints_reject_bad_input(bad):
    with pytest.raises(ValidationError):
        WaypointsReference(**bad)


def test_infeasible_reference_names_reference_and_time():
    # forward to x = 2 then back to x = 0 along the x axis: the path must stop to turn back
    ref = WaypointsReference(points=[(0, 0), (2, 0), (0, 0.0)], times=[0, 4, 8])
    with pytest.raises(ValidationError) as info:
        Scenario(name="reverse", reference=ref, sim=SimSettings(t_final=8.0))
    msg = str(info.value)
    assert "reference 'waypoints' in scenario 'reverse' is infeasible" in msg
    assert "v_d = 0.001 m/s at t = 3.99" in msg
    with pytest.raises(ValueError, match=r"reference 'slow line' is infeasible.*t = 0 s"):
        check_feasible(LINE, LineReference(speed=1e-4).as_vector(), 1.0, name="slow line")


def test_waypoints_must_last_the_run():
    ref = WaypointsReference(points=[(0, 0), (1, 1), (2, 0)], times=[0, 2, 4])
    Scenario(reference=ref, sim=SimSettings(t_final=4.0))
    with pytest.raises(ValidationError, match="ends at t = 4 s, before t_final = 5 s"):
        Scenario(reference=ref, sim=SimSettings(t_final=5.0))


def test_feasible_references_pass_the_check():
    for ref in REFERENCES.values():
        check_feasible(REFERENCE_KINDS[ref.type], ref.as_vector(), 10.0)
    Scenario(reference=FigureEightReference(), sim=SimSettings(t_final=30.0))


def test_reference_table_defaults_load_from_dicts():
    s = Scenario(reference={"type": "figure-eight", "amplitude": 1.0})
    assert isinstance(s.reference, FigureEightReference)
    s = Scenario(reference={"radius": 2.0})  # no type: the circle, as before
    assert isinstance(s.reference, CircleReference) and s.reference.radius == 2.0
    with pytest.raises(ValidationError):
        Scenario(reference={"type": "spiral"})
    with pytest.raises(ValidationError):
        Scenario(reference={"type": "line", "speed": 1.0, "radius": 2.0})
