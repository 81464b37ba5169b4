"""``MPCPolicy`` after one bad observation: does the episode still succeed?

``python -m benchmarks.mpc_bad_observation`` runs the published NMPC on Hexrotor-Hover,
HyQ-Stand and Ballbot-Balance (``nominal`` profile, quadruped in ``pd_ff``), seeds 0-4,
and replaces the observation of control step 50 by one whose entries are all NaN
(``--value 1e300`` for an absurd one instead). Each episode runs to its end; a row per
env gives the successes, the failed solves and the fallback steps, and whether any action
was non-finite or any call raised. Records go to
``benchmarks/results/mpc_bad_observation.json`` with the command.

``--worst`` instead times ``act()`` with the worst parameters the cost validation
accepts (``nocgym.controllers.mpc.config``: the most integrator steps over the horizon,
every iteration allowed, zero tolerance, the longest prediction, one thread) on one env
of every robot: the first update, a warm-started one and the update after a NaN
observation. Records go to ``benchmarks/results/mpc_worst_act.json``.
"""

from __future__ import annotations

import argparse
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

RESULTS = Path(__file__).parent / "results" / "mpc_bad_observation.json"
WORST_RESULTS = Path(__file__).parent / "results" / "mpc_worst_act.json"
WORST_ENVS = {
    "nocgym/Joint-v0": {},
    "nocgym/Hexrotor-Hover-v0": {},
    "nocgym/Ballbot-Balance-v0": {},
    "nocgym/HyQ-Stand-v0": {"action_mode": "pd_ff"},
    "nocgym/ANYmal-Stand-v0": {"action_mode": "pd_ff"},
}
ENVS = {
    "nocgym/Hexrotor-Hover-v0": {},
    "nocgym/HyQ-Stand-v0": {"action_mode": "pd_ff"},
    "nocgym/Ballbot-Balance-v0": {},
}


def episode(job: tuple[str, int, int, float]) -> dict[str, Any]:
    env_id, seed, bad_step, value = job
    import gymnasium as gym
    import numpy as np

    from nocgym.controllers.mpc import MPCPolicy

    env = gym.make(env_id, profile="nominal", **ENVS[env_id])
    policy = MPCPolicy(env)
    obs, _ = env.reset(seed=seed)
    policy.reset()
    start = time.perf_counter()
    done, info, step, nonfinite, error = False, {}, 0, 0, ""
    while not done:
        if step == bad_step:
            obs = np.full_like(obs, value)
        try:
            action = policy.act(obs)
        except Exception as e:  # what is measured
            error = f"{type(e).__name__}: {e}"
            break
        if not np.isfinite(action).all():
            nonfinite += 1
            action = np.nan_to_num(action)
        obs, _, term, trunc, info = env.step(action)
        done = term or trunc
        step += 1
    env.close()
    out = info.get("outcome", {}) if not error else {}
    stats = policy.stats()
    return {
        "env_id": env_id,
        "seed": seed,
        "steps": step,
        "success": bool(out.get("is_success")) and not error,
        "failure": error or out.get("failure", ""),
        "nonfinite_actions": nonfinite,
        "failed_solves": int(stats["failures"]),
        "solves": int(stats["solves"]),
        "fallback_steps": int(stats["fallback_steps"]),
        "wall_s": round(time.perf_counter() - start, 2),
    }


