"""The batched kernel: exact mode equals separate runs bit for bit; fast mode within its stated
tolerance; the controller's nominal model is independent of the plant."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ddmr.errors import ScenarioError
from ddmr.analysis.metrics import METRIC_NAMES, compute_metrics
from ddmr.config import load_scenario
from ddmr.sim import simulate
from ddmr.config.variations import scenario_for
from ddmr.sim.batch import simulate_batch

# short runs with both disturbances switched on early, so every term acts within 1.5 s
DISTURBED = ["sim.t_final=1.5", "disturbance.external.t_on_right=0.4",
             "disturbance.external.t_on_left=0.9"]


def _metric_vector(result) -> np.ndarray:
    m = compute_metrics(result)
    return np.array([np.nan if m.get(n) is None else m[n] for n in METRIC_NAMES])


@pytest.fixture(scope="module")
def nominal_fixed():
    # the controller's model is pinned to the thesis robot, so varying robot.* changes only the
    # plant
    return load_scenario("thesis-disturbed", DISTURBED + ["controller.model.m_c=6.0"])


@pytest.fixture(scope="module")
def variations():
    rng = np.random.default_rng(42)
    out = []
    for i in range(6):
        out.append({"initial.x": float(rng.uniform(-0.5, 0.5)),
                    "initial.y": float(rng.uniform(-0.5, 0.5)),
                    "initial.theta": float(rng.uniform(-1.0, 1.0)),
                    "robot.m_c": float(rng.uniform(5.0, 7.5)),
                    "seed": np.random.SeedSequence(11, spawn_key=(i,))})
    return out


def _single(scenario, variation):
    overrides = {k: v for k, v in variation.items() if k != "seed"}
    seed = variation.get("seed")
    if isinstance(seed, np.random.SeedSequence):  # a fresh, unspawned copy of the same stream
        seed = np.random.SeedSequence(seed.entropy, spawn_key=seed.spawn_key)
    return simulate(scenario_for(scenario, overrides), seed=seed)


@pytest.mark.parametrize("workers", [1, 2])
def test_exact_batch_equals_single_runs_bit_for_bit(nominal_fixed, variations, workers):
    batch = simulate_batch(nominal_fixed, variations, traces=1, workers=workers)
    assert batch.metrics.shape == (len(variations), len(METRIC_NAMES))
    for i, variation in enumerate(variations):
        single = _single(nominal_fixed, variation)
        n = len(single.t)
        assert batch.rows[i] == n and batch.bad_signal[i] == -1
        np.testing.assert_array_equal(batch.traces["states"][i, :n], single.states)
        np.testing.assert_array_equal(batch.traces["tau"][i, :n], single.tau)
        np.testing.assert_array_equal(batch.traces["tau_ext"][i, :n], single.tau_ext)
        np.testing.assert_array_equal(batch.traces["reports"][i, :n], single.reports)
        # same accumulator on the same samples: equal to the last bit (NaN where None)
        np.testing.assert_array_equal(batch.metrics[i], _metric_vector(single))
        assert batch.seed_spawn_keys[i] == (i,)
    # the varied plant mass and seeds really changed the runs
    assert len({float(x) for x in batch.metric("iae_position")}) == len(variations)
    assert np.all(batch.traces["tau_ext"][:, -1, :] != 0.0)


def test_metrics_only_equals_traced_and_decimation_picks_rows(nominal_fixed, variations):
    traced = simulate_batch(nominal_fixed, variations[:3], traces=1, workers=2)
    plain = simulate_batch(nominal_fixed, variations[:3], workers=2)
    decimated = simulate_batch(nominal_fixed, variations[:3], traces=50, workers=2)
    np.testing.assert_array_equal(plain.metrics, traced.metrics)
    assert plain.traces is None
    np.testing.assert_array_equal(decimated.traces["states"], traced.traces["states"][:, ::50])
    np.testing.assert_allclose(decimated.t, np.arange(decimated.traces["states"].shape[1])
                               * 50 * 1e-3, rtol=0, atol=1e-15)


def test_seed_sequence_reused_gives_same_batch(nominal_fixed, variations):
    # SeedSequence.spawn counts children; the batch must not consume the caller's object
    first = simulate_batch(nominal_fixed, variations[:2], workers=1)
    second = simulate_batch(nominal_fixed, variations[:2], workers=1)
    np.testing.assert_array_equal(first.metrics, second.metrics)


def test_integer_seed_and_plain_count(nominal_fixed):
    batch = simulate_batch(nominal_fixed, [{"seed": 3}, {}], workers=1)
    np.testing.assert_array_equal(batch.metrics[0], _metric_vector(simulate(nominal_fixed,
                                                                              seed=3)))
    np.testing.assert_array_equal(batch.metrics[1], _metric_vector(simulate(nominal_fixed)))
    assert len(simulate_batch(nominal_fixed, 2, workers=1)) == 2


def test_open_loop_batch_equals_single_run():
    sc = load_scenario("open-loop-ccw", ["sim.t_final=2.0"])
    batch = simulate_batch(sc, [{"controller.torque_right": 0.5}, {}], traces=1, workers=2)
    for i, tau in enumerate((0.5, 0.78)):
        single = simulate(scenario_for(sc, {"controller.torque_right": tau}))
        np.testing.assert_array_equal(batch.traces["states"][i], single.states)
        np.testing.assert_array_equal(batch.metrics[i], _metric_vector(single))
    # open loop has no reference: the tracking metrics are undefined (NaN)
    assert math.isnan(batch.metric("final_position_error")[0])
    assert batch.metric("duration")[0] == 2.0


def test_diverged_run_is_flagged_like_simulate():
    sc = load_scenario("thesis-circle", ["sim.t_final=0.5"])
    bad = {"initial.phi_r_dot": 2e10}  # above the 1e10 state limit from the first sample
    batch = simulate_batch(sc, [bad, {}], workers=2)
    single = simulate(scenario_for(sc, bad))
    assert single.diverged
    assert batch.diverged.tolist() == [True, False]
    # index 7 in the check's order (τ_ext_r, τ_ext_l, x, y, θ, φ_r, φ_l, φ̇_r, …): φ̇_r
    assert batch.rows[0] == len(single.t) and batch.bad_signal[0] == 7
    assert single.divergence.signal == "phi_r_dot"
    np.testing.assert_array_equal(batch.metrics[0], _metric_vector(single))  # all NaN
    assert np.all(np.isnan(batch.metrics[0]))


def test_fast_mode_equals_exact_mode(nominal_fixed, variations):
    """The disturbed thesis runs take the lanes in fast mode, with the same numbers
    (tests/test_fast_mode.py covers more cases); with traces too."""
    many = variations * 2  # 12 runs: enough to fill a lane group (fewer take the per-run loop)
    exact = simulate_batch(nominal_fixed, many, workers=2)
    fast = simulate_batch(nominal_fixed, many, mode="fast", workers=2)
    assert fast.mode == "fast" and fast.lane_runs == 12 and exact.lane_runs == 0
    np.testing.assert_array_equal(fast.metrics, exact.metrics)
    fast_traced = simulate_batch(nominal_fixed, many, mode="fast", traces=7, workers=1)
    exact_traced = simulate_batch(nominal_fixed, many, traces=7, workers=1)
    assert fast_traced.lane_runs == 12
    for name in ("states", "tau", "tau_ext", "reports"):
        np.testing.assert_array_equal(fast_traced.traces[name], exact_traced.traces[name])
    np.testing.assert_array_equal(fast_traced.metrics, exact_traced.metrics)


def test_nominal_model_none_equals_plant_and_mismatch_hurts():
    base = ["sim.t_final=4.0"]
    matched_implicit = load_scenario("thesis-disturbed", base)
    matched = load_scenario("thesis-disturbed", base + ["controller.model.m_c=6.0"])
    heavy = load_scenario("thesis-disturbed", base + ["controller.model.m_c=7.2"])  # +20 %
    assert matched_implicit.controller.model is None and heavy.robot.m_c == 6.0
    out = simulate_batch(matched_implicit, [{}, {"controller.model.m_c": 6.0},
                                            {"controller.model.m_c": 7.2}], workers=2,
                         keep_scenarios=True)
    np.testing.assert_array_equal(out.metrics[0], out.metrics[1])
    np.testing.assert_array_equal(out.metrics[2], _metric_vector(simulate(heavy)))
    np.testing.assert_array_equal(out.metrics[1], _metric_vector(simulate(matched)))
    iae = out.metric("iae_position")
    final = out.metric("final_position_error")
    # the controller that believes the body 20 % heavier tracks measurably worse
    assert iae[2] > 1.01 * iae[1]
    assert final[2] > 1.05 * final[1]
    # while the plant is the same: the same robot parameters in both
    assert out.scenarios[2].robot == out.scenarios[1].robot
    assert out.scenarios[2].controller_model.m_c == pytest.approx(7.2)


def test_bad_variation_names_the_key(nominal_fixed):
    with pytest.raises(ScenarioError, match="robot.m_cc"):
        simulate_batch(nominal_fixed, [{"robot.m_cc": 1.0}])
    with pytest.raises(ScenarioError, match="robot.m_c"):
        simulate_batch(nominal_fixed, [{"robot.m_c": -1.0}])
    with pytest.raises(ScenarioError, match="mode"):
        simulate_batch(nominal_fixed, [{}], mode="quick")
    with pytest.raises(ScenarioError, match="seed"):
        simulate_batch(nominal_fixed, [{"seed": -3}])


def test_sectionwise_validation_equals_whole_validation(nominal_fixed):
    from ddmr.config import scenario_to_dict
    from ddmr.config.schema import Scenario

    overrides = {"initial.x": 0.25, "robot.m_c": 6.6, "controller.model.I_c": 2.5,
                 "disturbance.matched.amplitude": 2.0, "controller.inner.k1": 3.0}
    fast = scenario_for(nominal_fixed, overrides)
    data = scenario_to_dict(nominal_fixed)
    data["initial"]["x"] = 0.25
    data["robot"]["m_c"] = 6.6
    data["controller"]["model"]["I_c"] = 2.5
    data["disturbance"]["matched"]["amplitude"] = 2.0
    data["controller"]["inner"]["k1"] = 3.0
    assert fast == Scenario.model_validate(data)
    # fields read by the scenario-level validator take the whole-scenario path
    assert scenario_for(nominal_fixed, {"sim.t_final": 1.0}).sim.t_final == 1.0
