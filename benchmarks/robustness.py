"""Robustness curves: success rate vs added actuation delay and vs actuator bandwidth.

Paper VI's experiment for every policy of a row: the ``nominal`` hardware with one
actuator parameter swept, everything else as published. ``delay`` sets the actuator's
pure delay (0-10 ms); ``bandwidth`` its closed-loop bandwidth [rad/s] (``wn`` of a
second-order force loop, ``1 / tau`` of a first-order lag) at the nominal delay.

    python -m benchmarks.robustness                       # the joint, 10 seeds per point
    python -m benchmarks.robustness --env nocgym/Ballbot-Balance-v0 --seeds 5 --jobs 2

Policies: the reference controller, the NMPC, and the shipped PPO policies trained under
``nominal`` and under ``ideal`` (suite seed s runs training seed s mod 3), those whose
files exist. Results go to ``benchmarks/results/robustness-<env>.json`` (success rate
with its 95 % bootstrap interval over seeds, per policy and swept value, with the
command, wall time and load) and the figure to ``leaderboards/figures/``.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
RESULTS = Path(__file__).parent / "results"
FIGURES = ROOT / "leaderboards" / "figures"
DELAYS_MS = (0.0, 1.0, 2.0, 3.0, 5.0, 7.0, 10.0)
BANDWIDTHS = (1600.0, 800.0, 400.0, 200.0, 100.0, 50.0)  # rad/s
PPO = "leaderboards/policies/ppo/{profile}/seed{{training_seed}}/{{env}}.zip"


def policy_specs(env_id: str) -> list[Any]:
    """The rows of the curves: those that can run on ``env_id`` here."""
    from nocgym.bench.policy import PolicySpec

    specs = [
        PolicySpec(name="reference", kind="reference"),
        PolicySpec(name="mpc", kind="class", target="nocgym.controllers.mpc:MPCPolicy"),
    ]
    for name, profile in (("ppo", "nominal"), ("ppo-ideal", "ideal")):
        spec = PolicySpec(
            name=name,
            kind="sb3",
            path=str(ROOT / PPO.format(profile=profile)),
            training_seeds=(0, 1, 2),
            skip_missing=True,
        )
        if spec.applies_to(env_id):
            specs.append(spec)
    return specs


def profile_for(env_id: str, sweep: str, value: float) -> dict[str, Any]:
    """The ``nominal`` profile of ``env_id`` with one actuator parameter set."""
    import gymnasium as gym

    import nocgym  # noqa: F401

    if sweep == "delay":
        return {"extends": "nominal", "actuator": {"delay": value / 1000.0}}
    env = gym.make(env_id)
    kind = env.unwrapped.profile.actuator_default.type
    env.close()
    if kind in ("second_order", "series_elastic"):
        return {"extends": "nominal", "actuator": {"wn": value}}
    if kind == "first_order":
        return {"extends": "nominal", "actuator": {"tau_rise": 1 / value, "tau_fall": 1 / value}}
    raise ValueError(f"{env_id}: a {kind} actuator has no bandwidth to sweep")


def _episode(job: tuple) -> dict[str, Any]:
    import gymnasium as gym

    import nocgym  # noqa: F401
    from nocgym.bench.episode import run_episode

    env_id, spec, sweep, value, seed = job
    env = gym.make(env_id, profile=profile_for(env_id, sweep, value), **spec.env_kwargs)
    try:
        policy = spec.build(env, env_id, seed)
        body = run_episode(env, policy, 1000 + seed)
    finally:
        env.close()
    return {
        "policy": spec.name,
        "sweep": sweep,
        "value": value,
        "seed": seed,
        "training_seed": policy.identity.get("training_seed"),
        "is_success": bool(body["is_success"]),
        "failure": body["failure"],
        "error": body["error"],
    }


def summarize(episodes: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Success rate per (policy, sweep, value), with its bootstrap interval over seeds."""
    from nocgym.bench.metrics import estimate

    groups: dict[tuple, list[dict[str, Any]]] = {}
    for e in episodes:
        groups.setdefault((e["policy"], e["sweep"], e["value"]), []).append(e)
    rows = []
    for (policy, sweep, value), group in sorted(groups.items()):
        rate = estimate([float(e["is_success"]) for e in group])
        failures = sorted({e["failure"] for e in group if e["failure"]})
        rows.append(
            {
                "policy": policy,
                "sweep": sweep,
                "value": value,
                "success": rate.as_dict(),
                "failures": failures,
            }
        )
    return rows


