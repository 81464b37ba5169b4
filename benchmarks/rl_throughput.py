"""Training throughput: PPO's training loop against the bare env, and Ray sweeps.

1. ``loop``: env steps per second of the PPO training loop exactly as ``nocgym train``
   builds it (the hyperparameter file's env copies over one worker process per core,
   ``VecNormalize``, ``PipelinedPPO``'s rollouts and updates), against the bare env's
   step rate on the same cores (one process per core stepping ``gym.make(id)``, the
   rates summed; measured before and after the loop and averaged). The bare env gets
   actions drawn as the untrained policy draws them (Gaussian noise of the file's
   ``log_std_init`` about zero, clipped): a step's cost depends on the actions (HyQ's
   took 176 us under uniform actions and 253-295 us under this noise), and the loop's
   overhead is what is measured. The rate under uniform actions is reported beside it.
   Target: >= 70 % on env-bound tasks, read on the quadrupeds (the costliest physics per
   step; the joint's step costs about what PPO's update spends on a sample). One
   rollout and update run before the clock starts. Steps are control steps: where the
   file holds each action for several (``action_repeat``), one decision counts that many.
   Reported beside it: the split into rollout and update time, SB3's lockstep PPO on
   the same workers, and the env as training steps it (the hexrotor hover's observer
   included, which the bare env does not run).
2. ``ray``: runs per hour of a sweep of 4 small PPO runs as Ray tasks on a local
   cluster of 2 workers against 1 worker (each run 1 CPU, its env copies in the task's
   process). Target: >= 1.7x. The cluster is started before the clock.

Measure on an otherwise idle machine: the load average before each part is recorded.
``python -m benchmarks.rl_throughput [--quick] [--part loop|ray] [--envs ID ...]``
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from nocgym.io import write_json_atomic
from nocgym.machine import cpu_model

RESULTS = Path(__file__).parent / "results" / "rl_throughput.json"
LOOP_TARGET, RAY_TARGET = 0.70, 1.7
ENVS = (
    "nocgym/Joint-v0",
    "nocgym/Hexrotor-Hover-v0",
    "nocgym/Ballbot-Balance-v0",
    "nocgym/HyQ-Stand-v0",
    "nocgym/ANYmal-Stand-v0",
)


def _bare(env_id: str, seconds: float, queue, as_trained: bool, policy_noise: bool) -> None:
    import gymnasium as gym

    import nocgym  # noqa: F401
    from nocgym.rl.hyperparams import load_hyperparams
    from nocgym.rl.train import _monitored

    hp = load_hyperparams("ppo", env_id)
    repeat = 1
    if as_trained:  # with the observer and wrappers of the hyperparameter file
        repeat = hp.repeat  # each step is that many control steps
        env = _monitored(env_id, "nominal", hp.frame_stack, hp.observer, None, repeat)
    else:
        env = gym.make(env_id)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    shape = (1000, *env.action_space.shape)
    if policy_noise:  # as the untrained policy acts: its Gaussian noise about zero, clipped
        actions = np.clip(rng.normal(0.0, np.exp(hp.log_std_init), shape), -1, 1)
    else:
        actions = rng.uniform(-1, 1, shape)
    actions = actions.astype(np.float32)
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        _, _, terminated, truncated, _ = env.step(actions[n % 1000])
        n += 1
        if terminated or truncated:
            env.reset()
    queue.put(n * repeat / (time.perf_counter() - start))


def bare_rate(
    env_id: str,
    processes: int,
    seconds: float,
    as_trained: bool = False,
    policy_noise: bool = True,
) -> float:
    """Env steps per second of ``processes`` processes stepping the bare env at once
    (``as_trained``: the env as training builds it, its observer included), with
    actions drawn as the untrained PPO policy draws them (``policy_noise``) or uniform
    in [-1, 1]. Each process starts as a training worker does, with one thread per BLAS
    and OpenMP pool."""
    from nocgym.rl.vec import ONE_THREAD, child_environment

    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    procs = [
        ctx.Process(target=_bare, args=(env_id, seconds, queue, as_trained, policy_noise))
        for _ in range(processes)
    ]
    with child_environment(ONE_THREAD):
        for p in procs:
            p.start()
    rates = [queue.get() for _ in procs]
    for p in procs:
        p.join()
    return float(sum(rates))


def loop_rate(env_id: str, workers: int, rollouts: int, pipelined: bool = True) -> dict:
    """The PPO loop of ``nocgym train``: env steps per second, rollout and update times
    (``pipelined=False``: SB3's own lockstep PPO on the same workers, for comparison)."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from nocgym.rl.hyperparams import load_hyperparams
    from nocgym.rl.pipelined import PipelinedPPO
    from nocgym.rl.train import _policy_kwargs, vec_env

    torch.set_num_threads(1)
    hp = load_hyperparams("ppo", env_id)
    parts, repeat = (2 if pipelined else 1), hp.repeat
    venv = VecNormalize(
        vec_env(
            env_id, "nominal", hp.n_envs, workers, 0, hp.frame_stack, hp.observer, parts,
            hp.reward_weights, repeat,
        ),
        gamma=hp.algo_kwargs["gamma"],
    )  # fmt: skip
    cls, extra = (PipelinedPPO, {"update_threads": workers}) if pipelined else (PPO, {})
    model = cls(
        "MlpPolicy",
        venv,
        seed=0,
        device="cpu",
        policy_kwargs=_policy_kwargs(hp),
        **extra,
        **hp.algo_kwargs,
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
    steps = per * rollouts * repeat  # control steps: each action is held `repeat` of them
    return {
        "steps": steps,
        "action_repeat": repeat,
        "seconds": round(wall, 2),
        "steps_per_s": round(steps / wall, 1),
        "rollout_s": round(spent["rollout"], 2),
        "update_s": round(spent["update"], 2),
        "rollout_steps_per_s": round(steps / spent["rollout"], 1),
        "n_envs": hp.n_envs,
        "n_steps": hp.algo_kwargs["n_steps"],
        "n_epochs": hp.algo_kwargs["n_epochs"],
        "batch_size": hp.algo_kwargs["batch_size"],
        "pipelined": pipelined,
    }


def loop_part(quick: bool, envs: tuple[str, ...] = ENVS) -> dict:
    workers = len(os.sched_getaffinity(0))
    seconds, rollouts = (2.0, 3) if quick else (6.0, 12)
    out = {"workers": workers, "loadavg_before": list(os.getloadavg()), "envs": {}}
    for env_id in envs:
        before = bare_rate(env_id, workers, seconds)
        loop = loop_rate(env_id, workers, rollouts)
        lockstep = loop_rate(env_id, workers, rollouts, pipelined=False)
        after = bare_rate(env_id, workers, seconds)
        trained = bare_rate(env_id, workers, seconds, as_trained=True)
        uniform = bare_rate(env_id, workers, seconds, policy_noise=False)
        bare = (before + after) / 2
        ratio = loop["steps_per_s"] / bare
        out["envs"][env_id] = {
            "bare_steps_per_s": round(bare, 1),
            "bare_before_after": [round(before, 1), round(after, 1)],
            "as_trained_steps_per_s": round(trained, 1),
            "uniform_actions_steps_per_s": round(uniform, 1),
            "loop": loop,
            "lockstep_loop": lockstep,
            "ratio": round(ratio, 3),
            "ratio_lockstep": round(lockstep["steps_per_s"] / bare, 3),
            "ratio_as_trained": round(loop["steps_per_s"] / trained, 3),
            "meets_target": ratio >= LOOP_TARGET,
        }
        print(
            f"{env_id}: PPO loop {loop['steps_per_s']:.0f} steps/s, bare {bare:.0f} steps/s "
            f"on {workers} cores: {100 * ratio:.0f} % (rollouts {loop['rollout_s']} s, "
            f"updates {loop['update_s']} s; lockstep PPO {lockstep['steps_per_s']:.0f} steps/s; "
            f"the env as trained steps {trained:.0f}/s)"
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


def main(
    quick: bool = False, parts: tuple[str, ...] = ("loop", "ray"), envs: tuple[str, ...] = ENVS
) -> dict:
    import json

    previous = json.loads(RESULTS.read_text()) if RESULTS.is_file() else {}
    result = {
        **previous,
        "machine": {
            "cpu": cpu_model(),
            "cores": len(os.sched_getaffinity(0)),
        },
        "targets": {"loop_ratio": LOOP_TARGET, "ray_speedup": RAY_TARGET},
        "quick": quick,
    }
    if "loop" in parts:
        result["loop"] = loop_part(quick, envs)
    if "ray" in parts:
        result["ray"] = ray_part(quick)
    write_json_atomic(RESULTS, result)
    return result


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--part", choices=["loop", "ray"], action="append")
    parser.add_argument("--envs", nargs="+", default=list(ENVS), metavar="ID")
    args = parser.parse_args()
    main(args.quick, tuple(args.part or ("loop", "ray")), tuple(args.envs))
