"""Golden traces: every env id replayed from fixed seeds and action sequences.

A trace holds, per env id, two open-loop action sequences in physical units (the
reference controller's closed-loop actions over a whole episode, and seeded uniform
actions reaching 10 % past the bounds, so that clipping and failures are exercised),
and what the env answered to each step: a digest of the observation (as float32),
the reward and each reward term, the episode flags, the clipping flag, and the outcome
of the last step. Replaying the actions must give the same answers bit for bit:
dynamics, rewards and success rules are unchanged by a refactor.

``python -m tests.golden`` records the traces again (only after a change of behaviour
that is stated and whose leaderboard rows are re-run).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

TRACES = Path(__file__).parent / "data" / "golden"
SEED = 3
RANDOM_STEPS = 100
# Camera-rendering envs: a whole episode renders hundreds of frames; a short one tells.
SHORT = {"nocgym/Fiducial-Localization-v0": 60, "nocgym/Hexrotor-FiducialHover-v0": 60}


def file_of(env_id: str) -> Path:
    return TRACES / f"{env_id.split('/')[-1]}.npz"


def make_physical(env_id: str) -> gym.Env:
    """The env with actions in physical units."""
    import nocgym  # noqa: F401  (registers the ids)

    return gym.make(env_id, action_units="physical").unwrapped


def _digest(obs: np.ndarray) -> bytes:
    return hashlib.blake2b(np.asarray(obs, dtype=np.float32).tobytes(), digest_size=8).digest()


def _jsonable(value: Any) -> Any:
    return json.loads(json.dumps(value, default=lambda v: np.asarray(v).tolist()))


def _bounds(env: gym.Env) -> tuple[np.ndarray, np.ndarray]:
    scaling = getattr(env, "action_scaling", None)
    if scaling is not None:
        return scaling.low, scaling.high
    return env.action_space.low, env.action_space.high


def replay(env: gym.Env, seed: int, actions: np.ndarray) -> dict[str, Any]:
    """Steps ``env`` from ``reset(seed)`` through ``actions``; what it answered."""
    env.reset(seed=seed)
    digests, rewards, terms, flags = [], [], [], []
    outcome: Any = None
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        digests.append(_digest(obs))
        rewards.append(reward)
        terms.append([info[k] for k in sorted(info) if k.startswith("reward_")])
        flags.append((terminated, truncated, bool(info["action_clipped"])))
        if terminated or truncated:
            outcome = _jsonable(info.get("outcome"))
            break
    return {
        "digests": np.frombuffer(b"".join(digests), dtype=np.uint64),
        "rewards": np.asarray(rewards, dtype=np.float64),
        "terms": np.asarray(terms, dtype=np.float64),
        "flags": np.asarray(flags, dtype=bool),
        "outcome": json.dumps(outcome, sort_keys=True),
    }


def _reference_actions(env_id: str, env: gym.Env, steps: int) -> np.ndarray:
    import nocgym

    reg = nocgym.ENVS[env_id]
    obs, _ = env.reset(seed=SEED)
    controller = reg.reference_policy(env)
    controller.reset()
    actions = []
    for _ in range(steps):
        a = np.asarray(controller.act(obs), dtype=np.float32)  # float32: replayed exactly
        actions.append(a)
        obs, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            break
    return np.asarray(actions)


def record(env_id: str) -> None:
    import nocgym

    env = make_physical(env_id)
    steps = SHORT.get(env_id, nocgym.ENVS[env_id].max_episode_steps)
    low, high = _bounds(env)
    span = np.where(np.isfinite(high - low), high - low, 2.0)
    rng = np.random.default_rng(SEED)
    sequences = {
        "reference": _reference_actions(env_id, env, steps),
        "random": rng.uniform(
            low - 0.1 * span, high + 0.1 * span, (RANDOM_STEPS, *low.shape)
        ).astype(np.float32),
    }
    out: dict[str, Any] = {}
    for name, actions in sequences.items():
        out[f"{name}/actions"] = actions
        for key, value in replay(env, SEED, actions).items():
            out[f"{name}/{key}"] = value
    env.close()
    TRACES.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(file_of(env_id), **out)


if __name__ == "__main__":
    import sys

    import nocgym

    ids = sys.argv[1:] or sorted(nocgym.ENVS)
    for env_id in ids:
        record(env_id)
        print("recorded", env_id, file_of(env_id).stat().st_size, "bytes")
