"""The ballbot Rezero of thesis Paper I: the robot (``robot``) and its tasks (``balance``,
``goto``, ``joystick``, ``figure_eight``; what they share is in ``goal``)."""

from nocgym.envs.ballbot.robot import (
    BALL_INERTIA,
    BALL_RADIUS,
    BODY_MASS,
    CONTROL_HZ,
    FALL_TILT,
    PHYSICS_HZ,
    WHEEL_RADIUS,
    WHEEL_TORQUE_LIMIT,
    BallbotEnv,
    OnboardEstimator,
    build_mjcf,
    wheel_geometry,
)

__all__ = [
    "BALL_INERTIA",
    "BALL_RADIUS",
    "BODY_MASS",
    "CONTROL_HZ",
    "FALL_TILT",
    "PHYSICS_HZ",
    "WHEEL_RADIUS",
    "WHEEL_TORQUE_LIMIT",
    "BallbotEnv",
    "OnboardEstimator",
    "build_mjcf",
    "wheel_geometry",
]
