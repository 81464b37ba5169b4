"""The nocgym environments, one module per robot family, and their registration.

``ENVS`` (id -> ``Registration``, in ``nocgym.envs.registration``) lists every id without
importing the env modules: ``gym.make`` imports an env's module when it builds the env.
"""

from __future__ import annotations

import importlib
from typing import Any

import gymnasium as gym
from gymnasium.envs.registration import WrapperSpec

from nocgym.envs.registration import ENVS, Registration

# Imported on first use (``nocgym.envs.JointEnv``), not with ``nocgym``.
_LAZY = {"JointEnv": "nocgym.envs.joint"}


def register_all() -> None:
    """Registers every env id under the ``nocgym/`` namespace (idempotent).

    Each id gets its ``max_episode_steps``, so ``gym.make`` wraps it in a ``TimeLimit``
    and ``env.spec.max_episode_steps`` is set; the env also truncates itself at its
    ``duration`` and reports the episode on that step. ``LimitAware`` around the
    ``TimeLimit`` tells the env its limit, so that an episode the TimeLimit ends (a
    ``max_episode_steps`` given to ``gym.make``) reports its outcome too.
    """
    limit_aware = WrapperSpec("LimitAware", "nocgym.sim.env:LimitAware", {})
    for env_id, reg in ENVS.items():
        if env_id not in gym.registry:
            gym.register(
                env_id,
                entry_point=reg.entry_point,
                max_episode_steps=reg.max_episode_steps,
                kwargs=dict(reg.kwargs),
                additional_wrappers=(limit_aware,),
            )


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["ENVS", "JointEnv", "Registration", "register_all"]
