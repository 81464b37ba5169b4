"""What every ballbot task shares: a goal pose to be at, its reward terms and metrics.

A ``GoalTask`` puts the goal (x, y, yaw) and its rate in the observation, starts the
robot upright with a small random tilt, pays for being upright and near the goal and
charges for yaw error, tilt and effort, and scores the episode by the tracking RMSE to
the goal. Its subclasses say where the goal is (``draw``, ``before_physics``) and when
an episode succeeds (``verdict``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from nocgym.envs.ballbot.robot import FALL_TILT, WHEEL_TORQUE_LIMIT, BallbotEnv
from nocgym.geometry import wrap_angle
from nocgym.sim.rewards import long_tail_tolerance, tolerance
from nocgym.sim.task import Task

POSITION_MARGIN = 2.0  # [m] distance at which the coarse position reward is 0.1


class GoalTask(Task[BallbotEnv]):
    """A goal pose for the ballbot: shared observation, start, rewards and metrics.

    ## Observation
    | block | size | unit | frame | description |
    |---|---|---|---|---|
    | ``goal`` | 3 | m, m, rad | world | goal x, y, yaw |
    | ``goal_velocity`` | 3 | m/s, m/s, rad/s | world | goal rate (the joystick command) |

    ## Rewards
    ``reward = reward_alive + reward_position + reward_yaw + reward_tilt + reward_effort``,
    each a rate per second of simulated time (multiplied by ``dt``): ``reward_alive =
    alive_weight`` while upright, ``reward_position = position_weight
    (long_tail_tolerance(d, 0, 2 m) + tolerance(d, 0, goal_radius)) / 2`` for the
    distance ``d = |p - g|`` [m] (``nocgym.sim.rewards``: 1 on the goal, 0.1 one margin
    out; the first term, ``1 / (1 + (1.5 d)^2)``, still slopes 5-10 m out, where a policy
    that balances but drifts ends up, the second pays for the last centimetres, and a
    robot that runs away from its goal to keep its balance loses both), ``reward_yaw =
    -yaw_weight * wrap(yaw - yaw_goal)^2``, ``reward_tilt = -tilt_weight * tilt^2``
    [rad^2] and ``reward_effort = -effort_weight * sum((tau / 5 N m)^2)``, from the true
    state and the torques the motors delivered. An episode returns at most
    ``(alive_weight + position_weight) duration``.

    ## Metrics (``info``)
    Every step: ``position_error`` [m] and ``yaw_error`` [rad] to the goal, ``tilt``
    [rad], true values. On the last step of an episode (a fall or the end of its
    duration), ``info["outcome"]``: ``is_success``, ``failure`` (``""``, ``"fell"``,
    ``"diverged"`` or the task's), ``task_error`` (the ``tracking_rmse``), ``falls`` (0 or
    1), ``tracking_rmse`` [m] (RMS distance to the goal over the episode),
    ``final_position_error`` [m], ``final_yaw_error`` [rad], ``max_tilt`` [rad],
    ``energy`` [J] (mechanical work of the wheels, ``int sum |tau_i wheel_speed_i| dt``)
    and ``episode_time`` [s].

    ## Starting state
    Ball at rest at the origin, body upright with a random tilt of up to
    ``initial_tilt`` (1 deg) about x and y, heading +x. ``options["goal"]`` in ``reset``
    fixes the goal (x, y, yaw), for experiments.

    ## Arguments (every ballbot task)
    | argument | default | meaning |
    |---|---|---|
    | ``duration`` | per task | episode length [s] |
    | ``goal_radius`` | per task | success radius [m] |
    | ``initial_tilt`` | 0.0175 | largest initial tilt per axis [rad] |
    | ``alive_weight`` | 1.0 | weight of the alive term |
    | ``position_weight`` | 1.0 | weight of the position term |
    | ``yaw_weight`` | 0.1 | weight of the yaw term |
    | ``tilt_weight`` | 1.0 | weight of the tilt term |
    | ``effort_weight`` | 0.01 | weight of the effort term |
    """

    task_error = "tracking_rmse"
    goal_radius: float = 0.2  # m, the default success radius
    blocks = (
        ("goal", 3, "m, m, rad", "world", "goal x, y, yaw"),
        ("goal_velocity", 3, "m/s, m/s, rad/s", "world", "goal rate"),
    )

    def __init__(
        self,
        duration: float | None = None,
        goal_radius: float | None = None,
        initial_tilt: float = math.radians(1.0),
        alive_weight: float = 1.0,
        position_weight: float = 1.0,
        yaw_weight: float = 0.1,
        tilt_weight: float = 1.0,
        effort_weight: float = 0.01,
    ) -> None:
        if duration is not None:
            self.duration = float(duration)
        if not self.duration > 0:
            raise ValueError(f"duration must be > 0 s, got {duration!r}")
        if goal_radius is not None:
            self.goal_radius = float(goal_radius)
        if not self.goal_radius > 0:
            raise ValueError(f"goal_radius must be > 0 m, got {goal_radius!r}")
        if not 0 <= initial_tilt < FALL_TILT:
            raise ValueError(f"initial_tilt must be in [0, {FALL_TILT:.3f}) rad")
        self.initial_tilt = float(initial_tilt)
        self.weights = {
            "alive": alive_weight,
            "position": position_weight,
            "yaw": yaw_weight,
            "tilt": tilt_weight,
            "effort": effort_weight,
        }
        self._goal = [0.0, 0.0, 0.0]  # x [m], y [m], yaw [rad], world (start) frame
        self._goal_vel = [0.0, 0.0, 0.0]
        self._last = (0.0, 0.0, 0.0)

    def bind(self, env: BallbotEnv) -> None:
        super().bind(env)
        self._slot = slice(env.obs_layout["goal"].start, env.obs_layout["goal_velocity"].slice.stop)
        env.show_goal_radius(self.goal_radius)  # the success region

    def reset(self, rng: np.random.Generator, options: dict[str, Any]) -> None:
        i = self.initial_tilt
        self.env.tilt_body(rng.uniform(-i, i, size=2))
        self._goal, self._goal_vel = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
        self.draw(rng)
        if "goal" in options:  # a fixed goal (x, y, yaw), for experiments
            self._goal = [float(v) for v in options["goal"]]
        self._metrics = {"sq_error": 0.0, "energy": 0.0, "max_tilt": 0.0, "steps": 0}

    def draw(self, rng: np.random.Generator) -> None:
        """Draws the episode's goal (``self._goal``, ``self._goal_vel``) at t = 0."""

    def observe(self, obs: np.ndarray) -> None:
        obs[self._slot] = (*self._goal, *self._goal_vel)

    def errors(self) -> tuple[float, float, float]:
        """True position error [m], yaw error [rad] and tilt [rad]."""
        env = self.env
        x0, y0 = env.ball_position
        yaw, tilt = env.yaw_and_tilt()
        gx, gy, gyaw = self._goal
        return math.hypot(x0 - gx, y0 - gy), wrap_angle(yaw - gyaw), tilt

    def reward_terms(self, action: np.ndarray) -> dict[str, float]:
        env = self.env
        pos_err, yaw_err, tilt = self.errors()
        t1, t2, t3 = env.wheel_torques
        s1, s2, s3 = env.wheel_speeds
        dt, w = env.dt, self.weights
        m = self._metrics
        m["sq_error"] += pos_err * pos_err
        m["energy"] += (abs(t1 * s1) + abs(t2 * s2) + abs(t3 * s3)) * dt
        m["max_tilt"] = max(m["max_tilt"], tilt)
        m["steps"] += 1
        self._last = (pos_err, yaw_err, tilt)
        effort = (t1 * t1 + t2 * t2 + t3 * t3) / WHEEL_TORQUE_LIMIT**2
        return {
            "reward_alive": w["alive"] * dt if tilt <= FALL_TILT else 0.0,
            "reward_position": w["position"]
            * 0.5
            * dt
            * (
                long_tail_tolerance(pos_err, 0.0, POSITION_MARGIN)
                + tolerance(pos_err, 0.0, self.goal_radius)
            ),
            "reward_yaw": -w["yaw"] * yaw_err * yaw_err * dt,
            "reward_tilt": -w["tilt"] * tilt * tilt * dt,
            "reward_effort": -w["effort"] * effort * dt,
        }

    def step_info(self, info: dict[str, Any]) -> None:
        info["position_error"], info["yaw_error"], info["tilt"] = self._last

    def tracking_rmse(self) -> float:
        """RMS distance to the goal over the episode so far [m]."""
        m = self._metrics
        return math.sqrt(m["sq_error"] / max(1, m["steps"]))

    def metrics(self) -> dict[str, Any]:
        pos_err, yaw_err, tilt = self._last
        m = self._metrics
        return {
            "falls": int(tilt > FALL_TILT),
            "tracking_rmse": self.tracking_rmse(),
            "final_position_error": pos_err,
            "final_yaw_error": yaw_err,
            "max_tilt": m["max_tilt"],
            "energy": m["energy"],
            "episode_time": self.env.time,
        }

    def verdict(self, metrics: dict[str, Any]) -> str:
        """Success: within ``goal_radius`` of the goal at the end."""
        return "" if metrics["final_position_error"] <= self.goal_radius else "far_from_goal"

    def show(self) -> None:
        self.env.show_goal(*self._goal)

    def true_state(self) -> dict[str, Any]:
        return {"goal": tuple(self._goal)}
