"""The standing reference controller on every quadruped env, and the zero-torque sanity check.

For each quadruped id and profile (``nominal`` for all, ``ideal`` and ``harsh`` too for
Stand) over seeds 0-4: the episode verdict, falls, largest tilt, torque peak and energy.
Then the same robots with zero torque commands: how long until they fall.
Passes when both robots stand every ``nominal`` Stand episode (10 s, pushes and the
plank) and collapse without torque.
"""

from __future__ import annotations

import time
from collections import Counter
from pathlib import Path

import gymnasium as gym
import numpy as np

import nocgym
from nocgym.controllers.standing import StandingController
from nocgym.io import write_json_atomic

RESULTS = Path(__file__).parent / "results" / "quadruped_reference.json"
SEEDS = range(5)


def episode(env: gym.Env, policy, seed: int) -> dict:
    obs, _ = env.reset(seed=seed)
    policy.reset()
    while True:
        obs, _, terminated, truncated, info = env.step(policy.act(obs))
        if terminated or truncated:
            return info["outcome"]


def collapse_time(env_id: str) -> dict:
    """Seconds until the robot falls with zero torque commands (torque mode)."""
    env = gym.make(
        env_id,
        profile="nominal",
        action_mode="torque",
        action_units="physical",
        pushes=False,
        plank=False,
    )
    env.reset(seed=0)
    zero = np.zeros(env.action_space.shape)
    while True:
        _, _, terminated, truncated, info = env.step(zero)
        if terminated or truncated:
            env.close()
            return {
                "fell": bool(terminated),
                "time": info["time"],
                "cause": info["outcome"]["fall_cause"],
            }


def main(quick: bool = False) -> bool:
    ids = sorted(i for i, r in nocgym.ENVS.items() if "quadruped" in r.tags)
    seeds = range(1) if quick else SEEDS
    results = {}
    for env_id in ids:
        profiles = ("ideal", "nominal", "harsh") if env_id.endswith("Stand-v0") else ("nominal",)
        for profile in profiles:
            env = gym.make(env_id, profile=profile)
            policy = StandingController.from_env(env)
            start = time.perf_counter()
            runs = [episode(env, policy, seed) for seed in seeds]
            wall = time.perf_counter() - start
            env.close()
            results[f"{env_id} {profile}"] = {
                "seeds": len(runs),
                "successes": sum(r["is_success"] for r in runs),
                "failures": dict(Counter(r["failure"] for r in runs if not r["is_success"])),
                "falls": sum(r["falls"] for r in runs),
                "episode_time_min": min(r["episode_time"] for r in runs),
                "max_orientation_error_rad": max(r["max_orientation_error"] for r in runs),
                "final_position_error_m": max(r["final_position_error"] for r in runs),
                "torque_peak_nm": max(r["torque_peak"] for r in runs),
                "energy_j": float(np.mean([r["energy"] for r in runs])),
                "wall_seconds_per_episode": wall / len(runs),
            }
    collapse = {robot: collapse_time(f"nocgym/{robot}-Stand-v0") for robot in ("HyQ", "ANYmal")}
    stands = all(
        results[f"nocgym/{robot}-Stand-v0 nominal"]["falls"] == 0
        and results[f"nocgym/{robot}-Stand-v0 nominal"]["episode_time_min"] >= 10.0 - 1e-9
        for robot in ("HyQ", "ANYmal")
    )
    passed = stands and all(c["fell"] for c in collapse.values())
    write_json_atomic(
        RESULTS,
        {
            "benchmark": "quadruped_reference",
            "policy": "StandingController (PD + pinocchio gravity compensation)",
            "action_mode": "position (the env default)",
            "results": results,
            "zero_torque": collapse,
            "passed": passed,
        },
    )
    print("standing reference controller on the quadrupeds:")
    for name, row in results.items():
        print(
            f"  {name:<38} {row['successes']}/{row['seeds']} {row['failures'] or ''}"
            f" falls {row['falls']}, tilt <= {row['max_orientation_error_rad']:.3f} rad,"
            f" peak {row['torque_peak_nm']:.0f} N m"
        )
    for robot, c in collapse.items():
        print(
            f"  {robot} with zero torque: fell={c['fell']} after {c['time']:.2f} s ({c['cause']})"
        )
    print(f"wrote {RESULTS}")
    return passed
