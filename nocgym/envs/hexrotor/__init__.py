"""The AscTec Firefly hexrotor of thesis Paper I: the robot (``robot``), its flight room
(``room``) and its tasks (``hover``, ``goto``, ``window`` with the two-window variant;
``flight`` holds what they share)."""

from nocgym.envs.hexrotor.robot import (
    ARM_LENGTH,
    CONTROL_HZ,
    GRAVITY,
    HOVER_SPEED,
    K_M,
    K_N,
    MASS,
    MAX_SPEED,
    PHYSICS_HZ,
    HexrotorEnv,
    build_mjcf,
    build_root,
)
from nocgym.envs.hexrotor.room import HORIZONTAL_WINDOW, TILTED_WINDOW, WINDOWS, Window

__all__ = [
    "ARM_LENGTH",
    "CONTROL_HZ",
    "GRAVITY",
    "HORIZONTAL_WINDOW",
    "HOVER_SPEED",
    "K_M",
    "K_N",
    "MASS",
    "MAX_SPEED",
    "PHYSICS_HZ",
    "TILTED_WINDOW",
    "WINDOWS",
    "HexrotorEnv",
    "Window",
    "build_mjcf",
    "build_root",
]
