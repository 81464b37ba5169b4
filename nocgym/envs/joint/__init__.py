"""The one-DoF actuated joint of thesis Paper VI: the robot (``robot``) and its task
(``steps``)."""

from nocgym.envs.joint.robot import (
    CONTROL_HZ,
    FORCE_LIMIT,
    MASS,
    PHYSICS_HZ,
    TRAVEL,
    JointEnv,
    build_mjcf,
)

__all__ = ["CONTROL_HZ", "FORCE_LIMIT", "MASS", "PHYSICS_HZ", "TRAVEL", "JointEnv", "build_mjcf"]
