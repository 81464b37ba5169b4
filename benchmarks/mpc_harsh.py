"""The NMPC policy under the ``harsh`` hardware profile, seeds 0-9, and what breaks it.

``python -m benchmarks.mpc_harsh`` runs ``MPCPolicy`` with its published costs on the
hexrotor and ballbot tasks in ``harsh`` (the acceptance table); ``--ablation`` also runs
every element of ``harsh`` alone on top of ``nominal`` (and ``harsh`` without it), with
the plain costs (``--cost plain``: the MPC that knows nothing of the hardware) or the
published ones, so that each cause has its own success count; ``--set JSON`` adds cost
overrides (``'{"hardware": {"drive_pd": false}}'`` for the quadrupeds' drive option).
``--jobs 2`` runs two episodes at a time. Records go to
``benchmarks/results/mpc_harsh.json`` with the command.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import sys
import time
import tomllib
from concurrent.futures import ProcessPoolExecutor
from importlib import resources
from pathlib import Path
from typing import Any

from benchmarks.nmpc_flight import THESIS_COST
from nocgym.sim.profile import _merge as merge_tables  # tables merged key by key, copied

RESULTS = Path(__file__).parent / "results" / "mpc_harsh.json"
HEXROTOR = [
    "nocgym/Hexrotor-Hover-v0",
    "nocgym/Hexrotor-GoTo-v0",
    "nocgym/Hexrotor-Window-v0",
    "nocgym/Hexrotor-TwoWindow-v0",
]
BALLBOT = ["nocgym/Ballbot-Balance-v0", "nocgym/Ballbot-GoTo-v0", "nocgym/Ballbot-Joystick-v0"]
QUADRUPED = ["nocgym/HyQ-Trot-v0", "nocgym/ANYmal-Trot-v0"]  # the MPC sends pd_ff
JOINTS = [f"{leg}_{joint}" for leg in ("LF", "LH", "RF", "RH") for joint in ("HAA", "HFE", "KFE")]
# Cost overrides of the MPC that knows nothing of the hardware (the costs before the
# ``[hardware]`` options): no rotor lag states, no delay compensation, no disturbance
# estimate, the hexrotor's symplectic Euler.
PLAIN = {
    "hexrotor": THESIS_COST,
    "ballbot": {"hardware": {"delay": False, "actuator_lag": False, "disturbance": False}},
}

# The elements of each robot's ``harsh`` preset, as (name, keys of the harsh table):
# sensors by name, the actuator's lag and its delay apart.
ELEMENTS = {
    "hexrotor": [
        ("rotor lag", ["actuator"]),
        ("command delay", ["setpoint_delay"]),
        ("mocap link", ["sensors.mocap_position", "sensors.mocap_quat"]),
        ("gyro noise", ["sensors.gyro"]),
        ("wind", ["wind"]),
        ("mass/inertia mismatch", ["randomize"]),
    ],
    "ballbot": [
        ("torque lag", ["actuator.tau_rise", "actuator.tau_fall"]),
        ("torque delay", ["actuator.delay", "setpoint_delay"]),
        ("IMU noise and delay", ["sensors.gyro", "sensors.accel"]),
        ("encoders", [f"sensors.wheel{i}_{k}" for i in (1, 2, 3) for k in ("angle", "speed")]),
        ("mass/inertia/friction mismatch", ["randomize"]),
        ("pushes", ["pushes"]),
    ],
}
ELEMENTS["hyq"] = ELEMENTS["anymal"] = [
    ("drive loop and delay", ["actuator", "setpoint_delay"]),
    ("IMU", ["sensors.imu_gyro", "sensors.imu_accel"]),
    ("base estimate", [f"sensors.base_{k}" for k in ("pos", "quat", "linvel", "angvel")]),
    ("joint sensors", [f"sensors.{j}_{k}" for j in JOINTS for k in ("pos", "vel", "torque")]),
    ("mass/inertia/friction mismatch", ["randomize"]),
    ("pushes", ["pushes"]),
]


def harsh_table(robot: str) -> dict[str, Any]:
    text = resources.files("nocgym.envs.profiles").joinpath(f"{robot}.toml").read_text()
    return tomllib.loads(text)["harsh"]


def _get(table: dict[str, Any], dotted: str) -> Any:
    for part in dotted.split("."):
        table = table[part]
    return table


def _put(table: dict[str, Any], dotted: str, value: Any) -> None:
    *head, last = dotted.split(".")
    for part in head:
        table = table.setdefault(part, {})
    table[last] = copy.deepcopy(value)


def element_profiles(robot: str) -> dict[str, Any]:
    """``nominal + X`` for every harsh element X, as profile tables."""
    harsh = harsh_table(robot)
    out = {}
    for name, keys in ELEMENTS[robot]:
        table: dict[str, Any] = {"extends": "nominal"}
        for key in keys:
            try:
                _put(table, key, _get(harsh, key))
            except KeyError:  # not in this robot's harsh preset
                continue
        if len(table) > 1:
            out[f"nominal + {name}"] = table
    return out


def _robot(env_id: str) -> str:
    for robot in ("hexrotor", "ballbot", "hyq", "anymal"):
        if robot in env_id.lower():
            return robot
    raise ValueError(f"no harsh-profile ablation for {env_id}")


# -- episodes in worker processes ---------------------------------------------------------
_CACHE: dict[str, Any] = {}


def _episode(job: tuple[str, str, Any, Any, int]) -> dict[str, Any]:
    env_id, label, profile, cost, seed = job
    import gymnasium as gym

    from nocgym.controllers.mpc import MPCPolicy
    from nocgym.controllers.mpc.run import run_episode

    key = repr((env_id, label, cost))
    if key not in _CACHE:
        for old in _CACHE.values():
            old[0].close()
        _CACHE.clear()
        quadruped = _robot(env_id) in ("hyq", "anymal")
        env = gym.make(env_id, profile=profile, **({"action_mode": "pd_ff"} if quadruped else {}))
        _CACHE[key] = (env, MPCPolicy(env, cost=cost))
    env, policy = _CACHE[key]
    start = time.perf_counter()
    ep = run_episode(env, policy, seed)
    out = ep["outcome"]
    return {
        "seed": seed,
        "success": bool(out.get("is_success")),
        "failure": out.get("failure", ""),
        "outcome": {k: v for k, v in out.items() if isinstance(v, int | float | str | bool)},
        "update_s": [s.seconds for s in ep["solves"]],
        "failed_solves": int(ep["stats"]["failures"]),
        "fallback_steps": int(ep["stats"]["fallback_steps"]),
        "wall_s": time.perf_counter() - start,
    }


def run_cases(cases: list[tuple[str, str, Any, Any]], seeds: list[int], jobs: int) -> list[dict]:
    """Every (env id, label, profile, cost) case over ``seeds``; a row per case."""
    import numpy as np

    work = [(*case, seed) for case in cases for seed in seeds]
    if jobs > 1:
        with ProcessPoolExecutor(jobs) as pool:
            done = list(pool.map(_episode, work, chunksize=len(seeds)))
    else:
        done = [_episode(w) for w in work]
    rows = []
    for i, (env_id, label, _profile, cost) in enumerate(cases):
        eps = done[i * len(seeds) : (i + 1) * len(seeds)]
        fails: dict[str, int] = {}
        for e in eps:
            if e["failure"]:
                fails[e["failure"]] = fails.get(e["failure"], 0) + 1
        times = np.concatenate([e["update_s"] for e in eps])
        row = {
            "env_id": env_id,
            "profile": label,
            "cost": "published" if cost is None else cost,
            "episodes": len(eps),
            "success": sum(e["success"] for e in eps),
            "failures": fails,
            "failed_seeds": [e["seed"] for e in eps if not e["success"]],
            "failed_solves": sum(e["failed_solves"] for e in eps),
            "fallback_steps": sum(e["fallback_steps"] for e in eps),
            "update_ms": {
                "median": round(1e3 * float(np.median(times)), 3),
                "p95": round(1e3 * float(np.percentile(times, 95)), 3),
            },
        }
        for key in ("position_rms", "final_position_error", "tracking_rmse", "offset_error"):
            vals = [e["outcome"][key] for e in eps if key in e["outcome"]]
            if vals:
                row[key] = {"max": round(float(max(vals)), 4),
                            "mean": round(float(np.mean(vals)), 4)}
        rows.append(row)
        print(f"{env_id:<30} {label:<36} {row['cost'] if cost is None else 'custom':<9} "
              f"{row['success']}/{row['episodes']} {fails}", flush=True)
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.mpc_harsh", description=__doc__)
    p.add_argument("--seeds", type=int, default=10)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--robots", default="hexrotor,ballbot", help="of hexrotor,ballbot,hyq,anymal")
    p.add_argument("--envs", default="", help="comma-separated env ids (default: all)")
    p.add_argument("--ablation", action="store_true",
                   help="also nominal + each harsh element, and harsh and nominal")
    p.add_argument("--cost", choices=["published", "plain"], default="published")
    p.add_argument("--set", default="", metavar="JSON",
                   help="cost overrides on top of --cost, as JSON: "
                   '\'{"hardware": {"drive_pd": false}}\'')
    p.add_argument("--profile", default="harsh", help="the profile of the main rows")
    p.add_argument("--out", default=str(RESULTS))
    args = p.parse_args(argv)
    from nocgym.io import write_json_atomic

    robots = args.robots.split(",")
    envs = [e for e in HEXROTOR + BALLBOT + QUADRUPED if _robot(e) in robots]
    if args.envs:
        unknown = sorted(set(args.envs.split(",")) - set(envs))
        if unknown:
            p.error(f"--envs: not among the tasks of --robots {args.robots}: {', '.join(unknown)}"
                    f" (they are {', '.join(envs)})")
        envs = [e for e in envs if e in args.envs.split(",")]
    cases = []
    for env_id in envs:
        cost = PLAIN.get(_robot(env_id)) if args.cost == "plain" else None
        if args.set:
            cost = merge_tables(cost or {}, json.loads(args.set))
        cases.append((env_id, args.profile, args.profile, cost))
        if args.ablation:
            cases.append((env_id, "nominal", "nominal", cost))
            for label, table in element_profiles(_robot(env_id)).items():
                cases.append((env_id, label, table, cost))
    seeds = list(range(args.seeds))
    start = time.perf_counter()
    rows = run_cases(cases, seeds, args.jobs)
    command = "nice -n 10 .venv/bin/python -m benchmarks.mpc_harsh " + " ".join(
        argv if argv is not None else sys.argv[1:])
    for row in rows:
        row["command"] = command.strip()
    # Rows of other runs (other robots, the ablation) stay; the same case is replaced.
    out = Path(args.out)
    old = json.loads(out.read_text())["rows"] if out.exists() else []
    key = lambda r: (r["env_id"], r["profile"], json.dumps(r["cost"], sort_keys=True))  # noqa: E731
    new = {key(r) for r in rows}
    record = {
        "seeds": seeds,
        "load_average": [round(v, 2) for v in os.getloadavg()],
        "wall_s": round(time.perf_counter() - start, 1),
        "rows": [r for r in old if key(r) not in new] + rows,
    }
    write_json_atomic(out, record)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
