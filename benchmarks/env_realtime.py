"""Real-time factor of every registered env: simulated seconds per wall-clock second.

Target: >= 20x real time on one core in ``nominal`` with the zero policy (an action of
zeros clipped into the action space), episodes reset as they end; >= 5x for the
quadrupeds (``quadruped`` tag), whose own benchmark is ``quadruped_realtime``.
"""

from __future__ import annotations

import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import nocgym
from nocgym.io import write_json_atomic

RESULTS = Path(__file__).parent / "results" / "env_realtime.json"
TARGET = 20.0
QUADRUPED_TARGET = 5.0


def target(env_id: str) -> float:
    return QUADRUPED_TARGET if "quadruped" in nocgym.ENVS[env_id].tags else TARGET


def realtime_factor(env_id: str, sim_seconds: float) -> float:
    env = gym.make(env_id, profile="nominal")
    action = np.zeros(env.action_space.shape, dtype=np.float32)  # the nominal operating point
    env.reset(seed=0)
    steps = max(1, round(sim_seconds / env.unwrapped.dt))
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    wall = time.perf_counter() - start
    env.close()
    return steps * env.unwrapped.dt / wall


def main(quick: bool = False) -> bool:
    sim_seconds = 5.0 if quick else 30.0
    factors = {env_id: realtime_factor(env_id, sim_seconds) for env_id in sorted(nocgym.ENVS)}
    passed = {env_id: f >= target(env_id) for env_id, f in factors.items()}
    write_json_atomic(
        RESULTS,
        {
            "benchmark": "env_realtime",
            "profile": "nominal",
            "policy": "zero",
            "sim_seconds_per_env": sim_seconds,
            "realtime_factor": factors,
            "target": TARGET,
            "target_quadrupeds": QUADRUPED_TARGET,
            "passed": passed,
        },
    )
    print(f"real-time factor, nominal profile, zero policy (target >= {TARGET:g}x):")
    for env_id, f in factors.items():
        print(f"  {env_id:<32} {f:8.1f}x  {'ok' if passed[env_id] else 'MISSED'}")
    print(f"wrote {RESULTS}")
    return all(passed.values())
