"""The nocgym environments, one module per robot family, and their registration."""

from __future__ import annotations

import gymnasium as gym

from nocgym.envs.joint import JointEnv

# id -> (entry point, max episode steps, default kwargs, tags for suites)
ENVS: dict[str, tuple[str, int, dict, tuple[str, ...]]] = {
    "nocgym/Joint-v0": ("nocgym.envs.joint:JointEnv", 2000, {}, ("leaderboard", "paper6")),
}


def register_all() -> None:
    """Registers every env id under the ``nocgym/`` namespace (idempotent)."""
    for env_id, (entry, steps, kwargs, _tags) in ENVS.items():
        if env_id not in gym.registry:
            gym.register(env_id, entry_point=entry, max_episode_steps=steps, kwargs=kwargs)


__all__ = ["ENVS", "JointEnv", "register_all"]
