"""The ``MPCPolicy`` adapter of the one-DoF joint of thesis Paper VI."""

from __future__ import annotations

from typing import Any

import numpy as np

from nocgym.controllers import _nmpc
from nocgym.controllers.mpc.adapter import Plan
from nocgym.sim.layout import ObsLayout
from nocgym.specs import JointNominalModel


class JointTask:
    """The one-DoF joint of Paper VI in ``torque`` mode: state [position, velocity],
    input the force; the reference is the observed target."""

    angles = ()
    cost_name = "joint"
    feedback = True

    def __init__(self, layout: ObsLayout, spec: JointNominalModel) -> None:
        if spec.action_mode != "torque":
            raise ValueError("the joint MPC commands forces: use action_mode='torque'")
        self.model = _nmpc.JointModel(spec.mass, 0.0)
        self.nominal_input = np.zeros(1)
        self.input_limits = (np.array([-spec.force_limit]), np.array([spec.force_limit]))
        self.slices = {b.name: b.slice for b in layout}
        self.dt = spec.control_dt

    def configure(self, config: dict[str, Any]) -> None:
        """The joint's model takes nothing from the cost file."""

    def reset(self) -> None:
        self._steps = 0
        self._target: float | None = None

    def skip(self) -> None:
        """A control step without a (valid) measurement: only the clock advances."""
        self._steps += 1

    def state(self, obs: np.ndarray) -> tuple[np.ndarray, float]:
        s = self.slices
        t = self._steps * self.dt
        self._steps += 1
        return np.array([obs[s["position"]][0], obs[s["velocity"]][0]]), t

    def replan(self, obs: np.ndarray) -> bool:
        return self._target is not None and float(obs[self.slices["target"]][0]) != self._target

    def plan(self, obs, t, horizon, dt, config) -> Plan:
        target = float(obs[self.slices["target"]][0])
        new = self._target is not None and target != self._target
        self._target = target
        goal = np.array([target, 0.0])
        return Plan(goal, self.nominal_input, goal, self.nominal_input, [], new)

    def command(self, u: np.ndarray) -> None:
        pass

    def action(self, u: np.ndarray, planned: np.ndarray | None = None) -> np.ndarray:
        return np.asarray(u, dtype=np.float32)
