"""Hold a pose under wind gusts: the Firefly's hover task."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from nocgym.envs.hexrotor.flight import FlightTask
from nocgym.envs.hexrotor.robot import HexrotorEnv
from nocgym.geometry import euler_to_quat, quat_angle
from nocgym.sim.rewards import tolerance

POSITION_MARGIN = 1.0  # [m] distance at which the coarse position reward is 0.1


class Hover(FlightTask):
    """Hold a pose with the Firefly hexrotor under wind gusts.

    A target position and heading are drawn per episode; the vehicle starts at rest
    near them and should hold them against the profile's gusts (``nominal``: 0.3 N,
    2 s correlation; ``harsh``: a 0.5 N mean wind and 1 N gusts).

    ## Observation (after the robot's blocks)
    | block | unit | frame | description |
    |---|---|---|---|
    | ``target_position`` | m | world | position to hold |
    | ``target_quat`` | - | world<-body | attitude to hold (level, target heading) |

    ## Rewards
    ``reward = reward_alive + reward_position + reward_attitude + reward_rate +
    reward_effort + reward_crash`` with ``reward_alive = alive_weight dt`` while flying,
    ``reward_position = position_weight (tolerance(d, 0, 1 m) +
    tolerance(d, 0, success_rms)) / 2 dt`` for the distance ``d = |p - p*|``
    (``nocgym.sim.rewards.tolerance``: 1 at ``d = 0``, a Gaussian that is 0.1 one margin
    out; the first term pulls from a metre away, the second pays for the success radius),
    ``reward_attitude = -attitude_weight angle(q, q*)^2 dt``, ``reward_rate =
    -rate_weight |omega|^2 dt``, and the effort and crash terms of every flight task
    (``nocgym.envs.hexrotor.flight.FlightTask``); p, q, omega are the true state. The
    alive and position terms are positive while the vehicle flies, so that a crash,
    which ends the episode, forfeits the rest of it on top of its penalty: failing never
    pays, and flying longer pays even far from the target (what a policy learns first).

    ## Starting state
    Target position uniform in x, y in [-0.5, 0.5] m, z in [0.8, 1.5] m, heading
    uniform; start at rest within ``start_offset`` m (per axis) and ``start_yaw_offset``
    rad of it. ``reset(options=...)`` accepts ``target_position``, ``target_yaw``,
    ``start_position`` and ``start_yaw``.

    ## Episode end and outcome
    ``duration`` 10 s. Success: no failure and ``position_rms`` (true position to
    target, over all steps; the task error) at most ``success_rms``; otherwise
    ``failure = "tracking_error"``. Rendered from camera ``hover``.

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | ``duration`` | ``10.0`` | episode length [s] |
    | ``start_offset`` | ``0.1`` | largest start offset per axis [m] |
    | ``start_yaw_offset`` | ``0.2`` | largest start heading offset [rad] |
    | ``alive_weight`` | ``1.0`` | [1/s] |
    | ``position_weight`` | ``1.0`` | [1/s] |
    | ``attitude_weight`` | ``0.1`` | [1/rad^2 s] |
    | ``rate_weight`` | ``0.01`` | [s/rad^2] |
    | ``effort_weight`` | ``0.05`` | [1/s] |
    | ``crash_penalty`` | ``10.0`` | |
    | ``success_rms`` | ``0.1`` | [m] |
    """

    name = "hover"
    camera = "hover"
    blocks = (
        ("target_position", 3, "m", "world", "position to hold"),
        ("target_quat", 4, "-", "world<-body", "attitude to hold (w, x, y, z)"),
    )

    def __init__(
        self,
        duration: float = 10.0,
        start_offset: float = 0.1,
        start_yaw_offset: float = 0.2,
        alive_weight: float = 1.0,
        position_weight: float = 1.0,
        attitude_weight: float = 0.1,
        rate_weight: float = 0.01,
        effort_weight: float = 0.05,
        crash_penalty: float = 10.0,
        success_rms: float = 0.1,
    ) -> None:
        if start_offset < 0 or start_yaw_offset < 0:
            raise ValueError("start_offset and start_yaw_offset must be >= 0")
        if not success_rms > 0:  # also the margin of the fine position reward
            raise ValueError(f"success_rms must be > 0 m, got {success_rms!r}")
        super().__init__(duration, effort_weight, crash_penalty)
        self.start_offset, self.start_yaw_offset = start_offset, start_yaw_offset
        self.alive_weight = alive_weight
        self.position_weight, self.attitude_weight = position_weight, attitude_weight
        self.rate_weight, self.success_rms = rate_weight, success_rms
        self.target_position, self.target_quat = np.zeros(3), np.array([1.0, 0, 0, 0])

    def bind(self, env: HexrotorEnv) -> None:
        super().bind(env)
        self._slots = env.obs_layout["target_position"].slice, env.obs_layout["target_quat"].slice

    def reset(self, rng: np.random.Generator, options: dict[str, Any]) -> None:
        p = rng.uniform([-0.5, -0.5, 0.8], [0.5, 0.5, 1.5])
        yaw = rng.uniform(-math.pi, math.pi)
        start = rng.uniform(-self.start_offset, self.start_offset, 3)
        dyaw = rng.uniform(-self.start_yaw_offset, self.start_yaw_offset)
        p = np.asarray(options.get("target_position", p), dtype=np.float64)
        yaw = float(options.get("target_yaw", yaw))
        self.target_position, self.target_quat = p.copy(), euler_to_quat(0.0, 0.0, yaw)
        self.reference = self.target_position
        self.env.show_marker(p, self.target_quat)
        self.start(p + start, yaw + dyaw, options)

    def observe(self, obs: np.ndarray) -> None:
        position, quat = self._slots
        obs[position], obs[quat] = self.target_position, self.target_quat

    def reward_terms(self, action: np.ndarray) -> dict[str, float]:
        env = self.env
        d = self.track()  # to the target position
        w = env.angular_velocity
        angle = quat_angle(env.quat, self.target_quat)
        dt = env.dt
        # Positive while flying, so that a crash forfeits the rest of the episode: a coarse
        # term that pulls from a metre away, a fine one for the success radius.
        near = tolerance(d, 0.0, POSITION_MARGIN) + tolerance(d, 0.0, self.success_rms)
        terms = {
            "reward_alive": self.alive_weight * dt,
            "reward_position": self.position_weight * 0.5 * near * dt,
            "reward_attitude": -self.attitude_weight * angle * angle * dt,
            "reward_rate": -self.rate_weight * float(w @ w) * dt,
        }
        return self.flight_terms(terms, action)

    def verdict(self, metrics: dict[str, Any]) -> str:
        return "" if metrics["position_rms"] <= self.success_rms else "tracking_error"
