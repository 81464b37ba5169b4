"""Localize the fiducial rig: the task of thesis Paper VII's experiments."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from nocgym.envs.fiducial.robot import FiducialLocalizationEnv
from nocgym.envs.fiducial.trajectories import random_trajectory
from nocgym.sim.task import Task

IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


class Localize(Task[FiducialLocalizationEnv]):
    """Estimate the rig's pose and velocity while it is carried along a random trajectory.

    Each episode the carrier takes the rig along a smooth random trajectory for the
    layout (``nocgym.envs.fiducial.trajectories.random_trajectory``: segments of 1-2.2 s,
    one in five fast, up to ~4 rad/s, above the camera's blur rate); ``options
    ["trajectory"]`` in ``reset`` fixes it (a ``RigTrajectory``). The policy's action, its
    estimate, is scored against the true state of the rig's IMU.

    ## Rewards
    ``reward = reward_position + reward_attitude + reward_velocity + reward_missing``:
    ``-position_weight |p - p_true| dt``, ``-attitude_weight angle(q, q_true) dt``,
    ``-velocity_weight |v - v_true| dt`` while the estimate is valid (``q`` normalised),
    and ``reward_missing = -missing_penalty dt`` on steps without an estimate. Steps
    with one have ``position_error``, ``attitude_error``, ``velocity_error`` in
    ``info``; every step has ``estimate_valid``.

    ## Starting state
    The rig starts at rest, its camera looking at the reference tag.

    ## Episode end and outcome
    Episodes run ``duration`` s (``None``: the layout's, table 40, sparse 60, loop 70)
    and never terminate early. The outcome has ``layout``, ``duration`` [s],
    ``position_rms`` [m] (the task error), ``attitude_rms`` [rad], ``velocity_rms``
    [m/s] (over steps with an estimate), ``availability`` (fraction of steps with one),
    ``frames`` and ``frames_without_tags`` (fraction). Success: ``availability >= 0.95``
    and ``position_rms <= success_rms``, else ``failure`` is ``"no_estimate"`` or
    ``"tracking_error"``.

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | ``duration`` | ``None`` | episode length [s], ``None`` for the layout's |
    | ``position_weight`` | ``1.0`` | [1/(m s)] |
    | ``attitude_weight``, ``velocity_weight`` | ``0.3``, ``0.3`` | [1/(rad s)], [1/m] |
    | ``missing_penalty`` | ``1.0`` | [1/s] |
    | ``success_rms`` | ``0.05`` | largest position RMS for success [m] |
    """

    name = "localization"
    task_error = "position_rms"

    def __init__(
        self,
        duration: float | None = None,
        position_weight: float = 1.0,
        attitude_weight: float = 0.3,
        velocity_weight: float = 0.3,
        missing_penalty: float = 1.0,
        success_rms: float = 0.05,
    ) -> None:
        if duration is not None and not (duration > 0 and math.isfinite(duration)):
            raise ValueError(f"duration must be a finite time > 0 s, got {duration!r}")
        # None until the robot sets its layout's.
        self.duration = None if duration is None else float(duration)  # type: ignore[assignment]
        self.weights = (position_weight, attitude_weight, velocity_weight)
        self.missing_penalty, self.success_rms = missing_penalty, success_rms

    def reset(self, rng: np.random.Generator, options: dict[str, Any]) -> None:
        env = self.env
        env.carry(options.get("trajectory") or random_trajectory(env.layout, self.duration, rng))
        self._sums = np.zeros(3)
        self._valid_steps = self._steps_seen = 0
        self._errors: tuple[float, float, float] | None = None

    def reward_terms(self, action: np.ndarray) -> dict[str, float]:
        est, dt = action, self.env.dt
        self._steps_seen += 1
        wp, wa, wv = self.weights
        terms = {"reward_position": 0.0, "reward_attitude": 0.0, "reward_velocity": 0.0}
        terms["reward_missing"] = 0.0
        if est[10] <= 0.5:
            self._errors = None
            terms["reward_missing"] = -self.missing_penalty * dt
            return terms
        truth = self.env.workspace_state()
        q = est[3:7]
        n = math.sqrt(float(q @ q))
        q = q / n if n > 1e-9 else IDENTITY
        ep = float(np.linalg.norm(est[0:3] - truth["position"]))
        ea = 2.0 * math.acos(min(1.0, abs(float(q @ truth["quat"]))))
        ev = float(np.linalg.norm(est[7:10] - truth["velocity"]))
        self._sums += np.array([ep * ep, ea * ea, ev * ev])
        self._valid_steps += 1
        self._errors = (ep, ea, ev)
        terms.update(
            reward_position=-wp * ep * dt,
            reward_attitude=-wa * ea * dt,
            reward_velocity=-wv * ev * dt,
        )
        return terms

    def step_info(self, info: dict[str, Any]) -> None:
        info["estimate_valid"] = self._errors is not None
        if self._errors is not None:
            info["position_error"], info["attitude_error"], info["velocity_error"] = self._errors

    def metrics(self) -> dict[str, Any]:
        env = self.env
        rms = np.sqrt(self._sums / max(self._valid_steps, 1))
        return {
            "layout": env.layout.name,
            "duration": env.time,
            "position_rms": float(rms[0]),
            "attitude_rms": float(rms[1]),
            "velocity_rms": float(rms[2]),
            "availability": self._valid_steps / max(self._steps_seen, 1),
            "frames": env.frames,
            "frames_without_tags": env.empty_frames / max(env.frames, 1),
        }

    def verdict(self, metrics: dict[str, Any]) -> str:
        if metrics["availability"] < 0.95:
            return "no_estimate"
        return "tracking_error" if metrics["position_rms"] > self.success_rms else ""
