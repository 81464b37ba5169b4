"""Training throughput: PPO's training loop against the bare env, and Ray sweeps.

1. ``loop``: env steps per second of the PPO training loop exactly as ``nocgym train``
   builds it (the hyperparameter file's env copies over one worker process per core,
   ``VecNormalize``, rollouts and updates), against the bare env's step rate on the
   same cores (one process per core stepping ``gym.make(id)`` with random actions, the
   rates summed; measured before and after the loop and averaged). Target: >= 70 % on
   env-bound tasks. One rollout and update run before the clock starts. The split
   into rollout and update time is reported with it.
2. ``ray``: runs per hour of a sweep of 4 small PPO runs as Ray tasks on a local
   cluster of 2 workers against 1 worker (each run 1 CPU, its env copies in the task's
   process). Target: >= 1.7x. The cluster is started before the clock.

Measure on an otherwise idle machine: the load average before each part is recorded.
``python -m benchmarks.rl_throughput [--quick] [--part loop|ray]``
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np

from nocgym.io import write_json_atomic

RESULTS = Path(__file__).parent / "results" / "rl_throughput.json"
LOOP_TARGET, RAY_TARGET = 0.70, 1.7
ENVS = ("nocgym/Joint-v0", "nocgym/Hexrotor-Hover-v0", "nocgym/Ballbot-Balance-v0")


def _bare(env_id: str, seconds: float, queue) -> None:
    import gymnasium as gym

    import nocgym  # noqa: F401

    env = gym.make(env_id)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (1000, *env.action_space.shape)).astype(np.float32)
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        _, _, terminated, truncated, _ = env.step(actions[n % 1000])
        n += 1
        if terminated or truncated:
            env.reset()
    queue.put(n / (time.perf_counter() - start))


def bare_rate(env_id: str, processes: int, seconds: float) -> float:
    """Env steps per second of ``processes`` processes stepping the bare env at once."""
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    procs = [ctx.Process(target=_bare, args=(env_id, seconds, queue)) for _ in range(processes)]
    for p in procs:
        p.start()
    rates = [queue.get() for _ in procs]
    for p in procs:
        p.join()
    return float(sum(rates))


def loop_rate(env_id: str, workers: int, rollouts: int) -> dict:
    """The PPO loop of ``nocgym train``: env steps per second, rollout and update times."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from nocgym.rl.hyperparams import load_hyperparams
    from nocgym.rl.train import _policy_kwargs, vec_env

    torch.set_num_threads(1)
    hp = load_hyperparams("ppo", env_id)
    venv = VecNormalize(
        vec_env(env_id, "nominal", hp.n_envs, workers, 0, hp.frame_stack, hp.observer),
        gamma=hp.algo_kwargs["gamma"],
    )
    model = PPO(
        "MlpPolicy", venv, seed=0, device="cpu", policy_kwargs=_policy_kwargs(hp), **hp.algo_kwargs
    )
    spent = {"rollout": 0.0, "update": 0.0}

    def timed(fn, key):
        def run(*args, **kwargs):
            t = time.perf_counter()
            out = fn(*args, **kwargs)
            spent[key] += time.perf_counter() - t
            return out

        return run

    model.collect_rollouts = timed(model.collect_rollouts, "rollout")
    model.train = timed(model.train, "update")
    per = hp.n_envs * hp.algo_kwargs["n_steps"]
    model.learn(per)  # warm-up
    spent.update(rollout=0.0, update=0.0)
    start = time.perf_counter()
    model.learn(per * rollouts, reset_num_timesteps=False)
    wall = time.perf_counter() - start
    venv.close()
    steps = per * rollouts
    return {
        "steps": steps,
        "seconds": round(wall, 2),
        "steps_per_s": round(steps / wall, 1),
        "rollout_s": round(spent["rollout"], 2),
        "update_s": round(spent["update"], 2),
        "rollout_steps_per_s": round(steps / spent["rollout"], 1),
        "n_envs": hp.n_envs,
        "n_steps": hp.algo_kwargs["n_steps"],
        "n_epochs": hp.algo_kwargs["n_epochs"],
        "batch_size": hp.algo_kwargs["batch_size"],
    }


