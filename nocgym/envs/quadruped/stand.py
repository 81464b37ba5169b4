"""Stand: keep the standing pose under pushes and a plank rising under one foot (Paper IV)."""

from __future__ import annotations

import math
from typing import Any

from nocgym.envs.quadruped.common import QuadrupedTask


class Stand(QuadrupedTask):
    """Keep the standing pose, at the start, under pushes and a plank under one foot.

    Pushes come from the profile (``nominal`` HyQ 100-250 N, ANYmal 50-120 N for 0.1 s
    every 3-6 s from 2 s, none in the last 2 s); the plank (0.3 x 0.2 m) rises by
    ``plank_height`` (HyQ 5 cm, ANYmal 4 cm) in 0.2 s under a random foot at a random
    time in 2-6 s and stays there (the Paper IV experiment).

    ## Observation
    No blocks of its own: the robot's.

    ## Rewards
    The common terms (``QuadrupedTask``), then ``reward_position = -position_weight *
    |p_xy - p0_xy|^2`` and ``reward_pose = -pose_weight * mean((q - q_stand)^2)``.

    ## Episode end and outcome
    Truncated after 10 s (``duration``). Success: no fall, within 0.1 m of the start and
    tilt < 0.1 rad at the end, else ``failure="far_from_goal"``. ``position_error`` (every
    step) is the distance from the start; the task error is ``final_position_error`` [m].

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | ``pushes`` | ``True`` | keep the profile's pushes |
    | ``plank`` | ``True`` | raise the plank under one foot |
    | ``position_weight``, ``pose_weight`` | 2, 0.5 | reward weights |
    | others | | the common ones (``QuadrupedTask``) |
    """

    name = "stand"
    duration = 10.0
    plank_default = True

    def __init__(
        self,
        pushes: bool = True,
        position_weight: float = 2.0,
        pose_weight: float = 0.5,
        **common: Any,
    ) -> None:
        super().__init__(**common)
        self.pushes = bool(pushes)
        self._weigh(position=position_weight, pose=pose_weight)

    def _task_terms(self, s: dict[str, float], terms: dict[str, float], t: float) -> bool:
        w, dt = self.weights, self.env.dt
        pos_err = math.hypot(s["x"], s["y"])
        terms["reward_position"] = -w["position"] * pos_err**2 * dt
        terms["reward_pose"] = -w["pose"] * self.env.pose_error() * dt
        self._position_error = pos_err
        return False

    def verdict(self, metrics: dict[str, Any]) -> str:
        near = metrics["final_position_error"] <= 0.1 and self._tilt < 0.1
        return "" if near else "far_from_goal"
