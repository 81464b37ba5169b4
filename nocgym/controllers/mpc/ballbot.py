"""The ballbot Rezero for ``MPCPolicy``: Balance, GoTo and Joystick (thesis Paper I).

Model: the generated two-body model (``nocgym.controllers.models.ballbot``), state
``[px, py, roll, pitch, yaw, vx, vy, roll_rate, pitch_rate, yaw_rate]``, inputs the
three wheel torques. The state comes from the robot's own estimates in the observation
(attitude, gyro, wheel odometry); the reference is the observed goal moving with the
observed goal velocity (the joystick) over the horizon.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from nocgym.controllers import _nmpc
from nocgym.controllers.models.ballbot import (
    ballbot_parameters,
    state_from_observation,
    wrap_near,
)
from nocgym.controllers.mpc.tasks import Plan


class BallbotTask:
    """Adapter of the ballbot envs (``torque`` action mode)."""

    angles = (4,)

    def __init__(self, env: Any) -> None:
        spec = env.nominal_model()
        if spec.action_mode != "torque":
            raise ValueError("the ballbot MPC commands wheel torques: use action_mode='torque'")
        self.cost_name = f"ballbot-{env.task}"
        self.model = _nmpc.BallbotModel(ballbot_parameters(spec))
        self.nominal_input = np.zeros(3)
        self.input_limits = (np.full(3, -spec.torque_limit), np.full(3, spec.torque_limit))
        self.layout = env.obs_layout
        self.dt = spec.control_dt

    def reset(self) -> None:
        self._steps = 0
        self._yaw: float | None = None

    def state(self, obs: np.ndarray) -> tuple[np.ndarray, float]:
        x = state_from_observation(obs, self.layout, self._yaw)
        self._yaw = float(x[4])
        t = self._steps * self.dt
        self._steps += 1
        return x, t

    def replan(self, obs: np.ndarray) -> bool:
        return False  # the reference follows the goal every solve

    def plan(
        self, obs: np.ndarray, t: float, horizon: int, dt: float, config: dict[str, Any]
    ) -> Plan:
        L = self.layout
        gx, gy, gyaw = obs[L["goal"].slice]
        vx, vy, vyaw = obs[L["goal_velocity"].slice]
        gyaw = wrap_near(float(gyaw), self._yaw if self._yaw is not None else 0.0)
        times = dt * np.arange(horizon + 1)[:, None]
        x_ref = np.zeros((horizon + 1, 10))
        x_ref[:, 0:1] = gx + vx * times
        x_ref[:, 1:2] = gy + vy * times
        x_ref[:, 4:5] = gyaw + vyaw * times
        x_ref[:, 5], x_ref[:, 6], x_ref[:, 9] = vx, vy, vyaw
        goal = x_ref[-1].copy()
        return Plan(x_ref, self.nominal_input, goal, self.nominal_input, [], False)

    def command(self, u: np.ndarray) -> None:
        pass

    def action(self, u: np.ndarray, planned: np.ndarray | None = None) -> np.ndarray:
        return np.asarray(u, dtype=np.float32)
