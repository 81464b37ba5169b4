"""SquatJump: jump with a commanded take-off velocity every 2 s from 1 s (Paper IV)."""

from __future__ import annotations

import math
from typing import Any

from nocgym.assets.quadrupeds import GRAVITY
from nocgym.envs.quadruped.common import QuadrupedTask
from nocgym.envs.quadruped.robot import QuadrupedEnv

JUMP_START, JUMP_PERIOD = 1.0, 2.0  # s: take-offs at 1, 3, 5, ... s (Paper IV)
JUMP_WINDOW = 0.15  # s, half-width of the take-off window the jump reward looks at
FLIGHT = 0.6  # s after a take-off time during which the robot may be off its height


class SquatJump(QuadrupedTask):
    """Jump with the commanded take-off velocity at 1, 3, 5, ... s.

    ## Observation
    | block | unit | description |
    |---|---|---|
    | ``jump_command`` | m/s, s | take-off velocity, time to the next take-off |

    ## Rewards
    The common terms (``QuadrupedTask``; no height term during a jump's flight), then
    ``reward_jump = -jump_weight * k(t) * (v_z - v_cmd)^2`` with ``k(t) = exp(-((t -
    t_jump) / 0.15 s)^2)`` and ``reward_pose = -pose_weight * mean((q - q_stand)^2)``
    between jumps.

    ## Episode end and outcome
    Truncated after 10 s (``duration``). Success: no fall, and every jump leaves the
    ground with all four feet, takes off at least at half the commanded velocity and
    rises at least half the ballistic apex of the command, ``v^2 / 2g`` (Paper IV: 1 m/s
    gave ANYmal about 3 cm), else ``failure="no_jump"``. ``position_error`` (every step)
    is the distance from the start; the outcome adds ``apex_heights`` [m above the
    standing height], ``takeoff_velocities`` [m/s] and ``flight_times`` [s] per jump; the
    task error is ``final_position_error`` [m].

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | ``jump_velocity`` | per robot (1.0) | take-off command [m/s] |
    | ``jump_weight``, ``pose_weight`` | 2, 0.5 | reward weights |
    | others | | the common ones (``QuadrupedTask``) |
    """

    name = "squat_jump"
    duration = 10.0
    blocks = (("jump_command", 2, "m/s, s", "world", "take-off velocity, time to take-off"),)

    def __init__(
        self,
        jump_velocity: float | None = None,
        jump_weight: float = 2.0,
        pose_weight: float = 0.5,
        **common: Any,
    ) -> None:
        super().__init__(**common)
        if jump_velocity is not None and not 0 < jump_velocity <= 3:
            raise ValueError(f"jump_velocity must be in (0, 3] m/s, got {jump_velocity!r}")
        self._jump_velocity = jump_velocity
        self._weigh(jump=jump_weight, pose=pose_weight)

    def bind(self, env: QuadrupedEnv) -> None:
        super().bind(env)
        v = env.facts.jump_velocity if self._jump_velocity is None else self._jump_velocity
        self.jump_velocity = float(v)

    def _reset_episode(self) -> None:
        self._jumps: list[dict[str, float]] = []

    def _update_inputs(self, t: float) -> None:
        k = max(0, math.ceil((t - JUMP_START) / JUMP_PERIOD - 1e-9))
        self._values = [self.jump_velocity, JUMP_START + k * JUMP_PERIOD - t]

    def _task_terms(self, s: dict[str, float], terms: dict[str, float], t: float) -> bool:
        w, dt = self.weights, self.env.dt
        k = max(0, round((t - JUMP_START) / JUMP_PERIOD))
        t_jump = JUMP_START + k * JUMP_PERIOD
        kernel = math.exp(-(((t - t_jump) / JUMP_WINDOW) ** 2))
        terms["reward_jump"] = -w["jump"] * kernel * (s["vz"] - self.jump_velocity) ** 2 * dt
        in_flight = t >= t_jump - JUMP_WINDOW and t < t_jump + FLIGHT
        terms["reward_pose"] = 0.0 if in_flight else -w["pose"] * self.env.pose_error() * dt
        self._track_jump(t, s)
        self._position_error = math.hypot(s["x"], s["y"])
        return in_flight

    def _track_jump(self, t: float, s: dict[str, float]) -> None:
        """Take-off velocity and apex of each jump, window by window."""
        k = math.floor((t - JUMP_START + 0.5) / JUMP_PERIOD)
        if k < 0 or JUMP_START + k * JUMP_PERIOD > self.duration:
            return
        while len(self._jumps) <= k:
            self._jumps.append({"apex": 0.0, "takeoff": 0.0, "flight": 0.0})
        j = self._jumps[k]
        j["apex"] = max(j["apex"], s["z"] - self.env.standing_height)
        j["takeoff"] = max(j["takeoff"], s["vz"])
        if self.env.airborne():
            j["flight"] += self.env.dt  # all four feet off the ground

    def _task_metrics(self, out: dict[str, Any], steps: int) -> None:
        out["apex_heights"] = [j["apex"] for j in self._jumps]
        out["takeoff_velocities"] = [j["takeoff"] for j in self._jumps]
        out["flight_times"] = [j["flight"] for j in self._jumps]

    def verdict(self, metrics: dict[str, Any]) -> str:
        v = self.jump_velocity
        apex = 0.5 * v**2 / (2 * GRAVITY)
        jumped = bool(self._jumps) and all(
            j["flight"] > 0 and j["apex"] >= apex and j["takeoff"] >= 0.5 * v for j in self._jumps
        )
        return "" if jumped else "no_jump"
