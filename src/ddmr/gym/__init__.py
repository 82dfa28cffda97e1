"""Gymnasium environments on ddmr's plant (docs/gym.md); importing this module registers them.

* ``ddmr/Tracking-v0`` (``TrackingEnv``): the action is the wheel torques;
* ``ddmr/TrackingResidual-v0`` (``TrackingResidualEnv``): the action is added to the scenario's
  controller's torques (residual learning).

Both have a vector form (``TrackingVectorEnv``, ``TrackingResidualVectorEnv``) that steps N
robots in one compiled call: ``gymnasium.make_vec(id, num_envs=N,
vectorization_mode="vector_entry_point")``. Needs the ``gym`` extra (gymnasium ≥ 1.0);
``import ddmr`` does not import it.
"""

from __future__ import annotations

import gymnasium

from ddmr.gym.bank import DEFAULT_TORQUE_BOUND, RewardWeights
from ddmr.gym.envs import TrackingEnv, TrackingResidualEnv
from ddmr.gym.vector import TrackingResidualVectorEnv, TrackingVectorEnv

__all__ = ["TrackingEnv", "TrackingResidualEnv", "TrackingVectorEnv",
           "TrackingResidualVectorEnv", "RewardWeights", "DEFAULT_TORQUE_BOUND", "ENV_IDS",
           "register"]

ENV_IDS = ("ddmr/Tracking-v0", "ddmr/TrackingResidual-v0")


def register() -> None:
    """Register both environments with Gymnasium (idempotent; done on import)."""
    entries = ((ENV_IDS[0], "TrackingEnv", "TrackingVectorEnv"),
               (ENV_IDS[1], "TrackingResidualEnv", "TrackingResidualVectorEnv"))
    for env_id, single, vector in entries:
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=f"ddmr.gym.envs:{single}",
                               vector_entry_point=f"ddmr.gym.vector:{vector}")


register()
