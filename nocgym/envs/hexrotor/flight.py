"""What the Firefly's tasks share: the start pose, the reference point, effort and crashes."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from nocgym.envs.hexrotor.robot import HOVER_SPEED, MAX_SPEED, HexrotorEnv
from nocgym.envs.hexrotor.room import Window
from nocgym.sim.task import Task


class FlightTask(Task[HexrotorEnv]):
    """Base of the Firefly's tasks.

    A task draws its episode in ``reset`` and puts the vehicle at its start with
    ``start``. Its ``reward_terms`` measure the distance to ``reference`` with ``track``
    (``info["position_error"]``, and ``position_rms`` over the episode, the task error)
    and end with ``flight_terms``: ``reward_effort = -effort_weight mean(((w - w_hover) /
    838)^2) dt`` (commands w) and ``reward_crash = -crash_penalty`` on the step that ends
    the episode by a failure. ``camera`` is the camera it renders from; ``windows`` the
    openings of the wall it flies through (none: the room has no wall).
    """

    task_error = "position_rms"
    camera = "arena"
    windows: tuple[Window, ...] = ()

    def __init__(self, duration: float, effort_weight: float, crash_penalty: float) -> None:
        if not (duration > 0 and math.isfinite(duration)):
            raise ValueError(f"duration must be a finite time > 0 s, got {duration!r}")
        self.duration = float(duration)
        self.effort_weight, self.crash_penalty = float(effort_weight), float(crash_penalty)
        self.reference = np.zeros(3)
        self.position_error = 0.0

    def start(self, position: np.ndarray, yaw: float, options: dict[str, Any]) -> np.ndarray:
        """Starts the episode at rest at ``position`` [m] with heading ``yaw`` [rad], or at
        ``options["start_position"]``/``options["start_yaw"]``; returns the position."""
        self.position_error, self._err_sq, self._err_n, self._ended = 0.0, 0.0, 0, False
        position = np.asarray(options.get("start_position", position), dtype=np.float64)
        self.env.place(position, float(options.get("start_yaw", yaw)))
        return position

    def track(self) -> float:
        """The distance of the vehicle to ``reference`` after this step [m]."""
        d = self.env.position - self.reference
        self.position_error = err = math.sqrt(float(d @ d))
        self._err_sq += err * err
        self._err_n += 1
        return err

    def flight_terms(self, terms: dict[str, float], action: np.ndarray) -> dict[str, float]:
        """``terms`` with the effort and crash terms after them."""
        effort = (action - HOVER_SPEED) / MAX_SPEED
        terms["reward_effort"] = -self.effort_weight * float(effort @ effort) / 6 * self.env.dt
        failed = bool(self.env.crash or self.failure())
        terms["reward_crash"] = -self.crash_penalty if failed and not self._ended else 0.0
        self._ended = self._ended or failed
        return terms

    def step_info(self, info: dict[str, Any]) -> None:
        info["position_error"] = self.position_error

    def metrics(self) -> dict[str, Any]:
        return {"position_rms": math.sqrt(self._err_sq / max(self._err_n, 1))}