def loop_part(quick: bool) -> dict:
    workers = len(os.sched_getaffinity(0))
    seconds, rollouts = (2.0, 3) if quick else (6.0, 12)
    out = {"workers": workers, "loadavg_before": list(os.getloadavg()), "envs": {}}
    for env_id in ENVS:
        before = bare_rate(env_id, workers, seconds)
        loop = loop_rate(env_id, workers, rollouts)
        after = bare_rate(env_id, workers, seconds)
        bare = (before + after) / 2
        ratio = loop["steps_per_s"] / bare
        out["envs"][env_id] = {
            "bare_steps_per_s": round(bare, 1),
            "bare_before_after": [round(before, 1), round(after, 1)],
            "loop": loop,
            "ratio": round(ratio, 3),
            "meets_target": ratio >= LOOP_TARGET,
        }
        print(
            f"{env_id}: PPO loop {loop['steps_per_s']:.0f} steps/s, bare {bare:.0f} steps/s "
            f"on {workers} cores: {100 * ratio:.0f} % (rollouts {loop['rollout_s']} s, "
            f"updates {loop['update_s']} s)"
        )
    out["loadavg_after"] = list(os.getloadavg())
    return out


def ray_part(quick: bool) -> dict:
    import ray

    from nocgym.rl.sweep import run_sweep, sweep_runs

    steps = 4_000 if quick else 40_000
    over = {
        "timesteps": steps,
        "n_envs": 4,
        "n_steps": 256,
        "batch_size": 512,
        "eval_episodes": 2,
        "checkpoint_freq": steps,
    }
    runs = sweep_runs(["ppo"], ["nocgym/Hexrotor-Hover-v0"], ["nominal"], [0, 1, 2, 3], over)
    out = {"runs": len(runs), "timesteps_per_run": steps, "loadavg_before": list(os.getloadavg())}
    for workers in (1, 2):
        ray.init(
            num_cpus=workers, include_dashboard=False, log_to_driver=False, configure_logging=False
        )
        try:
            with tempfile.TemporaryDirectory() as tmp:
                start = time.perf_counter()
                summary = run_sweep(runs, tmp, backend="ray", workers=workers, progress=False)
                wall = time.perf_counter() - start
        finally:
            ray.shutdown()
        assert summary.trained == len(runs)
        out[f"workers_{workers}"] = {
            "seconds": round(wall, 1),
            "runs_per_hour": round(3600 * len(runs) / wall, 1),
        }
        print(f"Ray sweep, {workers} worker(s): {len(runs)} runs in {wall:.1f} s")
    speedup = out["workers_2"]["runs_per_hour"] / out["workers_1"]["runs_per_hour"]
    out.update(
        speedup=round(speedup, 3),
        meets_target=speedup >= RAY_TARGET,
        loadavg_after=list(os.getloadavg()),
    )
    print(f"Ray sweep speed-up, 2 workers over 1: {speedup:.2f}x (target {RAY_TARGET}x)")
    return out


def main(quick: bool = False, parts: tuple[str, ...] = ("loop", "ray")) -> dict:
    import json

    previous = json.loads(RESULTS.read_text()) if RESULTS.is_file() else {}
    result = {
        **previous,
        "machine": {
            "cpu": platform.processor() or platform.machine(),
            "cores": len(os.sched_getaffinity(0)),
        },
        "targets": {"loop_ratio": LOOP_TARGET, "ray_speedup": RAY_TARGET},
        "quick": quick,
    }
    if "loop" in parts:
        result["loop"] = loop_part(quick)
    if "ray" in parts:
        result["ray"] = ray_part(quick)
    write_json_atomic(RESULTS, result)
    return result


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--part", choices=["loop", "ray"], action="append")
    args = parser.parse_args()
    main(args.quick, tuple(args.part or ("loop", "ray")))
