"""Frame strips: a few rendered frames of an episode side by side, for docs and checks."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import gymnasium as gym
import numpy as np

import nocgym


def frame_strip(
    env_id: str,
    path: str | Path,
    times: Sequence[float] = (0.0, 0.5, 1.0, 2.0),
    *,
    seed: int = 0,
    width: int = 320,
    height: int = 240,
    policy: str = "reference",
    **env_kwargs,
) -> Path:
    """Renders ``env_id`` at the given times [s] under its reference (or zero) policy."""
    reg = nocgym.ENVS[env_id]
    env = gym.make(env_id, render_mode="rgb_array", width=width, height=height, **env_kwargs)
    obs, _ = env.reset(seed=seed)
    actor = reg.reference_policy(env) if policy == "reference" and reg.reference else None
    dt = env.unwrapped.dt
    frames, t, done = [], 0.0, False
    for target in sorted(times):
        while t + 1e-9 < target and not done:  # an ended episode repeats its last frame
            action = actor.act(obs) if actor else np.zeros(env.action_space.shape)
            obs, _, terminated, truncated, _ = env.step(action)
            t += dt
            done = terminated or truncated
        frames.append(env.render())
    env.close()
    gap = np.full((height, 4, 3), 255, dtype=np.uint8)
    strip = np.concatenate([x for f in frames for x in (f, gap)][:-1], axis=1)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    from matplotlib.image import imsave

    imsave(path, strip)
    return path
