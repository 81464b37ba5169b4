"""GoTo: reach a random pose 0.5-1.5 m away, the thesis's go-to task without pushes."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from nocgym.envs.ballbot.goal import GoalTask


class GoTo(GoalTask):
    """Drive to a random goal pose and stay there.

    The goal is drawn at reset: a distance in ``goal_distance`` (0.5-1.5 m), any
    direction and any yaw. Observation, rewards and the other metrics are
    ``GoalTask``'s; ``Ballbot-GoTo-v0`` runs it without pushes.

    ## Episode end and outcome
    Truncated after 10 s (``duration``). Success: no fall and, at the end, within
    ``goal_radius`` (0.1 m) and ``yaw_tolerance`` (0.15 rad) of the goal. Else
    ``failure="far_from_goal"`` if the robot was there at some step, ``"timeout"`` if it
    never got there. The task error is ``tracking_rmse`` [m].

    ## Arguments (besides ``GoalTask``'s)
    | argument | default | meaning |
    |---|---|---|
    | ``yaw_tolerance`` | 0.15 | success yaw error [rad] |
    | ``goal_distance`` | ``(0.5, 1.5)`` | goal distance range [m] |
    """

    name = "goto"
    duration = 10.0
    goal_radius = 0.1

    def __init__(
        self,
        yaw_tolerance: float = 0.15,
        goal_distance: tuple[float, float] = (0.5, 1.5),
        **common: Any,
    ) -> None:
        super().__init__(**common)
        if not 0 < goal_distance[0] <= goal_distance[1]:
            raise ValueError(f"goal_distance must be 0 < min <= max m, got {goal_distance!r}")
        self.yaw_tolerance = float(yaw_tolerance)
        self.goal_distance = (float(goal_distance[0]), float(goal_distance[1]))

    def reset(self, rng: np.random.Generator, options: dict[str, Any]) -> None:
        super().reset(rng, options)
        self._reached = False

    def draw(self, rng: np.random.Generator) -> None:
        r = rng.uniform(*self.goal_distance)
        angle = rng.uniform(-math.pi, math.pi)
        self._goal = [r * math.cos(angle), r * math.sin(angle), rng.uniform(-math.pi, math.pi)]

    def _at_goal(self, pos_err: float, yaw_err: float) -> bool:
        return pos_err <= self.goal_radius and abs(yaw_err) <= self.yaw_tolerance

    def step_info(self, info: dict[str, Any]) -> None:
        super().step_info(info)
        if not self._reached:
            self._reached = self._at_goal(info["position_error"], info["yaw_error"])

    def verdict(self, metrics: dict[str, Any]) -> str:
        if self._at_goal(metrics["final_position_error"], metrics["final_yaw_error"]):
            return ""
        return "far_from_goal" if self._reached else "timeout"
