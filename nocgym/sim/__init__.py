"""What every nocgym env shares: MuJoCo at physics rate behind composable hardware models."""

from nocgym.sim.actions import ACTION_UNITS, ActionScaling
from nocgym.sim.disturbances import Pushes, Randomization, Wind
from nocgym.sim.env import ACTION_MODES, Actuation, LimitAware, RobotEnv
from nocgym.sim.hardware import ActuatorModel, Delay, SensorModel
from nocgym.sim.layout import ObsBlock, ObsLayout
from nocgym.sim.profile import HardwareProfile, Presets, load_presets

__all__ = [
    "ACTION_MODES",
    "ACTION_UNITS",
    "ActionScaling",
    "Actuation",
    "ActuatorModel",
    "Delay",
    "HardwareProfile",
    "LimitAware",
    "ObsBlock",
    "ObsLayout",
    "Presets",
    "Pushes",
    "Randomization",
    "RobotEnv",
    "SensorModel",
    "Wind",
    "load_presets",
]
