"""Controllers that run as policies in the nocgym envs.

Reference controllers are built as ``Cls(env)`` and have ``reset()`` and
``act(obs) -> action``; each env's registration names its own (``nocgym.ENVS[id]``).
"""

from nocgym.controllers.ballbot import BallbotLQR
from nocgym.controllers.hexrotor import HexrotorCascade
from nocgym.controllers.pd import JointPD

__all__ = ["BallbotLQR", "HexrotorCascade", "JointPD"]
