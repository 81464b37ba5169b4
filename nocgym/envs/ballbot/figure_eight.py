"""FigureEight: track a figure-eight position reference with the ballbot.

Thesis Paper I drives Rezero to fixed and operator-moved goals (``balance``,
``joystick``); this task asks for the same skill on a known, smooth trajectory, so that
controllers compare by how closely they follow a moving reference.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from nocgym.envs.ballbot.goal import GoalTask


class FigureEight(GoalTask):
    """Follow a figure-eight (a lemniscate of Gerono) through the start, under pushes.

    The goal moves along ``x(t) = A sin(w t)``, ``y(t) = (A / 2) sin(2 w t)`` with
    ``w = 2 pi / period``: a figure eight ``2 A`` wide along x and ``A`` across, its
    crossing at the start, passed at t = 0, ``period / 2``, ``period``, ... The robot
    starts at rest on the crossing as the goal sets off along +x+y at ``sqrt(2) A w``
    (0.59 m/s by default, the top speed); each lobe is a ``period / 2`` loop. The goal
    yaw stays 0 (heading +x). ``goal`` is the reference at the time of the observation
    and ``goal_velocity`` its exact rate, so a goal tracker (``BallbotLQR``) follows it.
    Observation, rewards and the other metrics are ``GoalTask``'s; pushes come from the
    profile as in Balance.

    ## Episode end and outcome
    Truncated after two periods (30 s). Success: no fall and ``tracking_rmse`` (the task
    error, RMS distance to the moving goal over the episode) at most
    ``tracking_tolerance`` (0.2 m), else ``failure="far_from_goal"``.

    ## Arguments (besides ``GoalTask``'s)
    | argument | default | meaning |
    |---|---|---|
    | ``amplitude`` | 1.0 | half the width ``A`` of the figure eight [m] |
    | ``period`` | 15.0 | time of one whole figure eight [s] |
    | ``tracking_tolerance`` | 0.2 | success tracking RMSE [m] |
    """

    name = "figure_eight"
    duration = 30.0

    def __init__(
        self,
        amplitude: float = 1.0,
        period: float = 15.0,
        tracking_tolerance: float = 0.2,
        **common: Any,
    ) -> None:
        super().__init__(**common)
        if not 0 < amplitude <= 1.5:
            raise ValueError(f"amplitude must be in (0, 1.5] m, got {amplitude!r}")
        if not period > 0:
            raise ValueError(f"period must be > 0 s, got {period!r}")
        self.amplitude, self.period = float(amplitude), float(period)
        self.tracking_tolerance = float(tracking_tolerance)

    def reference(self, t: float) -> tuple[list[float], list[float]]:
        """The goal (x, y, yaw) and its rate at time ``t`` [s]."""
        a, w = self.amplitude, 2.0 * math.pi / self.period
        s, c = math.sin(w * t), math.cos(w * t)
        # y = (A / 2) sin(2 w t) = A s c
        return [a * s, a * s * c, 0.0], [a * w * c, a * w * (c * c - s * s), 0.0]

    def draw(self, rng: np.random.Generator) -> None:
        self._goal, self._goal_vel = self.reference(0.0)

    def before_physics(self) -> None:
        # The goal at the time of the next observation, the end of this step.
        env = self.env
        self._goal, self._goal_vel = self.reference(env.next_time)

    def verdict(self, metrics: dict[str, Any]) -> str:
        return "" if metrics["tracking_rmse"] <= self.tracking_tolerance else "far_from_goal"
