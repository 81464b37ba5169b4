"""Cost of the hardware layer: joint env step vs bare MuJoCo at the same decimation.

Targets: the ``nominal`` profile costs at most 1.5x the ``ideal`` one, and the env
(``ideal``: the base env with no hardware effects) adds at most 30 % over a bare Python
loop of ``mujoco.mj_step`` calls on the same model at the same decimation. Each figure
is the median over repeats of the mean time per control step, the contenders measured in
turns.
"""

from __future__ import annotations

import platform
import statistics
import time
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np

import nocgym
from nocgym.envs.joint import JointEnv, build_mjcf
from nocgym.io import write_json_atomic
from nocgym.machine import cpu_model

RESULTS = Path(__file__).parent / "results" / "env_step.json"


def time_per_step(step, n: int) -> float:
    """Mean seconds per call of ``step`` over ``n`` calls."""
    start = time.perf_counter()
    for _ in range(n):
        step()
    return (time.perf_counter() - start) / n


def interleaved(contenders: dict, n: int, repeats: int) -> dict[str, float]:
    """Median seconds per step of each contender, measured in turns so that drifts of the
    machine (clock, caches, other load) hit all of them alike."""
    samples: dict[str, list[float]] = {name: [] for name in contenders}
    for _ in range(repeats):
        for name, step in contenders.items():
            samples[name].append(time_per_step(step, n))
    return {name: statistics.median(v) for name, v in samples.items()}


def bare_loop(decimation: int):
    model = mujoco.MjModel.from_xml_string(build_mjcf())
    data = mujoco.MjData(model)
    action = np.array([1.0])

    def step():
        data.ctrl[:] = action
        for _ in range(decimation):
            mujoco.mj_step(model, data)

    return step


def env_loop(env):
    env.reset(seed=0)
    # 1 N as in the bare loop, in the env's default (normalized) action units.
    action = env.unwrapped.action_scaling.to_env(np.array([1.0])).astype(np.float32)

    def step():
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:  # the slider leaves the rail after ~0.6 s at 1 N
            env.reset()

    return step


def main(quick: bool = False) -> bool:
    n, repeats = (2_000, 3) if quick else (10_000, 15)
    decimation = JointEnv().decimation
    contenders = {
        "bare_mj_step_loop": bare_loop(decimation),
        **{f"env_{p}": env_loop(JointEnv(profile=p)) for p in ("ideal", "nominal", "harsh")},
        "gym_make_nominal": env_loop(gym.make("nocgym/Joint-v0", profile="nominal")),
    }
    us = {name: t * 1e6 for name, t in interleaved(contenders, n, repeats).items()}
    ratios = {
        "nominal_over_ideal": us["env_nominal"] / us["env_ideal"],
        "env_ideal_over_bare": us["env_ideal"] / us["bare_mj_step_loop"],
        "env_nominal_over_bare": us["env_nominal"] / us["bare_mj_step_loop"],
    }
    targets = {"nominal_over_ideal": 1.5, "env_ideal_over_bare": 1.3}
    passed = {k: ratios[k] <= v for k, v in targets.items()}
    write_json_atomic(
        RESULTS,
        {
            "benchmark": "env_step",
            "env": "nocgym/Joint-v0",
            "decimation": decimation,
            "physics_hz": round(1 / JointEnv().physics_dt),
            "steps_per_repeat": n,
            "repeats": repeats,
            "us_per_control_step": us,
            "ratios": ratios,
            "targets": targets,
            "passed": passed,
            "machine": {
                "python": platform.python_version(),
                "cpu": cpu_model(),
                "mujoco": mujoco.__version__,
                "nocgym": nocgym.__version__,
            },
        },
    )
    print(f"joint env, {decimation} physics steps per control step (us per control step):")
    for key, value in us.items():
        print(f"  {key:<20} {value:8.1f}")
    for key, value in ratios.items():
        target = targets.get(key)
        verdict = "" if target is None else ("ok" if value <= target else "MISSED")
        mark = "" if target is None else f"  (target <= {target}: {verdict})"
        print(f"  {key:<22} {value:6.3f}{mark}")
    print(f"wrote {RESULTS}")
    return all(passed.values())
