"""Reach a full-state waypoint at a given time: the Firefly's go-to task."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from nocgym.envs.hexrotor.flight import FlightTask
from nocgym.envs.hexrotor.robot import HexrotorEnv
from nocgym.geometry import euler_to_quat, quat_angle

ERRORS = ("position_error", "attitude_error", "velocity_error", "angular_velocity_error")


class GoTo(FlightTask):
    """Reach a full-state waypoint at a given time with the Firefly hexrotor.

    A 13-DoF waypoint (time, position, attitude, linear and angular velocity), the kind
    the thesis's planner sends (Paper I), is drawn per episode; the vehicle should pass
    through that state at that time, then keep flying safely until the episode ends.

    ## Observation (after the robot's blocks)
    | block | unit | frame | description |
    |---|---|---|---|
    | ``waypoint_position`` | m | world | position at the waypoint |
    | ``waypoint_quat`` | - | world<-body | attitude at the waypoint (w, x, y, z) |
    | ``waypoint_velocity`` | m/s | world | linear velocity at the waypoint |
    | ``waypoint_angular_velocity`` | rad/s | body | angular velocity at the waypoint |
    | ``waypoint_time`` | s | | time of the waypoint (compare with ``time``) |

    ## Rewards
    ``reward = reward_waypoint + reward_effort + reward_crash``; the waypoint term is the
    thesis's Gaussian-in-time waypoint cost (eq. 3.5), ``reward_waypoint = -g(t)
    (position_weight |dp|^2 + attitude_weight angle^2 + velocity_weight |dv|^2 +
    rate_weight |domega|^2) dt`` with ``g(t) = N(t; waypoint_time, time_sigma^2)`` (unit
    area), errors of the true state to the waypoint. Effort and crash terms as in every
    flight task (``nocgym.envs.hexrotor.flight.FlightTask``).

    ## Starting state
    At rest at x, y in [-0.5, 0.5] m, z in [0.8, 1.3] m, random heading. The waypoint
    lies ``waypoint_distance`` m away horizontally (random direction) and up to 0.4 m
    higher or lower (z kept in [0.5, 2]); its heading is random, its roll and pitch
    within ``max_tilt``, its velocity horizontal with speed up to ``max_speed``, its
    angular velocity zero; its time is drawn from ``waypoint_time`` on the control grid.

    ## Episode end and outcome
    ``duration`` 4 s. At the waypoint time ``info["waypoint"]`` holds the errors
    (``position_error`` m, ``attitude_error`` rad, ``velocity_error`` m/s,
    ``angular_velocity_error`` rad/s), also in ``outcome["waypoint"]``. Success: no
    failure and errors within ``tolerance`` (position m, attitude rad, velocity m/s);
    otherwise ``failure = "missed_waypoint"`` (``"timeout"`` if the episode ended before
    the waypoint time). The task error is ``position_rms``, the distance to the waypoint
    position over all steps. Rendered from camera ``arena``.

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | ``duration`` | ``4.0`` | episode length [s] |
    | ``waypoint_time`` | ``(2.0, 3.0)`` | range of the waypoint time [s] |
    | ``waypoint_distance`` | ``(0.5, 1.5)`` | range of the horizontal distance [m] |
    | ``max_speed`` | ``1.0`` | largest waypoint speed [m/s] |
    | ``max_tilt`` | ``0.0`` | largest waypoint roll and pitch [rad] |
    | ``time_sigma`` | ``0.1`` | width of the waypoint's time window [s] |
    | ``position_weight`` ... ``rate_weight`` | ``1.0, 0.3, 0.1, 0.01`` | waypoint weights |
    | ``tolerance`` | ``(0.1, 0.17, 0.3)`` | success limits |
    | ``effort_weight``, ``crash_penalty`` | ``0.05``, ``10.0`` | as in ``hover`` |
    """

    name = "goto"
    camera = "arena"
    blocks = (
        ("waypoint_position", 3, "m", "world", "position at the waypoint"),
        ("waypoint_quat", 4, "-", "world<-body", "attitude at the waypoint (w, x, y, z)"),
        ("waypoint_velocity", 3, "m/s", "world", "linear velocity at the waypoint"),
        ("waypoint_angular_velocity", 3, "rad/s", "body", "angular velocity at the waypoint"),
        ("waypoint_time", 1, "s", "", "time of the waypoint since the episode started"),
    )

    def __init__(
        self,
        duration: float = 4.0,
        waypoint_time: tuple[float, float] = (2.0, 3.0),
        waypoint_distance: tuple[float, float] = (0.5, 1.5),
        max_speed: float = 1.0,
        max_tilt: float = 0.0,
        time_sigma: float = 0.1,
        position_weight: float = 1.0,
        attitude_weight: float = 0.3,
        velocity_weight: float = 0.1,
        rate_weight: float = 0.01,
        tolerance: tuple[float, float, float] = (0.1, 0.17, 0.3),
        effort_weight: float = 0.05,
        crash_penalty: float = 10.0,
    ) -> None:
        lo, hi = waypoint_time
        if not 0 < lo <= hi < duration:
            raise ValueError(
                f"waypoint_time {waypoint_time!r} must lie in (0, duration = {duration}) s"
            )
        if not 0 <= waypoint_distance[0] <= waypoint_distance[1]:
            raise ValueError(f"waypoint_distance {waypoint_distance!r} must be 0 <= min <= max")
        if not time_sigma > 0:
            raise ValueError(f"time_sigma must be > 0 s, got {time_sigma!r}")
        super().__init__(duration, effort_weight, crash_penalty)
        self.waypoint_time_range, self.waypoint_distance = (lo, hi), waypoint_distance
        self.max_speed, self.max_tilt, self.time_sigma = max_speed, max_tilt, time_sigma
        self.weights = (position_weight, attitude_weight, velocity_weight, rate_weight)
        self.tolerance = tolerance
        self.waypoint: dict[str, Any] = {}
        self._norm = 1.0 / (time_sigma * math.sqrt(2 * math.pi))

    def bind(self, env: HexrotorEnv) -> None:
        super().bind(env)
        self._slots = {k: env.obs_layout[f"waypoint_{k}"].slice for k in ("position", "quat",
                       "velocity", "angular_velocity", "time")}  # fmt: skip

    def reset(self, rng: np.random.Generator, options: dict[str, Any]) -> None:
        env = self.env
        start = rng.uniform([-0.5, -0.5, 0.8], [0.5, 0.5, 1.3])
        yaw0 = rng.uniform(-math.pi, math.pi)
        heading = rng.uniform(-math.pi, math.pi)
        dist = rng.uniform(*self.waypoint_distance)
        dz = rng.uniform(-0.4, 0.4)
        p = start + np.array([dist * math.cos(heading), dist * math.sin(heading), dz])
        p = np.clip(p, [-2.0, -2.0, 0.5], [2.0, 2.0, 2.0])
        yaw = rng.uniform(-math.pi, math.pi)
        roll, pitch = rng.uniform(-self.max_tilt, self.max_tilt, 2)
        course = rng.uniform(-math.pi, math.pi)
        v = rng.uniform(0.0, self.max_speed) * np.array([math.cos(course), math.sin(course), 0.0])
        t = round(rng.uniform(*self.waypoint_time_range) / env.dt) * env.dt
        self.waypoint = {
            "position": p,
            "quat": euler_to_quat(roll, pitch, yaw),
            "velocity": v,
            "angular_velocity": np.zeros(3),
            "time": t,
        }
        self._waypoint_step = round(t / env.physics_dt)
        self._reached: dict[str, float] = {}
        self.reference = p
        env.show_marker(p, self.waypoint["quat"])
        self.start(start, yaw0, options)

    def observe(self, obs: np.ndarray) -> None:
        for key, value in self.waypoint.items():
            obs[self._slots[key]] = value

    def _errors(self) -> tuple[float, float, float, float]:
        env, w = self.env, self.waypoint
        dp = env.position - w["position"]
        dv = env.velocity - w["velocity"]
        dw = env.angular_velocity - w["angular_velocity"]
        return (
            math.sqrt(float(dp @ dp)),
            quat_angle(env.quat, w["quat"]),
            math.sqrt(float(dv @ dv)),
            math.sqrt(float(dw @ dw)),
        )

    def reward_terms(self, action: np.ndarray) -> dict[str, float]:
        env = self.env
        if env.steps == self._waypoint_step:
            self._reached = dict(zip(ERRORS, self._errors(), strict=True))
        self.track()
        s = (env.time - self.waypoint["time"]) / self.time_sigma
        g = self._norm * math.exp(-0.5 * s * s)
        if g < 1e-9:  # outside the waypoint's time window
            return self.flight_terms({"reward_waypoint": 0.0}, action)
        cost = sum(k * x * x for k, x in zip(self.weights, self._errors(), strict=True))
        return self.flight_terms({"reward_waypoint": -g * cost * env.dt}, action)

    def step_info(self, info: dict[str, Any]) -> None:
        super().step_info(info)
        if self.env.steps == self._waypoint_step and self._reached:
            info["waypoint"] = dict(self._reached)

    def metrics(self) -> dict[str, Any]:
        return {**super().metrics(), "waypoint": dict(self._reached)}

    def verdict(self, metrics: dict[str, Any]) -> str:
        r = self._reached
        if not r:
            return "timeout"
        tp, ta, tv = self.tolerance
        ok = r["position_error"] <= tp and r["attitude_error"] <= ta and r["velocity_error"] <= tv
        return "" if ok else "missed_waypoint"
