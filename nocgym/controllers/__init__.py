"""Controllers that run as policies in the nocgym envs."""

from nocgym.controllers.pd import JointPD

__all__ = ["JointPD"]
