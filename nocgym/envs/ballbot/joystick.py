"""Joystick: follow a goal an operator moves, the thesis's varying go-to task."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from nocgym.envs.ballbot.goal import GoalTask
from nocgym.geometry import wrap_angle


class Joystick(GoalTask):
    """Follow a goal that an operator ramps and steps, under pushes.

    Thesis Paper I's varying go-to task: an operator moves the goal with a joystick
    (``joystick_schedule``: holds, ramps and steps of 1-3 s, within 1.5 m of the start)
    while the robot is pushed. ``goal_velocity`` is the joystick command. Observation,
    rewards and the other metrics are ``GoalTask``'s.

    ## Episode end and outcome
    Truncated after 30 s (``duration``). Success: no fall and ``tracking_rmse`` (the
    task error) at most ``tracking_tolerance`` (0.4 m), else ``failure="far_from_goal"``.

    ## Arguments (besides ``GoalTask``'s)
    | argument | default | meaning |
    |---|---|---|
    | ``tracking_tolerance`` | 0.4 | success tracking RMSE [m] |
    | ``joystick_speed`` | ``(0.5, 0.6)`` | top goal speed [m/s] and yaw rate [rad/s] |
    """

    name = "joystick"
    duration = 30.0

    def __init__(
        self,
        tracking_tolerance: float = 0.4,
        joystick_speed: tuple[float, float] = (0.5, 0.6),
        **common: Any,
    ) -> None:
        super().__init__(**common)
        self.tracking_tolerance = float(tracking_tolerance)
        self.joystick_speed = (float(joystick_speed[0]), float(joystick_speed[1]))

    def draw(self, rng: np.random.Generator) -> None:
        self._joystick = joystick_schedule(rng, self.duration, *self.joystick_speed)
        self._segment = 0
        self._move_goal(0.0)

    def before_physics(self) -> None:
        # The goal at the time of the next observation, the end of this step.
        env = self.env
        self._move_goal(env.next_time)

    def _move_goal(self, t: float) -> None:
        starts, poses, rates = self._joystick
        while self._segment + 1 < len(starts) and starts[self._segment + 1] <= t:
            self._segment += 1
        k = self._segment
        (x, y, yaw), rate, dt = poses[k], rates[k], t - starts[k]
        self._goal = [x + rate[0] * dt, y + rate[1] * dt, wrap_angle(yaw + rate[2] * dt)]
        self._goal_vel = list(rate)

    def verdict(self, metrics: dict[str, Any]) -> str:
        return "" if metrics["tracking_rmse"] <= self.tracking_tolerance else "far_from_goal"


def joystick_schedule(
    rng: np.random.Generator, duration: float, speed: float, yaw_rate: float
) -> tuple[list[float], list[tuple[float, ...]], list[tuple[float, ...]]]:
    """Segment start times [s], goal poses at those times and goal rates of an operator.

    Each 1-3 s segment holds the goal, ramps it at a random rate or steps it by up to
    0.5 m and 45 deg; ramps turn back toward the start to keep the goal within 1.5 m.
    """
    starts, poses, rates = [0.0], [np.zeros(3)], []
    t, pose = 0.0, np.zeros(3)
    while True:
        length = rng.uniform(1.0, 3.0)
        kind = rng.choice(3)
        rate = np.zeros(3)
        if kind == 1:  # ramp
            angle = rng.uniform(-math.pi, math.pi)
            v = rng.uniform(0.3, 1.0) * speed
            end = pose[:2] + v * length * np.array([math.cos(angle), math.sin(angle)])
            if np.linalg.norm(end) > 1.5:
                angle = math.atan2(-pose[1], -pose[0]) + rng.uniform(-0.5, 0.5)
            rate[:2] = v * np.array([math.cos(angle), math.sin(angle)])
            rate[2] = rng.uniform(-yaw_rate, yaw_rate)
        rates.append(rate)
        t += length
        if t >= duration:
            break
        pose = pose + rate * length
        if kind == 2:  # step
            jump = rng.uniform(-0.5, 0.5, size=2)
            if np.linalg.norm(pose[:2] + jump) > 1.5:
                jump = -jump
            pose[:2] += jump
            pose[2] += rng.uniform(-math.pi / 4, math.pi / 4)
        pose[2] = wrap_angle(pose[2])
        starts.append(t)
        poses.append(pose.copy())
    return starts, [tuple(p.tolist()) for p in poses], [tuple(r.tolist()) for r in rates]
