"""PD position control: the reference policy of the one-DoF joint (Paper VI)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np


class JointPD:
    """``u = scale * (kp (target - x) + kd (0 - v))`` on the joint env's measurements.

    Reads the ``position``, ``velocity`` and ``target`` blocks through the env's
    ``obs_layout`` and commands a force in ``action_mode="torque"`` (in the env's action
    units: normalized or physical). ``scale``
    multiplies both gains, as in Paper VI's "PD gains x3" experiment.
    """

    def __init__(self, env: gym.Env, kp: float = 400.0, kd: float = 20.0, scale: float = 1.0):
        layout = env.unwrapped.obs_layout
        if env.unwrapped.action_mode != "torque":
            raise ValueError("JointPD commands forces: make the env with action_mode='torque'")
        self._pos = layout["position"].start
        self._vel = layout["velocity"].start
        self._target = layout["target"].start
        self._scaling = env.unwrapped.action_scaling
        self.kp, self.kd = kp * scale, kd * scale
        self._action = np.zeros(1)

    def reset(self) -> None:
        """Nothing to forget between episodes."""

    def act(self, obs: np.ndarray) -> np.ndarray:
        self._action[0] = self.kp * (obs[self._target] - obs[self._pos]) - self.kd * obs[self._vel]
        return self._scaling.to_env(self._action)
