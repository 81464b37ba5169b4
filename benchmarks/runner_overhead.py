"""Cost of the benchmark runner's episode loop over stepping the env directly.

Target: the runner (``nocgym.bench.run_episode``: timing every ``act``, summing rewards,
building the record) adds at most 5 % per env step over a bare loop
``env.step(policy.act(obs))`` on the same env object with the same policy. The two
loops run whole episodes in turns, so that drifts of the machine hit both alike; the
direct ratio is the fastest repeat of each (other processes only ever add time, so the
minimum is the least disturbed measurement), with the medians beside it. On a loaded
machine that ratio still moves by several percent either way, more than the runner
costs; so the target is checked on the loops' own cost, measured on a null env whose
step costs nothing (an absolute figure in microseconds that load cannot hide), divided
by each env's step time.
"""

from __future__ import annotations

import os
import platform
import statistics
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import nocgym
from nocgym.bench import PolicySpec, run_episode
from nocgym.io import write_json_atomic
from nocgym.machine import cpu_model

RESULTS = Path(__file__).parent / "results" / "runner_overhead.json"
TARGET = 1.05
# The cheapest env step (the joint's control step is 10 physics steps of a 1-DoF model)
# shows the runner's overhead at its largest relative size.
CASES = [
    ("nocgym/Joint-v0", "zero"),
    ("nocgym/Joint-v0", "reference"),
    ("nocgym/Ballbot-Balance-v0", "reference"),
]


def bare_episode(env: gym.Env, policy, seed: int) -> int:
    obs, _ = env.reset(seed=seed)
    policy.reset(seed)
    steps = 0
    while True:
        obs, _, terminated, truncated, _ = env.step(policy.act(obs))
        steps += 1
        if terminated or truncated:
            return steps


class NullEnv(gym.Env):
    """An env whose step costs next to nothing: what the loops cost on their own."""

    dt, physics_dt = 0.001, 0.001

    def __init__(self, steps: int = 20_000) -> None:
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,))
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (4,))
        self.steps, self._obs, self._n = steps, np.zeros(4), 0

    def reset(self, *, seed=None, options=None):
        self._n = 0
        return self._obs, {}

    def step(self, action):
        self._n += 1
        return self._obs, 0.0, False, self._n >= self.steps, {}


def timed_bare(env: gym.Env, policy) -> float:
    """Seconds per step of one episode of the bare loop."""
    start = time.perf_counter()
    steps = bare_episode(env, policy, 0)
    return (time.perf_counter() - start) / steps


def timed_runner(env: gym.Env, policy) -> float:
    """Seconds per step of one episode of the runner's loop, record included."""
    start = time.perf_counter()
    steps = run_episode(env, policy, 0)["steps"]
    return (time.perf_counter() - start) / steps


def main(quick: bool = False) -> bool:
    repeats = 3 if quick else 25
    results = {}
    for env_id, kind in CASES:
        env = gym.make(env_id, profile="nominal")
        policy = PolicySpec(name=kind, kind=kind).build(env, env_id)
        bare, runner = [], []
        for i in range(repeats + 1):
            b, r = timed_bare(env, policy), timed_runner(env, policy)
            if i:  # the first round warms caches up
                bare.append(b)
                runner.append(r)
        b, r = min(bare), min(runner)
        results[f"{env_id} {kind}"] = {
            "us_per_step_bare": b * 1e6,
            "us_per_step_runner": r * 1e6,
            "ratio": r / b,
            "median_ratio": statistics.median(runner) / statistics.median(bare),
        }
        env.close()
    # The runner's own cost per step, on an env that costs nothing: small and absolute,
    # so that load on the machine cannot hide it; relative to each env's own step.
    null = NullEnv()
    zero = PolicySpec(name="zero", kind="zero").build(null, "nocgym/Joint-v0")
    null_bare, null_runner = [], []
    for _ in range(repeats):
        null_bare.append(timed_bare(null, zero))
        null_runner.append(timed_runner(null, zero))
    overhead = max(0.0, min(null_runner) - min(null_bare))
    for v in results.values():
        v["ratio_from_null_env_overhead"] = 1 + overhead * 1e6 / v["us_per_step_bare"]
        v["passed"] = v["ratio_from_null_env_overhead"] <= TARGET
    load = os.getloadavg()
    write_json_atomic(
        RESULTS,
        {
            "benchmark": "runner_overhead",
            "target_ratio": TARGET,
            "repeats": repeats,
            "cases": results,
            "null_env_us_per_step": {
                "bare": min(null_bare) * 1e6,
                "runner": min(null_runner) * 1e6,
                "overhead": overhead * 1e6,
            },
            "passed": all(v["passed"] for v in results.values()),
            "load_average_1_5_15": list(load),
            "machine": {
                "python": platform.python_version(),
                "cpu": cpu_model(),
                "cores": os.cpu_count(),
                "nocgym": nocgym.__version__,
            },
        },
    )
    print(
        f"runner overhead per env step (load average {load[0]:.2f}); the loops alone cost "
        f"{min(null_bare) * 1e6:.2f} (bare) and {min(null_runner) * 1e6:.2f} us (runner) "
        f"per step: {overhead * 1e6:.2f} us of overhead"
    )
    for case, v in results.items():
        print(
            f"  {case:<38} bare {v['us_per_step_bare']:7.1f} us, runner "
            f"{v['us_per_step_runner']:7.1f} us: {v['ratio']:.3f}x "
            f"(direct); {v['ratio_from_null_env_overhead']:.4f}x from the loop overhead "
            f"(target <= {TARGET}: {'ok' if v['passed'] else 'MISSED'})"
        )
    print(f"wrote {RESULTS}")
    return all(v["passed"] for v in results.values())


if __name__ == "__main__":
    raise SystemExit(0 if main() else 1)