def worst_cost(published: dict[str, Any]) -> dict[str, Any]:
    """The accepted solver settings that make one update cost the most, at the
    published node step (the update interval stays a whole number of nodes)."""
    from nocgym.controllers.mpc import config as C

    s = published["solver"]
    dt, sub = float(s["dt"]), int(s["substeps"])
    nodes = min(C.MAX_NODES, C.MAX_STEPS // sub)
    sub = min(C.MAX_SUBSTEPS, C.MAX_STEPS // nodes)
    out = {
        "dt": dt,
        "horizon": nodes * dt,
        "substeps": sub,
        "max_iterations": C.MAX_ITERATIONS,
        "tolerance": 0.0,
        "predict_lag": nodes * dt,
    }
    if "threads" in s:
        out["threads"] = 1
    return {"solver": out}


def worst(env_id: str) -> dict[str, Any]:
    import gymnasium as gym
    import numpy as np

    from nocgym.controllers.mpc import MPCPolicy

    env = gym.make(env_id, **WORST_ENVS[env_id])
    cost = worst_cost(MPCPolicy(env).config)
    policy = MPCPolicy(env, cost=cost)
    obs, _ = env.reset(seed=0)
    policy.reset()
    times = []
    for step in range(4 * policy.resolve_every):
        if step == 2 * policy.resolve_every - 1:
            obs = np.full_like(obs, np.nan)
        start = time.perf_counter()
        action = policy.act(obs)
        times.append(time.perf_counter() - start)
        obs, *_ = env.step(action)
    env.close()
    return {
        "env_id": env_id,
        "solver": cost["solver"],
        "act_s": [round(t, 4) for t in times],
        "act_max_s": round(max(times), 3),
        "iterations": [s.iterations for s in policy.solves],
        "statuses": [s.status for s in policy.solves],
        "finite_actions": bool(np.isfinite(action).all()),
    }


def main_worst(args: argparse.Namespace, argv: list[str] | None) -> int:
    from nocgym.io import write_json_atomic

    start = time.perf_counter()
    rows = []
    for env_id in WORST_ENVS:  # one at a time: these are timings
        row = worst(env_id)
        rows.append(row)
        print(f"{env_id:<28} act max {row['act_max_s']:.3f} s  iterations {row['iterations']}",
              flush=True)
    write_json_atomic(WORST_RESULTS if args.out == str(RESULTS) else args.out, {
        "command": "nice -n 10 .venv/bin/python -m benchmarks.mpc_bad_observation "
        + " ".join(sys.argv[1:] if argv is None else argv),
        "rows": rows,
        "wall_s": round(time.perf_counter() - start, 1),
    })
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.mpc_bad_observation",
                                description=__doc__)
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--step", type=int, default=50, help="control step of the bad observation")
    p.add_argument("--value", type=float, default=float("nan"), help="its entries")
    p.add_argument("--envs", default=",".join(ENVS))
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--out", default=str(RESULTS))
    p.add_argument("--worst", action="store_true",
                   help="time act() with the worst accepted cost parameters instead")
    args = p.parse_args(argv)
    if args.worst:
        return main_worst(args, argv)
    from nocgym.io import write_json_atomic

    work = [(e, s, args.step, args.value) for e in args.envs.split(",")
            for s in range(args.seeds)]
    start = time.perf_counter()
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs) as pool:
            done = list(pool.map(episode, work))
    else:
        done = [episode(w) for w in work]
    rows = []
    for env_id in args.envs.split(","):
        eps = [d for d in done if d["env_id"] == env_id]
        row = {
            "env_id": env_id,
            "episodes": len(eps),
            "success": sum(e["success"] for e in eps),
            "failed_seeds": [e["seed"] for e in eps if not e["success"]],
            "failures": sorted({e["failure"] for e in eps if e["failure"]}),
            "nonfinite_actions": sum(e["nonfinite_actions"] for e in eps),
            "failed_solves": sum(e["failed_solves"] for e in eps),
            "solves": sum(e["solves"] for e in eps),
            "fallback_steps": sum(e["fallback_steps"] for e in eps),
        }
        rows.append(row)
        print(f"{env_id:<28} success {row['success']}/{row['episodes']}  failed solves "
              f"{row['failed_solves']}/{row['solves']}  non-finite actions "
              f"{row['nonfinite_actions']}  {row['failures']}", flush=True)
    write_json_atomic(args.out, {
        "command": "nice -n 10 .venv/bin/python -m benchmarks.mpc_bad_observation "
        + " ".join(sys.argv[1:] if argv is None else argv),
        "bad_step": args.step,
        "value": repr(args.value),
        "profile": "nominal",
        "rows": rows,
        "episodes": done,
        "wall_s": round(time.perf_counter() - start, 1),
    })
    return 0 if all(r["success"] == r["episodes"] for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
