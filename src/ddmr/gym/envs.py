"""``ddmr/Tracking-v0`` and ``ddmr/TrackingResidual-v0``: one robot of a scenario per environment.

The action a ∈ [−1, 1]² (right, left wheel; clipped to the box) is a torque a·b [N m], b the
torque scale (``torque_bound``; default: the controller's torque limit when finite, else
``DEFAULT_TORQUE_BOUND``). In ``Tracking-v0`` it is the applied wheel torque; in
``TrackingResidual-v0`` it is added to the scenario's own controller's torque, and the sum is
clipped to the controller's torque limit, so a zero action runs ``ddmr run`` exactly. The
observation, reward and episode end are those of ``ddmr.kernel.stepper`` (docs/gym.md).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ddmr.config.loader import load_scenario
from ddmr.config.numbers import SEED_END
from ddmr.config.schema import Scenario
from ddmr.gym.bank import N_OBS, RewardWeights, RobotBank, torque_bounds

__all__ = ["TrackingEnv", "TrackingResidualEnv", "OBS_BOUND", "make_spaces"]

OBS_BOUND = 1e10  # the stepper's observation bound (``ddmr.kernel.stepper.OBS_BOUND``)
DEFAULT_SCENARIO = "thesis-circle"


def make_spaces() -> tuple[spaces.Box, spaces.Box]:
    """(action space, observation space) of one robot."""
    return (spaces.Box(-1.0, 1.0, (2,), np.float64),
            spaces.Box(-OBS_BOUND, OBS_BOUND, (N_OBS,), np.float64))


def bank_options(scenario: str | Path | Scenario, overrides: str | Iterable[str],
                 torque_bound: float | None, weights: RewardWeights | None,
                 max_position_error: float) -> tuple[Scenario, dict[str, Any]]:
    """The validated scenario and the ``RobotBank`` keywords the environments share."""
    loaded = load_scenario(scenario, overrides)
    scale, _ = torque_bounds(loaded, torque_bound)
    return loaded, {"torque_scale": scale, "weights": weights or RewardWeights(),
                    "max_position_error": float(max_position_error)}


class TrackingEnv(gym.Env):
    """Track the scenario's reference with wheel torques (``ddmr/Tracking-v0``).

    ``scenario``: a built-in name, a TOML path or a ``Scenario``; ``overrides``: ``--set``
    style ``dotted.key=value`` strings; ``max_position_error`` [m]: terminate beyond it (inf:
    only on divergence). ``reset()`` without a seed first takes the scenario's seed, so the
    first episode has the disturbance of ``ddmr run``; ``reset(seed=s)`` that of ``ddmr run
    --seed s``; later episodes draw their seeds from the environment's generator.
    """

    metadata: dict[str, Any] = {"render_modes": []}
    residual = False

    def __init__(self, scenario: str | Path | Scenario = DEFAULT_SCENARIO, *,
                 overrides: str | Iterable[str] = (), torque_bound: float | None = None,
                 weights: RewardWeights | None = None, max_position_error: float = math.inf,
                 render_mode: str | None = None) -> None:
        self.scenario, options = bank_options(scenario, overrides, torque_bound, weights,
                                              max_position_error)
        self.torque_scale = options["torque_scale"]
        self.bank = RobotBank(self.scenario, 1, residual=self.residual, lanes=1, **options)
        self.action_space, self.observation_space = make_spaces()
        self.render_mode = render_mode
        self._action = np.zeros((1, 2))
        self._reset_on = np.ones(1, dtype=np.bool_)
        self._reset_off = np.zeros(1, dtype=np.bool_)
        self._seeded = False

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        if seed is None and not self._seeded:
            seed = self.scenario.seed
        super().reset(seed=seed)
        self._seeded = True
        episode = int(seed) if seed is not None else int(self.np_random.integers(SEED_END))
        self.bank.draw(0, episode)
        obs = self.bank.step(None, self._reset_on)[0]
        return obs[0].copy(), {"t": 0.0, "seed": episode}

    def step(self, action) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        self._action[0] = action
        obs, reward, terminated, truncated, tau = self.bank.step(self._action, self._reset_off)
        info = {"t": self.bank.time(0), "tau": tau[0].copy()}
        return obs[0].copy(), float(reward[0]), bool(terminated[0]), bool(truncated[0]), info

    def state(self) -> np.ndarray:
        """The plant state (x, y, θ, φ_r, φ_l, φ̇_r, φ̇_l) [m, m, rad, rad, rad, rad/s, rad/s]."""
        return self.bank.state(0)


class TrackingResidualEnv(TrackingEnv):
    """The scenario's controller plus the action (``ddmr/TrackingResidual-v0``)."""

    residual = True
