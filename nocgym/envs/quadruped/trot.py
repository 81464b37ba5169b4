"""Trot: trot and follow an operator's joystick command (Paper IV)."""

from __future__ import annotations

import math
from typing import Any

from nocgym.envs.quadruped.common import QuadrupedTask
from nocgym.envs.quadruped.robot import QuadrupedEnv

TROT_SHARE = 0.3  # success: share of steps on exactly one diagonal pair of feet


class Trot(QuadrupedTask):
    """Trot and follow the joystick command in the observation.

    The command holds 0 for 2 s, then changes every 2-4 s to a random (vx, vy, yaw rate)
    within ``trot_command`` or back to 0; ``gait_clock`` is a trot clock at the robot's
    trot frequency (the diagonal pair LF-RH should be in stance while its sine is
    positive).

    ## Observation
    | block | unit | description |
    |---|---|---|
    | ``command`` | m/s, m/s, rad/s | joystick vx, vy in the heading frame, yaw rate |
    | ``gait_clock`` | - | sin, cos of the trot phase |

    ## Rewards
    The common terms (``QuadrupedTask``), then ``reward_tracking = tracking_weight *
    (exp(-|v_xy - c_xy|^2 / 0.1) + exp(-(w_z - c_yaw)^2 / 0.1)) / 2`` and ``reward_gait =
    gait_weight`` times the share of feet whose contact matches the clock.

    ## Episode end and outcome
    Truncated after 20 s (``duration``). Success: no fall, on exactly one diagonal pair
    of feet in at least 30 % of the steps (else ``failure="no_trot"``), velocity tracking
    RMSE <= ``tracking_tolerance`` and yaw-rate RMSE <= twice it in rad/s (else
    ``"tracking"``). Every step's ``info`` adds ``tracking_error`` [m/s]; the outcome adds
    ``tracking_rmse`` [m/s] (the task error), ``yaw_rate_rmse`` [rad/s] and
    ``trot_share``.

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | ``trot_command`` | per robot | largest joystick vx, vy [m/s], yaw rate [rad/s] |
    | ``tracking_tolerance`` | 0.1 | success velocity RMSE [m/s] (yaw rate: twice it, rad/s) |
    | ``tracking_weight``, ``gait_weight`` | 2, 0.5 | reward weights |
    | others | | the common ones (``QuadrupedTask``) |
    """

    name = "trot"
    task_error = "tracking_rmse"
    duration = 20.0
    blocks = (
        ("command", 3, "m/s, m/s, rad/s", "heading", "joystick vx, vy, yaw rate"),
        ("gait_clock", 2, "-", "-", "sin, cos of the trot phase"),
    )

    def __init__(
        self,
        trot_command: tuple[float, float, float] | None = None,
        tracking_tolerance: float = 0.1,
        tracking_weight: float = 2.0,
        gait_weight: float = 0.5,
        **common: Any,
    ) -> None:
        super().__init__(**common)
        if trot_command is not None:
            command = tuple(float(v) for v in trot_command)
            if len(command) != 3 or not all(0 <= v < 5 for v in command):
                raise ValueError(f"trot_command must be 3 values in [0, 5), got {trot_command!r}")
            trot_command = command
        self._trot_command = trot_command
        self.tracking_tolerance = float(tracking_tolerance)
        self._weigh(tracking=tracking_weight, gait=gait_weight)

    def bind(self, env: QuadrupedEnv) -> None:
        super().bind(env)
        f = env.facts
        limits = f.trot_command if self._trot_command is None else self._trot_command
        self.trot_command = self._command_limits = tuple(float(v) for v in limits)
        self._frequency = f.trot_frequency

    def _reset_episode(self) -> None:
        self._segment = 0
        self._command = (0.0, 0.0, 0.0)
        self._sq_tracking = self._sq_yaw_rate = 0.0
        self._trot_steps = 0
        self._tracking_error = 0.0

    def _update_inputs(self, t: float) -> None:
        starts, commands = self._schedule
        while self._segment + 1 < len(starts) and starts[self._segment + 1] <= t:
            self._segment += 1
        self._command = commands[self._segment]
        phase = 2 * math.pi * self._frequency * t
        self._values = [*self._command, math.sin(phase), math.cos(phase)]

    def _task_terms(self, s: dict[str, float], terms: dict[str, float], t: float) -> bool:
        w, dt = self.weights, self.env.dt
        cvx, cvy, cyaw = self._command
        c, sn = math.cos(s["yaw"]), math.sin(s["yaw"])
        hvx, hvy = c * s["vx"] + sn * s["vy"], -sn * s["vx"] + c * s["vy"]
        err2 = (hvx - cvx) ** 2 + (hvy - cvy) ** 2
        yaw_err2 = (s["wz"] - cyaw) ** 2
        terms["reward_tracking"] = (
            w["tracking"] * 0.5 * (math.exp(-err2 / 0.1) + math.exp(-yaw_err2 / 0.1)) * dt
        )
        stance_a = self._values[3] > 0  # LF and RH in stance
        want = (stance_a, not stance_a, not stance_a, stance_a)
        touch = self.env.feet_loaded()
        match = sum(a == b for a, b in zip(want, touch, strict=True)) / 4
        terms["reward_gait"] = w["gait"] * match * dt
        self._sq_tracking += err2
        self._sq_yaw_rate += yaw_err2
        lf, lh, rf, rh = touch
        self._trot_steps += (lf and rh and not lh and not rf) or (lh and rf and not lf and not rh)
        self._tracking_error = math.sqrt(err2)
        self._position_error = 0.0
        return False

    def step_info(self, info: dict[str, Any]) -> None:
        super().step_info(info)
        info["tracking_error"] = self._tracking_error

    def _task_metrics(self, out: dict[str, Any], steps: int) -> None:
        out["tracking_rmse"] = math.sqrt(self._sq_tracking / steps)
        out["yaw_rate_rmse"] = math.sqrt(self._sq_yaw_rate / steps)
        out["trot_share"] = self._trot_steps / steps

    def verdict(self, metrics: dict[str, Any]) -> str:
        if metrics["trot_share"] < TROT_SHARE:
            return "no_trot"
        tol = self.tracking_tolerance
        if metrics["tracking_rmse"] > tol or metrics["yaw_rate_rmse"] > 2 * tol:
            return "tracking"
        return ""
