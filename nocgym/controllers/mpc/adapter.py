"""The contract between ``MPCPolicy`` and a robot family's adapter: the ``Plan`` of one
solve and the ``TaskAdapter`` protocol. Adapters are built from an observation layout
and a spec sheet (``nocgym.controllers.mpc.tasks.make_task``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from nocgym.controllers.ocp import Waypoint


@dataclass
class Plan:
    """The cost of one solve: references, waypoints (times from the solve) and the goal
    whose LQR gives the terminal cost and the fallback law."""

    x_ref: np.ndarray  # (nx,) or (N + 1, nx)
    u_ref: np.ndarray  # (nu,) or (N, nu)
    goal: np.ndarray
    goal_input: np.ndarray
    waypoints: list[Waypoint] = field(default_factory=list)
    new_goal: bool = False  # the task changed: restart from the LQR, not the old plan


class TaskAdapter(Protocol):
    """What ``MPCPolicy`` asks of a robot family's adapter."""

    cost_name: str  # its published cost file
    model: Any  # the prediction model (a ``_nmpc`` model), set by ``configure``
    nominal_input: np.ndarray
    input_limits: tuple[np.ndarray, np.ndarray]
    angles: tuple[int, ...]  # state indices that are angles (errors wrapped)
    feedback: bool  # False: send the plan's feedforward only

    def configure(self, config: dict[str, Any]) -> None:
        """Takes the cost file's parameters (model options, hardware compensation)."""

    def reset(self) -> None: ...

    def state(self, obs: np.ndarray) -> tuple[np.ndarray, float]:
        """The model state and the time of an observation."""

    def skip(self) -> None:
        """A control step whose observation was rejected: advance clock and estimators."""

    def replan(self, obs: np.ndarray) -> bool:
        """The task changed (a new goal): plan now."""

    def plan(
        self, obs: np.ndarray, t: float, horizon: int, dt: float, config: dict[str, Any]
    ) -> Plan: ...

    def command(self, u: np.ndarray) -> None:
        """Tells the estimator what was sent."""

    def action(self, u: np.ndarray, planned: np.ndarray | None = None) -> np.ndarray:
        """The env action (physical units) of model input ``u``; ``planned`` is the state
        the plan expects when it applies, or None."""
