"""The ballbot Rezero for ``MPCPolicy``: Balance, GoTo and Joystick (thesis Paper I).

Model: the generated two-body model (``nocgym.controllers.models.ballbot``), state
``[px, py, roll, pitch, yaw, vx, vy, roll_rate, pitch_rate, yaw_rate]``, inputs the
three wheel torques. The state comes from the robot's own estimates in the observation
(attitude, gyro, wheel odometry); the reference is the observed goal moving with the
observed goal velocity (the joystick) over the horizon.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from nocgym.controllers import _nmpc
from nocgym.controllers.models.ballbot import ballbot_parameters, state_from_observation
from nocgym.controllers.mpc.adapter import Plan
from nocgym.controllers.mpc.disturbance import AccelerationObserver, CommandHistory, predict_over
from nocgym.geometry import wrap_angle
from nocgym.sim.layout import ObsLayout
from nocgym.specs import BallbotNominalModel


class BallbotTask:
    """Adapter of the ballbot envs (``torque`` action mode).

    What the MPC knows, from ``nominal_model()`` and the cost file's ``[hardware]``
    table: the nominal masses, inertias and wheel geometry (the two-body model), and the
    wheel torque loop (its time constant ``tau`` and the low end of its delay). With
    ``delay`` the start state is carried over that delay (with ``actuator_lag`` over the
    time constant too: the lag as a dead time) under the torques already sent. With
    ``disturbance`` an ``AccelerationObserver`` estimates a constant generalized
    acceleration from the prediction error of the observed velocities, and the model
    adds it (``BiasedModelBallbot``).
    What it does not know: the true masses, inertias and friction, pushes, the sensors'
    delays, each episode's own torque delay within its range, and the estimator's errors.
    """

    angles = (4,)
    feedback = True

    def __init__(self, layout: ObsLayout, spec: BallbotNominalModel) -> None:
        if spec.action_mode != "torque":
            raise ValueError("the ballbot MPC commands wheel torques: use action_mode='torque'")
        self.cost_name = f"ballbot-{spec.task.replace('_', '-')}"
        self.spec = spec
        self._rigid = _nmpc.BallbotModel(ballbot_parameters(spec))
        self.model = self._rigid
        self.nominal_input = np.zeros(3)
        self.input_limits = (np.full(3, -spec.torque_limit), np.full(3, spec.torque_limit))
        self.layout = layout
        self.dt = spec.control_dt
        self.configure({})

    def configure(self, config: dict[str, Any]) -> None:
        """Delay compensation and the disturbance estimate of the ``[hardware]`` table."""
        hw, act = config.get("hardware", {}), self.spec.actuator
        delay = float(act.get("delay") or 0.0) if hw.get("delay", False) else 0.0
        if hw.get("actuator_lag", False) and act.get("type") == "first_order":
            delay += float(act.get("tau") or 0.0)
        self.delay = delay
        self._history = CommandHistory(math.ceil(delay / self.dt - 1e-9), self.nominal_input)
        self.observer, self._biased, self.model = None, None, self._rigid
        if hw.get("disturbance", False):
            self.observer = AccelerationObserver(
                5, self.dt, float(hw["disturbance_time"]), float(hw["disturbance_limit"])
            )
            self._biased = self.model = _nmpc.BiasedModelBallbot(self._rigid)

    def reset(self) -> None:
        self._steps = 0
        self._yaw: float | None = None
        self._history.reset(self.nominal_input)
        self._x_last: np.ndarray | None = None
        self._u_last = self.nominal_input
        if self.observer is not None:
            self.observer.reset()
            self._biased.bias = np.zeros(10)

    def skip(self) -> None:
        """A control step without a (valid) measurement: only the clock advances."""
        self._steps += 1
        self._x_last = None

    def state(self, obs: np.ndarray) -> tuple[np.ndarray, float]:
        x = state_from_observation(obs, self.layout, self._yaw)
        t = self._steps * self.dt
        self._steps += 1
        if not np.isfinite(x).all():  # rejected by the policy: keep the estimates
            self._x_last = None
            return x, t
        self._yaw = float(x[4])
        if self.observer is not None:
            a = None  # the model's mean acceleration over the last step, without the bias
            if self._x_last is not None:
                a = 0.5 * (
                    self._rigid.flow(self._x_last, self._u_last)[5:]
                    + self._rigid.flow(x, self._u_last)[5:]
                )
            bias = np.zeros(10)
            bias[5:] = self.observer.update(x[5:], a)
            self._biased.bias = bias
            self._x_last = x.copy()
        if self._history.steps:
            x = predict_over(self.model, x, self._history.sent, self.dt, self.delay)
        return x, t

    def replan(self, obs: np.ndarray) -> bool:
        return False  # the reference follows the goal every solve

    def plan(
        self, obs: np.ndarray, t: float, horizon: int, dt: float, config: dict[str, Any]
    ) -> Plan:
        L = self.layout
        gx, gy, gyaw = obs[L["goal"].slice]
        vx, vy, vyaw = obs[L["goal_velocity"].slice]
        gyaw = wrap_angle(float(gyaw), self._yaw if self._yaw is not None else 0.0)
        times = dt * np.arange(horizon + 1)[:, None]
        x_ref = np.zeros((horizon + 1, 10))
        x_ref[:, 0:1] = gx + vx * times
        x_ref[:, 1:2] = gy + vy * times
        x_ref[:, 4:5] = gyaw + vyaw * times
        x_ref[:, 5], x_ref[:, 6], x_ref[:, 9] = vx, vy, vyaw
        goal = x_ref[-1].copy()
        return Plan(x_ref, self.nominal_input, goal, self.nominal_input, [], False)

    def command(self, u: np.ndarray) -> None:
        self._history.push(u)
        self._u_last = np.array(u, dtype=np.float64)

    def action(self, u: np.ndarray, planned: np.ndarray | None = None) -> np.ndarray:
        return np.asarray(u, dtype=np.float32)