def plot(env_id: str, rows: list[dict[str, Any]], path: Path) -> Path:
    """Two panels (delay, bandwidth) of success rate per policy with its interval.
    ``python -m benchmarks.robustness --replot`` draws them again from the results."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from nocgym.bench.figures import FONT, _save

    plt.rcParams.update({"font.size": FONT})
    fig, axes = plt.subplots(1, 2, figsize=(9.2, 3.2), sharey=True)
    units = {"delay": "actuator delay [ms]", "bandwidth": "actuator bandwidth [rad/s]"}
    policies = list(dict.fromkeys(r["policy"] for r in rows))
    for ax, sweep in zip(axes, ("delay", "bandwidth"), strict=True):
        for k, policy in enumerate(policies):
            pts = [r for r in rows if r["policy"] == policy and r["sweep"] == sweep]
            if not pts:
                continue
            x = [r["value"] for r in pts]
            y = [r["success"]["value"] for r in pts]
            lo = [r["success"]["value"] - r["success"]["low"] for r in pts]
            hi = [r["success"]["high"] - r["success"]["value"] for r in pts]
            ax.errorbar(  # markers shrink and lines differ, so curves on top of each other show
                x,
                y,
                yerr=[lo, hi],
                marker="osD^v"[k % 5],
                markersize=8 - 1.5 * (k % 4),
                linestyle=("-", "--", ":", "-.")[k % 4],
                capsize=2,
                label=policy,
            )
        if sweep == "bandwidth":
            ax.set_xscale("log")
            ax.invert_xaxis()  # worse hardware to the right, as for the delay
        ax.set_xlabel(units[sweep])
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("success rate")
    axes[1].legend(loc="center left", bbox_to_anchor=(1.02, 0.5))  # off the curves
    fig.suptitle(f"{env_id}: nominal hardware with one actuator parameter swept")
    fig.tight_layout()
    return _save(fig, path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default="nocgym/Joint-v0")
    parser.add_argument("--seeds", type=int, default=10, help="episodes per point")
    parser.add_argument("--jobs", type=int, default=2, help="episodes at a time")
    parser.add_argument("--out", type=Path, default=None, help="results file")
    parser.add_argument("--figure", type=Path, default=None, help="figure file (PNG)")
    parser.add_argument(
        "--replot", action="store_true", help="only draw the figure again from the results file"
    )
    args = parser.parse_args(argv)
    if args.seeds < 1 or args.jobs < 1:
        parser.error("--seeds and --jobs must be >= 1")
    from tqdm import tqdm

    from nocgym.io import write_json_atomic

    name = args.env.split("/")[-1]
    out = args.out or RESULTS / f"robustness-{name}.json"
    if args.replot:
        import json

        if not out.is_file():
            parser.error(f"--replot: {out} does not exist (run the sweep first)")
        figure = plot(
            args.env,
            json.loads(out.read_text())["rows"],
            args.figure or FIGURES / f"robustness-{name}.png",
        )
        print(f"wrote {figure}")
        return 0
    specs = policy_specs(args.env)
    jobs = [
        (args.env, spec, sweep, value, seed)
        for spec in specs
        for sweep, values in (("delay", DELAYS_MS), ("bandwidth", BANDWIDTHS))
        for value in values
        for seed in range(args.seeds)
    ]
    started, load = time.time(), os.getloadavg()
    with ProcessPoolExecutor(args.jobs) as pool:
        episodes = list(tqdm(pool.map(_episode, jobs, chunksize=4), total=len(jobs)))
    rows = summarize(episodes)
    import nocgym

    write_json_atomic(
        out,
        {
            "command": "python -m benchmarks.robustness " + " ".join(argv or sys.argv[1:]),
            "env_id": args.env,
            "nocgym": nocgym.__version__,
            "machine": {"cpu": platform.machine(), "cores": os.cpu_count()},
            "wall_seconds": round(time.time() - started, 1),
            "loadavg_start": [round(x, 2) for x in load],
            "loadavg_end": [round(x, 2) for x in os.getloadavg()],
            "delays_ms": list(DELAYS_MS),
            "bandwidths": list(BANDWIDTHS),
            "rows": rows,
            "episodes": episodes,
        },
    )
    figure = plot(args.env, rows, args.figure or FIGURES / f"robustness-{name}.png")
    for r in rows:
        s = r["success"]
        print(
            f"{r['policy']:>10} {r['sweep']:>9} {r['value']:>7g}: {s['value']:.0%} "
            f"[{s['low']:.0%}, {s['high']:.0%}] {', '.join(r['failures'])}"
        )
    print(f"wrote {out} and {figure}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
