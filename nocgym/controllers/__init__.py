"""Controllers that run as policies in the nocgym envs.

- The NMPC package of the thesis: ``OptimalControlProblem`` (SLQ/iLQR and GNMS on the
  compiled core ``_nmpc``: integrators with exact sensitivities, tracking, waypoint and
  soft-constraint costs, LQR/DARE) and ``MPCPolicy`` (the receding-horizon policy for
  the ballbot, hexrotor and joint envs, costs in ``controllers/costs/*.toml``).
- Classic reference controllers (``nocgym.controllers.base.Controller``), built from an
  observation layout, a spec sheet and an action scaling, or ``Cls.from_env(env)``, with
  ``reset()`` and ``act(obs) -> action``; each env's registration names its own
  (``nocgym.ENVS[id]``).
"""

from nocgym.controllers.ballbot import BallbotLQR
from nocgym.controllers.hexrotor import HexrotorCascade
from nocgym.controllers.mpc import MPCPolicy
from nocgym.controllers.ocp import OptimalControlProblem, Solution, Waypoint
from nocgym.controllers.pd import JointPD

__all__ = [
    "BallbotLQR",
    "HexrotorCascade",
    "JointPD",
    "MPCPolicy",
    "OptimalControlProblem",
    "Solution",
    "Waypoint",
]
