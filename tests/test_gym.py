"""The Gymnasium environments (docs/gym.md): same plant and seeds as ``ddmr.simulate``, the
Gymnasium checks, and next-step autoreset of the vector environment."""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import ddmr  # noqa: E402
import ddmr.gym as dgym  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402
from gymnasium.vector import AutoresetMode  # noqa: E402

SHORT = ["sim.t_final=0.05"]  # 50 control periods


def _rollout(env, actions):
    X, tau = [env.state()], []
    for a in actions:
        _, _, terminated, truncated, info = env.step(a)
        X.append(env.state())
        tau.append(info["tau"])
    return np.array(X), np.array(tau), terminated, truncated


@pytest.mark.parametrize("name", ["thesis-disturbed", "open-loop-ccw"])
def test_residual_zero_action_is_simulate_bit_for_bit(name):
    env = dgym.TrackingResidualEnv(name, overrides=["sim.t_final=2.0"])
    env.reset()
    result = ddmr.simulate(env.scenario)
    n = env.bank.n_steps
    X, tau, terminated, truncated = _rollout(env, np.zeros((n, 2)))
    assert (terminated, truncated) == (False, True)
    assert np.array_equal(X, result.states)  # every state, the final one included
    assert np.array_equal(tau, result.tau[:-1])  # the torques applied in every period


def test_seeded_reset_is_simulate_with_that_seed():
    env = dgym.TrackingResidualEnv("thesis-disturbed", overrides=["sim.t_final=6.0"])
    env.reset(seed=7)
    result = ddmr.simulate(env.scenario, seed=7, record=None)
    X, _, _, _ = _rollout(env, np.zeros((env.bank.n_steps, 2)))
    assert np.array_equal(X[-1], result.final)
    assert not np.array_equal(X[-1], ddmr.simulate(env.scenario, record=None).final)


def test_tracking_action_is_the_applied_torque():
    env = dgym.TrackingEnv("thesis-circle", overrides=SHORT, torque_bound=2.0)
    obs, info = env.reset()
    assert info["seed"] == env.scenario.seed
    np.testing.assert_allclose(obs[:3], [2.0, 1.0, np.pi / 2])  # reference (2, 1) from the origin
    _, reward, _, _, info = env.step(np.array([0.5, -3.0]))
    assert np.array_equal(info["tau"], [1.0, -2.0])  # a·b, the action clipped to [−1, 1]
    assert reward < 0.0
    assert info["t"] == pytest.approx(env.scenario.sim.control_period)


def test_torque_bound_defaults():
    assert dgym.TrackingEnv(overrides=SHORT).torque_scale == dgym.DEFAULT_TORQUE_BOUND
    env = dgym.TrackingEnv(overrides=SHORT + ["controller.torque_limit=3.5"])
    assert env.torque_scale == 3.5


@pytest.mark.parametrize("env_id", dgym.ENV_IDS)
def test_check_env_passes_with_warnings_as_errors(env_id):
    env = gymnasium.make(env_id, overrides=SHORT)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)


def test_episode_truncates_after_the_scenario_duration():
    env = gymnasium.make("ddmr/Tracking-v0", overrides=SHORT)
    env.reset(seed=1)
    flags = [env.step(np.zeros(2))[3] for _ in range(50)]
    assert flags == [False] * 49 + [True]


def test_vector_env_autoresets_on_the_next_step():
    assert dgym.TrackingVectorEnv.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    venv = gymnasium.make_vec("ddmr/TrackingResidual-v0", num_envs=3,
                              vectorization_mode="vector_entry_point", overrides=SHORT)
    obs0, _ = venv.reset(seed=3)
    zero = np.zeros((3, 2))
    for _ in range(49):
        _, _, terminated, truncated, _ = venv.step(zero)
        assert not truncated.any() and not terminated.any()
    _, reward, _, truncated, _ = venv.step(zero)
    assert truncated.all()
    obs, reward, terminated, truncated, _ = venv.step(np.ones((3, 2)))  # the reset step
    assert np.array_equal(obs, obs0)
    assert not reward.any() and not terminated.any() and not truncated.any()
    obs, _, _, _, _ = venv.step(zero)  # a normal step again
    assert not np.array_equal(obs, obs0)


def test_vector_robots_match_single_envs_with_their_seeds():
    """Robot i of a 16-robot bank (fast mode's lanes) = a single env reset with seed 5 + i,
    across an autoreset."""
    overrides = ["sim.t_final=0.02"]
    venv = dgym.TrackingResidualVectorEnv(16, "thesis-disturbed", overrides=overrides)
    assert venv.bank.lanes > 1 or not ddmr.sim.batch.fast_mode_available()[0]
    single = dgym.TrackingResidualEnv("thesis-disturbed", overrides=overrides)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (45, 16, 2))
    obs_v, _ = venv.reset(seed=5)
    got = [obs_v[[0, 9]]]
    for a in actions:
        got.append(venv.step(a)[0][[0, 9]])
    for col, robot in enumerate((0, 9)):
        obs, _ = single.reset(seed=5 + robot)
        want = [obs]
        for a in actions:
            obs, _, terminated, truncated, _ = single.step(a[robot])
            want.append(obs)
            if terminated or truncated:  # next-step autoreset, by hand
                want.append(single.reset()[0])
                break
        want = np.array(want)
        assert np.array_equal(np.array(got)[:len(want), col], want)


def test_import_ddmr_does_not_import_gymnasium():
    code = "import sys, ddmr; ddmr.simulate; print('gymnasium' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"


def test_bad_num_envs_is_a_user_error():
    with pytest.raises(ddmr.UserError, match="num_envs"):
        dgym.TrackingVectorEnv(0, overrides=SHORT)


def test_the_docs_example_runs(capsys):
    from pathlib import Path

    text = (Path(__file__).parents[1] / "docs" / "gym.md").read_text(encoding="utf-8")
    code = text.split("```python\n", 1)[1].split("```", 1)[0]
    exec(compile(code, "docs/gym.md", "exec"), {})
    assert capsys.readouterr().out.startswith("return -")
