"""Table 5.4 disturbances: the held Gaussian external torque and the matched uncertainty.

Statistics use fixed seeds, so the tests are deterministic; the bounds are ~5 standard errors
(generous, but a wrong variance, mean or hold would fail them by far).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from ddmr.sim.disturbances import as_seed_sequence, external_torque_samples, matched_vector
from ddmr.config.schema import Disturbance, ExternalTorque, MatchedUncertainty
from ddmr.config.schema import OpenLoopController, Scenario, SimSettings, TorqueStep
from ddmr.sim import simulate

N = 100_000  # samples per wheel for the statistical tests


def _samples(variance=10.0, mean=0.0, hold=0.1, seed=0):
    t_final = hold * (N - 2)  # external_torque_samples covers [0, t_final] with n = t/hold + 2
    out = external_torque_samples(variance, mean, hold, t_final, seed)
    assert out.shape == (2, N)
    return out


@pytest.mark.parametrize("variance, mean", [(10.0, 0.0), (2.5, 0.7)])
def test_samples_are_gaussian_with_asked_moments(variance, mean):
    x = _samples(variance, mean)
    se_mean = math.sqrt(variance / N)
    se_var = variance * math.sqrt(2.0 / (N - 1))
    for wheel in x:
        assert abs(wheel.mean() - mean) < 5 * se_mean
        assert abs(wheel.var(ddof=1) - variance) < 5 * se_var
        # shape: Kolmogorov-Smirnov against N(mean, variance), and normal higher moments
        assert stats.kstest(wheel, "norm", args=(mean, math.sqrt(variance))).pvalue > 1e-3
        assert abs(stats.skew(wheel)) < 5 * math.sqrt(6.0 / N)
        assert abs(stats.kurtosis(wheel)) < 5 * math.sqrt(24.0 / N)


def test_wheels_are_independent_streams():
    right, left = _samples()
    assert abs(np.corrcoef(right, left)[0, 1]) < 5 / math.sqrt(N)
    # and each stream is white: no lag-1 correlation between successive hold intervals
    for w in (right, left):
        assert abs(np.corrcoef(w[:-1], w[1:])[0, 1]) < 5 / math.sqrt(N)
    assert not np.array_equal(right, left)  # the thesis's "seed 0 on both" would make them equal


def test_reproducible_from_seed_sequence_spawn():
    n, var, mean = 52, 10.0, 0.3
    got = external_torque_samples(var, mean, 0.1, 5.0, 0)
    streams = np.random.SeedSequence(0).spawn(2)
    expected = np.stack([mean + math.sqrt(var) * np.random.default_rng(s).standard_normal(n)
                         for s in streams])
    np.testing.assert_array_equal(got, expected)
    # an int seed and its SeedSequence give the same draws; a spawned child gives others
    np.testing.assert_array_equal(got, external_torque_samples(var, mean, 0.1, 5.0,
                                                              np.random.SeedSequence(0)))
    assert as_seed_sequence(3).entropy == 3
    child = np.random.SeedSequence(0).spawn(1)[0]
    assert not np.array_equal(got, external_torque_samples(var, mean, 0.1, 5.0, child))
    assert not np.array_equal(got, external_torque_samples(var, mean, 0.1, 5.0, 1))
    # off means off
    assert external_torque_samples(0.0, 0.0, 0.1, 5.0, 0).shape == (2, 0)


def _open_loop(disturbance, t_final=10.0, steps=(), seed=0):
    return Scenario(seed=seed, sim=SimSettings(t_final=t_final, control_period=1e-3),
                    controller=OpenLoopController(steps=list(steps)), disturbance=disturbance)


@pytest.mark.parametrize("hold", [0.1, 0.05])
def test_kernel_trace_held_and_switched_on(hold):
    ext = ExternalTorque(variance=10.0, hold_time=hold, t_on_right=3.0, t_on_left=5.0)
    sc = _open_loop(Disturbance(external=ext))
    r = simulate(sc)
    T = sc.sim.control_period
    samples = external_torque_samples(10.0, 0.0, hold, sc.sim.t_final, 0)
    k = np.arange(len(r.t))
    per_hold = round(hold / T)
    idx = k // per_hold  # integer arithmetic: sample index of each control instant
    for wheel, t_on in ((0, 3.0), (1, 5.0)):
        on = k >= round(t_on / T)
        trace = r.tau_ext[:, wheel]
        assert np.all(trace[~on] == 0.0)
        np.testing.assert_array_equal(trace[on], samples[wheel, idx[on]])
        # piecewise constant: changes only at multiples of the hold time
        changes = np.flatnonzero(np.diff(trace) != 0.0) + 1
        assert np.all(changes % per_hold == 0)
        assert len(changes) == pytest.approx((sc.sim.t_final - t_on) / hold, abs=1)


def test_external_torque_enters_the_plant_as_a_torque():
    """Zero control torque + the external torque ≡ an open-loop schedule of the same torques."""
    ext = ExternalTorque(variance=10.0, hold_time=0.1, t_on_right=0.0, t_on_left=0.0)
    t_final = 2.0
    disturbed = simulate(_open_loop(Disturbance(external=ext), t_final))
    samples = external_torque_samples(10.0, 0.0, 0.1, t_final, 0)
    # step times exactly as the kernel forms its sample times, t_k = k T (0.1 j would round
    # above 0.3 and switch one sample late)
    steps = [TorqueStep(t=(100 * j) * 1e-3, torque_right=samples[0, j],
                        torque_left=samples[1, j]) for j in range(1, 21)]
    scheduled = simulate(Scenario(sim=SimSettings(t_final=t_final),
                                  controller=OpenLoopController(
                                      torque_right=samples[0, 0], torque_left=samples[1, 0],
                                      steps=steps)))
    np.testing.assert_allclose(scheduled.tau, disturbed.tau_ext, rtol=0, atol=0)
    np.testing.assert_allclose(disturbed.states, scheduled.states, rtol=1e-12, atol=1e-12)


def test_matched_uncertainty_is_an_acceleration():
    """ρ(t) = A sin(f t) on both wheels, no torque, from rest: θ̇ stays 0 (no Coriolis), so
    φ̇(t) = A(1 − cos f t)/f and φ(t) = A(t − sin(f t)/f)/f exactly; RK4 with h = 0.25 ms."""
    amp, freq = 1.0, 20.0
    r = simulate(_open_loop(Disturbance(matched=MatchedUncertainty(amplitude=amp,
                                                                   frequency=freq)), 3.0))
    t = r.t
    for col in (5, 6):
        np.testing.assert_allclose(r.states[:, col], amp * (1 - np.cos(freq * t)) / freq,
                                   rtol=0, atol=1e-10)
    for col in (3, 4):
        np.testing.assert_allclose(r.states[:, col], amp * (t - np.sin(freq * t) / freq) / freq,
                                   rtol=0, atol=1e-10)
    np.testing.assert_array_equal(r.states[:, 2], 0.0)
    np.testing.assert_array_equal(matched_vector(amp, freq), [amp, freq, amp, freq])
    assert np.all(r.tau_ext == 0.0)
