"""WalkTo: reach a base pose 2 m ahead of the start (HyQ, Paper II)."""

from __future__ import annotations

import math
from typing import Any

from nocgym.envs.quadruped.common import QuadrupedTask
from nocgym.geometry import wrap_angle

GOAL_AHEAD = 2.0  # m, goal in front of the start (Paper II)


class WalkTo(QuadrupedTask):
    """Walk to the base pose (x, y, yaw) 2 m ahead of the start.

    ## Observation
    | block | unit | description |
    |---|---|---|
    | ``goal`` | m, m, rad | goal x, y, yaw in the world frame |

    ## Rewards
    The common terms (``QuadrupedTask``), then ``reward_goal = -goal_weight * |p_xy -
    g_xy|`` and ``reward_yaw = -yaw_weight * wrap(yaw - g_yaw)^2``.

    ## Starting state
    The common one; ``reset`` option ``goal``: the goal (x, y, yaw).

    ## Episode end and outcome
    Truncated after 10 s (``duration``). Success: no fall, within 0.1 m and 0.1 rad of
    the goal at the end, else ``failure="far_from_goal"``. ``position_error`` (every step)
    is the distance to the goal; the outcome adds ``final_yaw_error`` [rad]; the task
    error is ``final_position_error`` [m].

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | ``goal_weight``, ``yaw_weight`` | 1, 0.5 | reward weights |
    | others | | the common ones (``QuadrupedTask``) |
    """

    name = "walk_to"
    duration = 10.0
    blocks = (("goal", 3, "m, m, rad", "world", "goal x, y, yaw"),)

    def __init__(self, goal_weight: float = 1.0, yaw_weight: float = 0.5, **common: Any) -> None:
        super().__init__(**common)
        self._weigh(goal=goal_weight, yaw=yaw_weight)

    def _start(self, options: dict[str, Any]) -> None:
        self._goal = (GOAL_AHEAD, 0.0, 0.0)
        if "goal" in options:
            self._goal = tuple(float(v) for v in options["goal"])
        self.env.show_goal(*self._goal)
        self._yaw_error = 0.0

    def _update_inputs(self, t: float) -> None:
        self._values = list(self._goal)

    def _task_terms(self, s: dict[str, float], terms: dict[str, float], t: float) -> bool:
        w, dt = self.weights, self.env.dt
        gx, gy, gyaw = self._goal
        pos_err = math.hypot(s["x"] - gx, s["y"] - gy)
        yaw_err = wrap_angle(s["yaw"] - gyaw)
        terms["reward_goal"] = -w["goal"] * pos_err * dt
        terms["reward_yaw"] = -w["yaw"] * yaw_err**2 * dt
        self._position_error, self._yaw_error = pos_err, yaw_err
        return False

    def _task_metrics(self, out: dict[str, Any], steps: int) -> None:
        out["final_yaw_error"] = self._yaw_error

    def verdict(self, metrics: dict[str, Any]) -> str:
        near = metrics["final_position_error"] <= 0.1 and abs(self._yaw_error) <= 0.1
        return "" if near else "far_from_goal"
