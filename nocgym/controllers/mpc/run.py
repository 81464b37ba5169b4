"""``nocgym run mpc ENV_ID``: NMPC episodes with task metrics, solve times and plots."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

import numpy as np

GAINS = {
    "ballbot": [(0, 2, "wheel 1 / roll"), (0, 3, "wheel 1 / pitch"), (0, 0, "wheel 1 / x"),
                (0, 1, "wheel 1 / y")],
    "hexrotor": [(0, 0, "rotor 1 / x"), (0, 2, "rotor 1 / z"), (0, 3, "rotor 1 / roll"),
                 (0, 8, "rotor 1 / vz")],
    "joint": [(0, 0, "force / position"), (0, 1, "force / velocity")],
    "quadruped": [(2, 4, "LF knee / base pitch"), (2, 2, "LF knee / base z"),
                  (0, 3, "LF hip abduction / base roll"), (2, 8, "LF knee / LF knee angle")],
}


def run_episode(env: Any, policy: Any, seed: int, bar: Any = None) -> dict[str, Any]:
    """One episode; returns the outcome, the executed states (with time) and the passes."""
    obs, _ = env.reset(seed=seed)
    policy.reset()
    executed, done, info = [], False, {}
    while not done:
        action = policy.act(obs)
        executed.append(np.append(policy.last_state, policy.last_time))
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
        if bar is not None:
            bar.update(1)
    return {"outcome": info.get("outcome", {}), "executed": np.array(executed), "obs": obs,
            "stats": policy.stats(), "solves": policy.solves}


def _scalars(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_scalars(v, f"{prefix}{k}."))
        elif isinstance(v, bool | int | float | str) or v is None:
            out[prefix + k] = v
    return out


def lag_sweep(env_id: str, profile: str, cost: Any, method: str | None, seed: int,
              horizons: list[float], steps: int = 60) -> dict[float, list[float]]:
    """Update times [s] over the first ``steps`` control steps, per horizon [s]."""
    import gymnasium as gym

    from nocgym.controllers.mpc import MPCPolicy

    out = {}
    for h in horizons:
        env = gym.make(env_id, profile=profile)
        config = MPCPolicy(env, cost=cost).config  # the chosen cost, then this horizon
        config["solver"]["horizon"] = h
        pol = MPCPolicy(env, cost=config, method=method)
        obs, _ = env.reset(seed=seed)
        pol.reset()
        for _ in range(steps):
            obs, _, term, trunc, _ = env.step(pol.act(obs))
            if term or trunc:
                break
        out[h] = [s.seconds for s in pol.solves]
        env.close()
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="nocgym run",
        description="Run a baseline policy on an env: task metrics, solve times and plots.",
    )
    parser.add_argument("policy", choices=["mpc"], help="the NMPC of the thesis")
    parser.add_argument("env_id", help="e.g. nocgym/Hexrotor-Window-v0")
    parser.add_argument("--episodes", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    parser.add_argument("--profile", default="nominal", help="hardware profile")
    parser.add_argument("--cost", help="cost file (TOML) or published cost name")
    parser.add_argument("--method", choices=["ilqr", "gnms"], help="override the cost file")
    parser.add_argument("--out", default="out/mpc", help="folder for plots and summary.json")
    parser.add_argument("--lag-sweep", action="store_true",
                        help="also time updates at horizons 0.5-4 s (policy lag vs horizon)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be >= 1")

    import gymnasium as gym
    from tqdm import tqdm

    import nocgym
    from nocgym.controllers.mpc import MPCPolicy, plots
    from nocgym.io import write_json_atomic
    from nocgym.specs import QuadrupedNominalModel

    if args.env_id not in nocgym.ENVS:
        parser.error(f"unknown env id {args.env_id!r}; known: {', '.join(sorted(nocgym.ENVS))}")
    try:
        env = gym.make(args.env_id, profile=args.profile)
        if isinstance(env.unwrapped.nominal_model(), QuadrupedNominalModel):  # pd_ff
            env.close()
            env = gym.make(args.env_id, profile=args.profile, action_mode="pd_ff")
        policy = MPCPolicy(env, cost=args.cost, method=args.method, record=True)
    except ValueError as e:
        parser.error(str(e))
    base = env.unwrapped
    steps = args.episodes * nocgym.ENVS[args.env_id].max_episode_steps
    out = Path(args.out) / args.env_id.split("/")[-1]
    episodes = []
    with tqdm(total=steps, disable=args.quiet, desc=args.env_id, unit="step") as bar:
        for i in range(args.episodes):
            episodes.append(run_episode(env, policy, args.seed + i, bar))
    print(f"{args.env_id}, profile {args.profile}, {policy.method}, "
          f"horizon {policy.horizon * policy.node_dt:g} s at {policy.node_dt * 1e3:g} ms nodes")
    for i, ep in enumerate(episodes):
        o = _scalars(ep["outcome"])
        keys = [k for k in o if k not in ("success",)]
        shown = ", ".join(f"{k}={_fmt(o[k])}" for k in keys)
        print(f"  seed {args.seed + i}: {shown}")
    times = np.concatenate([[s.seconds for s in ep["solves"]] for ep in episodes])
    its = np.concatenate([[s.iterations for s in ep["solves"]] for ep in episodes])
    fails = sum(ep["stats"]["failures"] for ep in episodes)
    print(f"  updates: {len(times)}, time median {1e3 * np.median(times):.2f} ms, "
          f"p95 {1e3 * np.percentile(times, 95):.2f} ms, max {1e3 * times.max():.2f} ms, "
          f"iterations {its.mean():.2f}, failed solves {fails}")
    success = sum(bool(ep["outcome"].get("is_success")) for ep in episodes)
    print(f"  success {success}/{len(episodes)}")

    model = policy.task.model.name
    first = episodes[0]
    figs = [plots.plans(out / "plans.png", model, first["solves"], first["executed"],
                        title=f"{args.env_id}: predicted and executed paths"),
            plots.gains(out / "gains.png", first["solves"], GAINS.get(model, []))]
    per_h = None
    if args.lag_sweep:
        per_h = lag_sweep(args.env_id, args.profile, args.cost, args.method, args.seed,
                          [0.5, 1.0, 2.0, 3.0, 4.0])
    figs.append(plots.solve_times(out / "solve_times.png", first["solves"], per_h))
    passes = [ep["outcome"]["pass"] for ep in episodes if ep["outcome"].get("pass")]
    if passes and "window_position" in base.obs_layout.names():
        L, obs = base.obs_layout, episodes[-1]["obs"]
        qw, qx = obs[L["window_quat"].slice][:2]
        figs.append(plots.window_passes(out / "window_passes.png", passes,
                                        obs[L["window_position"].slice],
                                        2 * math.atan2(qx, qw), tuple(obs[L["window_size"].slice])))
    summary = {
        "env_id": args.env_id, "profile": args.profile, "method": policy.method,
        "cost": policy.config, "success": success, "episodes": len(episodes),
        "outcomes": [_scalars(ep["outcome"]) for ep in episodes],
        "update_time": {"median": float(np.median(times)), "p95": float(np.percentile(times, 95)),
                        "max": float(times.max())},
        "iterations_mean": float(its.mean()), "failed_solves": int(fails),
        "policy_lag_vs_horizon": {str(h): float(np.median(v)) for h, v in (per_h or {}).items()},
    }
    write_json_atomic(out / "summary.json", summary)
    print("  plots: " + ", ".join(str(f) for f in figs) + f"; summary: {out / 'summary.json'}")
    env.close()
    return 0


def _fmt(v: Any) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)
