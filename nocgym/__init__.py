"""nocgym: robots with realistic actuators, delays and sensors, where MPC meets RL.

``import nocgym`` registers every env under the ``nocgym/`` namespace::

    import gymnasium as gym
    import nocgym

    gym.register_envs(nocgym)
    env = gym.make("nocgym/Joint-v0", profile="starleth")

The import is light: an env's module (MuJoCo's model builders, pinocchio, OpenCV) is
imported by ``gym.make`` when it first builds that env.
"""

import os

# Headless rendering by default; a user's own choice wins.
os.environ.setdefault("MUJOCO_GL", "egl")

from nocgym.envs import ENVS, register_all

__version__ = "0.1.0"

register_all()

__all__ = ["ENVS", "__version__", "register_all"]
