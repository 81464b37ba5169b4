"""The quadrupeds HyQ and ANYmal (thesis Papers II-IV): the robots (``robot``) and their
tasks (``stand``, ``trot``, ``squat_jump``, ``walk_to``; shared parts in ``common``)."""

from nocgym.envs.quadruped.robot import (
    ANYMAL,
    DOFS,
    FACTS,
    HYQ,
    LEGS,
    ANYmalEnv,
    HyQEnv,
    QuadrupedEnv,
    RobotFacts,
)

__all__ = [
    "ANYMAL",
    "DOFS",
    "FACTS",
    "HYQ",
    "LEGS",
    "ANYmalEnv",
    "HyQEnv",
    "QuadrupedEnv",
    "RobotFacts",
]
