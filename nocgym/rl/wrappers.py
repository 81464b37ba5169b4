"""The action wrapper the baselines train with, for nocgym and for rl-zoo3 alike."""

from __future__ import annotations

import gymnasium as gym
import numpy as np


def unit_box(space: gym.Space) -> bool:
    """Whether ``space`` is a ``Box`` with bounds -1 and 1 in every element."""
    return (
        isinstance(space, gym.spaces.Box)
        and bool(np.all(space.low == -1.0))
        and bool(np.all(space.high == 1.0))
    )


class UnitActions(gym.ActionWrapper):
    """Actions in ``[-1, 1]`` for any bounded ``Box`` env.

    nocgym envs act in ``[-1, 1]`` around their nominal operating point by default, and
    then this wrapper passes actions through unchanged. An env whose action space has
    other bounds (``action_units="physical"``, or an env of another package) gets
    ``RescaleAction``'s linear map of ``[-1, 1]`` onto its bounds. rl-zoo3's
    hyperparameter files name it as their ``env_wrapper``.
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        space = env.action_space
        if not isinstance(space, gym.spaces.Box):
            raise ValueError(f"UnitActions needs a Box action space, got {space}")
        if not (np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))):
            raise ValueError("UnitActions needs finite action bounds")
        self.identity = unit_box(space)
        self.low = np.asarray(space.low, dtype=np.float64)
        self.high = np.asarray(space.high, dtype=np.float64)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=space.shape, dtype=np.float32)

    def action(self, action: np.ndarray) -> np.ndarray:
        if self.identity:
            return action
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        u = self.low + (a + 1.0) * 0.5 * (self.high - self.low)
        return u.astype(self.env.action_space.dtype)
