"""PD position control: the reference policy of the one-DoF joint (Paper VI)."""

from __future__ import annotations

import numpy as np

from nocgym.controllers.base import Controller
from nocgym.sim.actions import ActionScaling
from nocgym.sim.layout import ObsLayout
from nocgym.specs import JointNominalModel


class JointPD(Controller):
    """``u = scale * (kp (target - x) + kd (0 - v))`` on the joint env's measurements.

    Reads the ``position``, ``velocity`` and ``target`` blocks of the layout and commands
    a force in ``action_mode="torque"``. ``scale`` multiplies both gains, as in Paper VI's
    "PD gains x3" experiment. ``JointPD.from_env(env)`` for an env.
    """

    def __init__(
        self,
        obs_layout: ObsLayout,
        spec: JointNominalModel,
        action_scaling: ActionScaling | None = None,
        kp: float = 400.0,
        kd: float = 20.0,
        scale: float = 1.0,
    ) -> None:
        super().__init__(obs_layout, spec, action_scaling)
        if spec.action_mode != "torque":
            raise ValueError("JointPD commands forces: make the env with action_mode='torque'")
        self._pos = obs_layout["position"].start
        self._vel = obs_layout["velocity"].start
        self._target = obs_layout["target"].start
        self.kp, self.kd = kp * scale, kd * scale
        self._action = np.zeros(1)

    def act(self, obs: np.ndarray) -> np.ndarray:
        self._action[0] = self.kp * (obs[self._target] - obs[self._pos]) - self.kd * obs[self._vel]
        return self.to_env(self._action)
