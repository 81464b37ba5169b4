"""The ``MPCPolicy`` adapter of each robot family, chosen by the type of its spec sheet.

An adapter (``nocgym.controllers.mpc.adapter.TaskAdapter``) knows a family's model, how
to read the state out of an observation, how a task's observed blocks become a cost, and
how model inputs become env actions. It is built from what a control engineer has: the
observation layout and the spec sheet.
"""

from __future__ import annotations

from typing import Any

from nocgym.controllers.mpc.adapter import Plan, TaskAdapter
from nocgym.controllers.mpc.hexrotor import HexrotorTask
from nocgym.controllers.mpc.joint import JointTask
from nocgym.sim.layout import ObsLayout
from nocgym.specs import (
    MOCAP_HEAD_BLOCKS,
    BallbotNominalModel,
    HexrotorNominalModel,
    JointNominalModel,
    QuadrupedNominalModel,
)

__all__ = ["HexrotorTask", "JointTask", "Plan", "TaskAdapter", "make_task"]


def make_task(layout: ObsLayout, spec: Any) -> TaskAdapter:
    """The adapter for an observation layout and a spec sheet, chosen by the sheet's type."""
    if isinstance(spec, HexrotorNominalModel):
        if {b[0] for b in MOCAP_HEAD_BLOCKS} <= set(layout.names()):
            return HexrotorTask(layout, spec)
        raise ValueError(
            "MPCPolicy has no model for this hexrotor: the hexrotor MPC reads motion "
            "capture (position, quat, gyro); fly it on an estimate with "
            "nocgym.estimation.policy.EstimatorController"
        )
    if isinstance(spec, JointNominalModel):
        return JointTask(layout, spec)
    if isinstance(spec, BallbotNominalModel):
        from nocgym.controllers.mpc.ballbot import BallbotTask

        return BallbotTask(layout, spec)
    if isinstance(spec, QuadrupedNominalModel):
        from nocgym.controllers.mpc.quadruped import QuadrupedTask

        return QuadrupedTask(layout, spec)
    raise ValueError(f"MPCPolicy has no model for the spec sheet {type(spec).__name__}")
