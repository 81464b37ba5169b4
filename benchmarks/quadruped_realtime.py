"""Real-time factor of the quadruped envs: simulated seconds per wall-clock second.

Target: >= 5x real time on one core in ``nominal`` at 1 kHz physics, for HyQ (its
default rates, 1 kHz / 250 Hz) and ANYmal (at 1 kHz / 250 Hz; its default 2 kHz /
400 Hz is measured too). Two policies: a constant action (the standing pose as joint
targets: the env alone) and the standing reference controller (env plus its pinocchio
gravity compensation per control step). Episodes reset as they end.
"""

from __future__ import annotations

import time
from pathlib import Path

import gymnasium as gym
import numpy as np

from nocgym.controllers.standing import StandingController
from nocgym.io import write_json_atomic

RESULTS = Path(__file__).parent / "results" / "quadruped_realtime.json"
TARGET = 5.0
CASES = {  # name: (env id, kwargs)
    "HyQ-Stand 1 kHz": ("nocgym/HyQ-Stand-v0", {}),
    "HyQ-Trot 1 kHz": ("nocgym/HyQ-Trot-v0", {}),
    "ANYmal-Stand 1 kHz": ("nocgym/ANYmal-Stand-v0", {"physics_hz": 1000, "control_hz": 250}),
    "ANYmal-Trot 1 kHz": ("nocgym/ANYmal-Trot-v0", {"physics_hz": 1000, "control_hz": 250}),
    "ANYmal-Stand 2 kHz (default)": ("nocgym/ANYmal-Stand-v0", {}),
}
# The spec's target applies to the 1 kHz cases.
TARGETED = {name for name in CASES if "1 kHz" in name}


def realtime_factor(env_id: str, kwargs: dict, sim_seconds: float, policy: str) -> float:
    env = gym.make(env_id, profile="nominal", **kwargs)
    u = env.unwrapped
    obs, _ = env.reset(seed=0)
    controller = StandingController.from_env(env) if policy == "reference" else None
    hold = u.action_scaling.to_env(np.array(u.facts.standing_pose))
    steps = max(1, round(sim_seconds / u.dt))
    start = time.perf_counter()
    for _ in range(steps):
        action = controller.act(obs) if controller else hold
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            obs, _ = env.reset()
    wall = time.perf_counter() - start
    env.close()
    return steps * u.dt / wall


def main(quick: bool = False) -> bool:
    sim_seconds = 3.0 if quick else 20.0
    factors: dict[str, dict[str, float]] = {}
    for name, (env_id, kwargs) in CASES.items():
        factors[name] = {
            policy: realtime_factor(env_id, kwargs, sim_seconds, policy)
            for policy in ("constant", "reference")
        }
    passed = {name: factors[name]["constant"] >= TARGET for name in TARGETED}
    write_json_atomic(
        RESULTS,
        {
            "benchmark": "quadruped_realtime",
            "profile": "nominal",
            "policies": {
                "constant": "the standing pose as joint targets (position mode)",
                "reference": "StandingController (pinocchio gravity compensation per step)",
            },
            "cases": {name: {"env_id": e, "kwargs": k} for name, (e, k) in CASES.items()},
            "sim_seconds_per_case": sim_seconds,
            "realtime_factor": factors,
            "target": TARGET,
            "passed": passed,
        },
    )
    print(f"quadruped real-time factor, nominal profile (target >= {TARGET:g}x at 1 kHz):")
    for name, f in factors.items():
        verdict = "" if name not in passed else ("ok" if passed[name] else "MISSED")
        print(
            f"  {name:<30} constant {f['constant']:6.1f}x  reference {f['reference']:6.1f}x"
            f"  {verdict}"
        )
    print(f"wrote {RESULTS}")
    return all(passed.values())
