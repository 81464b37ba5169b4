"""The whole-body NMPC on every quadruped task, ``nominal`` profile (thesis Paper IV).

The same ``MPCPolicy`` class as on the ballbot and hexrotor; only the model and the cost
file differ. Envs run with ``action_mode="pd_ff"``. Records per task: successes and
failure reasons, the largest base tilt, the task's metrics (trot share and tracking,
take-off velocities, apex heights and torque peaks of the squat jumps, goal errors) and
the update times. ``Trot in place`` is the Trot task with the joystick at zero and a
sideways push on the trunk; it records which feet touch the ground while pushed
(Paper IV: the feet on the pushed side stay down).

Episodes run two at a time, each solver on one thread. ``--quick``: fewer seeds.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import gymnasium as gym
import numpy as np
from tqdm import tqdm

from nocgym.controllers.mpc import MPCPolicy
from nocgym.io import write_json_atomic

RESULTS = Path(__file__).parent / "results" / "mpc_quadruped_tasks.json"
PUSH = {"hyq": 250.0, "anymal": 120.0}  # N, sideways (+y) on the trunk
PUSH_START, PUSH_TIME = 8.0, 0.3  # s
# (name, env id, env kwargs, seeds, quick seeds)
TASKS = [
    ("HyQ Stand", "nocgym/HyQ-Stand-v0", {}, 10, 2),
    ("ANYmal Stand", "nocgym/ANYmal-Stand-v0", {}, 10, 2),
    ("HyQ Trot", "nocgym/HyQ-Trot-v0", {}, 3, 1),
    ("ANYmal Trot", "nocgym/ANYmal-Trot-v0", {}, 3, 1),
    ("HyQ Trot in place, pushed", "nocgym/HyQ-Trot-v0", {"trot_command": (0, 0, 0)}, 3, 1),
    ("ANYmal Trot in place, pushed", "nocgym/ANYmal-Trot-v0", {"trot_command": (0, 0, 0)}, 3, 1),
    ("ANYmal SquatJump", "nocgym/ANYmal-SquatJump-v0", {}, 3, 1),
    ("HyQ SquatJump", "nocgym/HyQ-SquatJump-v0", {}, 3, 1),
    ("HyQ WalkTo", "nocgym/HyQ-WalkTo-v0", {}, 3, 1),
]


def episode(args: tuple[str, str, dict, int]) -> dict:
    """One seed of one task (in a worker process)."""
    name, env_id, kwargs, seed = args
    env = gym.make(env_id, action_mode="pd_ff", **kwargs)
    base = env.unwrapped
    policy = MPCPolicy(env, cost={"solver": {"threads": 1}})
    obs, _ = env.reset(seed=seed)
    policy.reset()
    pushed = "pushed" in name
    if pushed:  # a sideways shove on the trunk, on top of the task
        dt = base.physics_dt
        wrench = [0.0, PUSH[base.robot], 0.0, 0.0, 0.0, 0.0]
        start = round(PUSH_START / dt)
        base._loop.add_wrench_event(start, start + round(PUSH_TIME / dt), base._trunk, wrench)
    layout = {b.name: b.slice for b in base.obs_layout}
    contacts, tilts, times, info = [], [], [], {}
    done = False
    while not done:
        action = policy.act(obs)
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
        contacts.append(obs[layout["contact"]].copy())
        tilts.append(info["orientation_error"])
        times.append(base.time)
    env.close()
    out = {
        "seed": seed,
        "outcome": {k: v for k, v in info["outcome"].items() if k != "torque_peaks"},
        "max_tilt_deg": math.degrees(max(tilts)),
        "update_s": [s.seconds for s in policy.solves],
        "failed_solves": policy.failures,
    }
    if pushed:
        t, c = np.array(times), np.array(contacts)
        during = (t >= PUSH_START) & (t < PUSH_START + PUSH_TIME + 0.2)
        before = (t >= PUSH_START - 2.0) & (t < PUSH_START)
        feet = ("LF", "LH", "RF", "RH")
        out["contact_share_before_push"] = dict(
            zip(feet, c[before].mean(0).round(3).tolist(), strict=True)
        )
        out["contact_share_during_push"] = dict(
            zip(feet, c[during].mean(0).round(3).tolist(), strict=True)
        )
    return out


def summarize(name: str, env_id: str, runs: list[dict]) -> dict:
    outs = [r["outcome"] for r in runs]
    times = np.concatenate([r["update_s"] for r in runs])
    row = {
        "task": name,
        "env_id": env_id,
        "episodes": len(runs),
        "success": sum(bool(o["is_success"]) for o in outs),
        "falls": sum(int(o["falls"]) for o in outs),
        "failures": dict(Counter(o["failure"] for o in outs if o["failure"])),
        "max_tilt_deg": round(max(r["max_tilt_deg"] for r in runs), 2),
        "torque_peak": round(max(o["torque_peak"] for o in outs), 2),
        "failed_solves": int(sum(r["failed_solves"] for r in runs)),
        "update_ms": {
            "median": round(1e3 * float(np.median(times)), 2),
            "p95": round(1e3 * float(np.percentile(times, 95)), 2),
        },
    }
    for key in ("trot_share", "tracking_rmse", "final_position_error", "final_yaw_error"):
        vals = [o[key] for o in outs if key in o]
        if vals:
            row[key] = [round(float(v), 4) for v in vals]
    if "takeoff_velocities" in outs[0]:
        row["takeoff_velocities"] = [[round(v, 3) for v in o["takeoff_velocities"]] for o in outs]
        row["apex_heights"] = [[round(v, 4) for v in o["apex_heights"]] for o in outs]
    if "contact_share_during_push" in runs[0]:
        row["contact_share_before_push"] = [r["contact_share_before_push"] for r in runs]
        row["contact_share_during_push"] = [r["contact_share_during_push"] for r in runs]
    return row


def main(quick: bool = False, names: list[str] | None = None, workers: int = 2) -> bool:
    tasks = [t for t in TASKS if not names or t[0] in names]
    jobs = [
        (name, env_id, kwargs, seed)
        for name, env_id, kwargs, seeds, few in tasks
        for seed in range(few if quick else seeds)
    ]
    start = time.perf_counter()
    results: dict[str, list[dict]] = {t[0]: [] for t in tasks}
    with ProcessPoolExecutor(workers) as pool:
        runs = tqdm(pool.map(episode, jobs), total=len(jobs), unit="episode")
        for job, run in zip(jobs, runs, strict=True):
            results[job[0]].append(run)
    rows = [summarize(name, env_id, results[name]) for name, env_id, *_ in tasks]
    load = [round(v, 2) for v in os.getloadavg()]
    for r in rows:
        r["load_average"] = load
        r["wall_s"] = round(time.perf_counter() - start, 1)
    if names and RESULTS.exists():  # a rerun of some tasks keeps the others' rows
        kept = json.loads(RESULTS.read_text())["tasks"]
        fresh = {r["task"]: r for r in rows}
        rows = [fresh.pop(r["task"], r) for r in kept] + list(fresh.values())
    write_json_atomic(RESULTS, {"profile": "nominal", "action_mode": "pd_ff", "tasks": rows})
    for r in rows:
        print(
            f"{r['task']:<30} {r['success']}/{r['episodes']} falls {r['falls']} "
            f"tilt <= {r['max_tilt_deg']} deg, torque <= {r['torque_peak']} N m, "
            f"update {r['update_ms']['median']} ms median"
        )
    return True


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer seeds per task")
    parser.add_argument("--tasks", nargs="*", help="task names to run (default: all)")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    raise SystemExit(0 if main(args.quick, args.tasks, args.workers) else 1)
