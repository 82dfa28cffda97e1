"""N robots of a scenario in one Gymnasium vector environment, one compiled call per step.

Autoreset follows Gymnasium 1.x's default, ``AutoresetMode.NEXT_STEP``: a robot that ended
(terminated or truncated) at step t restarts at step t + 1 instead of stepping; that step
returns its first observation of the new episode, reward 0, and neither flag, and ignores its
action. Robot i's first episode has seed ``seed + i`` (``reset(seed=seed)``; the scenario's seed
on a first reset without one), so robot 0 runs as ``ddmr run --seed seed``; its later episodes
draw their seeds from a generator seeded with its first.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ddmr.config.numbers import SEED_END
from ddmr.config.schema import Scenario
from ddmr.errors import UserError
from ddmr.gym.bank import RewardWeights, RobotBank
from ddmr.gym.envs import DEFAULT_SCENARIO, bank_options, make_spaces

__all__ = ["TrackingVectorEnv", "TrackingResidualVectorEnv"]


class TrackingVectorEnv(VectorEnv):
    """``num_envs`` robots of ``TrackingEnv`` (same keywords), stepped together; ``parallel``
    spreads the lane groups over numba's threads (off by default: one period of a few hundred
    robots is too short a call to pay for waking the threads; docs/gym.md)."""

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}
    residual = False

    def __init__(self, num_envs: int = 1, scenario: str | Path | Scenario = DEFAULT_SCENARIO, *,
                 overrides: str | Iterable[str] = (), torque_bound: float | None = None,
                 weights: RewardWeights | None = None, max_position_error: float = math.inf,
                 parallel: bool = False, render_mode: str | None = None) -> None:
        if not isinstance(num_envs, int) or num_envs < 1:
            raise UserError(f"num_envs: expected a positive integer, got {num_envs!r}")
        self.scenario, options = bank_options(scenario, overrides, torque_bound, weights,
                                              max_position_error)
        self.num_envs = num_envs
        self.bank = RobotBank(self.scenario, num_envs, residual=self.residual,
                              parallel=parallel, **options)
        self.single_action_space, self.single_observation_space = make_spaces()
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.render_mode = render_mode
        self._autoreset = np.zeros(num_envs, dtype=np.bool_)
        self._generators: list[np.random.Generator] = []
        self._seeded = False

    def _episode_seeds(self, seed: int | list[int] | None) -> list[int]:
        if seed is None and not self._seeded:
            seed = self.scenario.seed
        if seed is None:
            return [int(g.integers(SEED_END)) for g in self._generators]
        if isinstance(seed, int):
            return [seed + i for i in range(self.num_envs)]
        if len(seed) != self.num_envs:
            raise UserError(f"seed: expected {self.num_envs} seeds, got {len(seed)}")
        return [int(s) for s in seed]

    def reset(self, *, seed: int | list[int] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Restart the robots (those of ``options["reset_mask"]`` only, when given)."""
        seeds = self._episode_seeds(seed)
        super().reset(seed=seeds[0] if seed is not None or not self._seeded else None)
        self._seeded = True
        mask = np.ones(self.num_envs, dtype=np.bool_)
        if options and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"], dtype=np.bool_)
        if len(self._generators) != self.num_envs:
            self._generators = [np.random.default_rng(s) for s in seeds]
        for i in np.flatnonzero(mask):
            self._generators[i] = np.random.default_rng(seeds[i])
            self.bank.draw(int(i), seeds[i])
        obs = self.bank.step(None, mask)[0]
        self._autoreset[mask] = False
        return obs[:self.num_envs].copy(), {"seed": np.array(seeds)}

    def step(self, actions) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        for i in np.flatnonzero(self._autoreset):  # the robots restarting at this step
            self.bank.draw(int(i), int(self._generators[i].integers(SEED_END)))
        obs, reward, terminated, truncated, _ = self.bank.step(actions, self._autoreset)
        n = self.num_envs
        self._autoreset = terminated[:n] | truncated[:n]
        return (obs[:n].copy(), reward[:n].copy(), terminated[:n].copy(), truncated[:n].copy(),
                {})

    def state(self, robot: int) -> np.ndarray:
        """The plant state of ``robot`` [m, m, rad, rad, rad, rad/s, rad/s]."""
        return self.bank.state(robot)


class TrackingResidualVectorEnv(TrackingVectorEnv):
    """Robots of ``TrackingResidualEnv``: the scenario's controller plus the action."""

    residual = True
