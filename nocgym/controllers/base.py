"""What a controller is built from: the observation layout, the spec sheet and, where it
drives an env, the env's action scaling.

These are what a control engineer has of a robot (``obs_layout`` and ``nominal_model()``
of an env, ``nocgym.specs``), never the simulator behind them; ``from_env`` takes them
from an env for convenience.
"""

from __future__ import annotations

from typing import Any, Self

import gymnasium as gym
import numpy as np

from nocgym.sim.actions import ActionScaling
from nocgym.sim.layout import ObsLayout


class Controller:
    """A policy with ``reset()`` and ``act(obs) -> action`` for one robot family.

    ``action_scaling`` is the env's (``env.unwrapped.action_scaling``): the controller
    computes physical commands and ``to_env`` maps them to the env's action units;
    without it, actions are physical.
    """

    def __init__(
        self, obs_layout: ObsLayout, spec: Any, action_scaling: ActionScaling | None = None
    ) -> None:
        self.layout, self.spec, self.action_scaling = obs_layout, spec, action_scaling

    @classmethod
    def from_env(cls, env: gym.Env, *args: Any, **options: Any) -> Self:
        """The controller for ``env``: its layout, spec sheet and action scaling."""
        u = env.unwrapped
        return cls(u.obs_layout, u.nominal_model(), u.action_scaling, *args, **options)

    def to_env(self, command: np.ndarray) -> np.ndarray:
        """A physical command in the env's action units."""
        if self.action_scaling is None:
            return np.asarray(command, dtype=np.float64)
        return self.action_scaling.to_env(command)

    def reset(self) -> None:
        """Forgets the episode (nothing, unless the controller keeps state)."""
