"""Whole-body quadruped NMPC update rate with the thesis's settings (Paper IV), and the
crocoddyl FDDP peer side by side.

Settings: 500 ms horizon, 4 ms nodes (125), 1 ms symplectic Euler substeps, the explicit
contact model, previous-solution warm start, one iteration per update, the sensitivities
and cost on 2 threads. The problem is the one ``MPCPolicy`` solves while trotting in
place in the env (the published trot cost with the node spacing set to 4 ms): the
policy runs the episode and every update is timed, for iLQR and for GNMS (one real-time
iteration: the feedback phase, then the preparation phase for the next update).

Reported per robot, method and linearization (``substep``: the model's derivatives at
every 1 ms substep, chained exactly; ``node``: once per node, carried over its substeps):
the update time as a user gets it, the whole ``act`` call from observation to action
(for GNMS including the preparation of the next update that follows the action), Python
included, with its median and p95; the rate from it; the compiled solver's part; and
the split of the solver time into rollout, sensitivities (linearization and cost
quadratization), backward sweep and line search, as Fig. 3.8. On 2 threads the sweep
overlaps the sensitivities (``backward`` is the sweeping thread's share of that pass).
Each robot also gets one GNMS row at the thesis's GNMS discretization: 6 ms nodes (83),
still in 1 ms steps.

The peer: crocoddyl's FDDP on its ANYmal walking example with about 125 nodes and 2
threads, one iteration, run in its own virtual environment (``crocoddyl_peer``); ours:
one iLQR and one GNMS iteration on ANYmal at 125 nodes with the thesis's 4 substeps (the
updates above). Crocoddyl integrates each node in one Euler step of rigid-contact
dynamics; our contact model is stiff enough that one 4 ms symplectic Euler step per node
diverges, so the comparison is at 4 model evaluations per node against its one.

``python -m benchmarks.nmpc_quadruped [--quick] [--no-peer]``.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import nocgym  # noqa: F401  (registers the envs)
from benchmarks.nmpc_flight import machine
from nocgym.controllers.mpc import MPCPolicy
from nocgym.controllers.ocp import LINEARIZATIONS
from nocgym.io import write_json_atomic

RESULTS = Path(__file__).parent / "results" / "nmpc_quadruped.json"
ENVS = {"hyq": "nocgym/HyQ-Trot-v0", "anymal": "nocgym/ANYmal-Trot-v0"}
NODE_DT, SUBSTEPS, HORIZON = 0.004, 4, 0.5
PHASES = ("rollout", "sensitivities", "backward", "line_search", "feedback")


# The thesis's GNMS ran at a coarser control discretization (6 ms, Paper IV, Fig. 3.34), with
# the same 1 ms integration steps: measured beside the 4 ms rows.
GNMS_COARSE_DT, GNMS_COARSE_SUBSTEPS = 0.006, 6


def settings(
    robot: str,
    method: str,
    linearization: str,
    substeps: int = SUBSTEPS,
    node_dt: float = NODE_DT,
) -> dict:
    # Updates a whole number of nodes apart (MPCPolicy checks it): at 4 ms nodes HyQ every
    # control step (4 ms) and ANYmal every 8 control steps of 2.5 ms (5 nodes); at 6 ms
    # nodes, every 3 (2 nodes) and 12 (5 nodes).
    every = {
        ("hyq", NODE_DT): 1,
        ("anymal", NODE_DT): 8,
        ("hyq", GNMS_COARSE_DT): 3,
        ("anymal", GNMS_COARSE_DT): 12,
    }[(robot, node_dt)]
    return {
        "solver": {
            "method": method,
            "horizon": HORIZON,
            "dt": node_dt,
            "substeps": substeps,
            "linearization": linearization,
            "resolve_every": every,
            "max_iterations": 1,
            "threads": 2,
        }
    }


def measure(
    robot: str,
    method: str,
    linearization: str,
    seconds: float,
    node_dt: float = NODE_DT,
    substeps: int = SUBSTEPS,
) -> dict:
    """Runs the policy ``seconds`` of trotting in place and times every update: the whole
    ``act`` call from the observation to the action (and, for GNMS, the preparation of
    the next update that follows it), Python included, and the compiled solver's part."""
    env = gym.make(ENVS[robot], action_mode="pd_ff", trot_command=(0, 0, 0), duration=seconds)
    policy = MPCPolicy(env, cost=settings(robot, method, linearization, substeps, node_dt))
    obs, _ = env.reset(seed=0)
    policy.reset()
    done, acts = False, []
    while not done:
        solves = len(policy.solves)
        start = time.perf_counter()
        action = policy.act(obs)
        if len(policy.solves) > solves:
            acts.append(time.perf_counter() - start)
        obs, _, terminated, truncated, _ = env.step(action)
        done = terminated or truncated
    env.close()
    solves, acts = policy.solves[5:], np.array(acts[5:])  # past the first, cold plans
    phase = {p: np.array([s.phase.get(p, 0.0) for s in solves]) for p in PHASES}
    prep = np.array([s.phase.get("preparation", 0.0) for s in solves])
    solver = sum(phase.values()) + prep  # the compiled solver's own time per update
    row = {
        "robot": robot,
        "method": method,
        "linearization": linearization,
        "nodes": policy.horizon,
        "node_dt_s": node_dt,
        "substeps": substeps,
        "updates": len(solves),
        "policy_update_ms": _stats(acts),
        "rate_hz": round(1.0 / float(np.median(acts)), 1),
        "solver_ms": _stats(solver),
        "split_ms": {p: round(1e3 * float(np.median(v)), 3) for p, v in phase.items()},
        "failed_solves": policy.failures,
    }
    if method == "gnms":
        row["split_ms"]["preparation"] = round(1e3 * float(np.median(prep)), 3)
        row["feedback_phase_ms"] = _stats(phase["feedback"])
    total = sum(row["split_ms"].values())
    row["split_share"] = {k: round(v / total, 3) for k, v in row["split_ms"].items() if total}
    return row


def _stats(v: np.ndarray) -> dict:
    return {
        "median": round(1e3 * float(np.median(v)), 3),
        "p95": round(1e3 * float(np.percentile(v, 95)), 3),
    }


def main(quick: bool = False, peer: bool = True) -> bool:
    seconds = 0.5 if quick else 3.0
    rows = []
    for robot in ENVS:
        for method in ("ilqr", "gnms"):
            for linearization in LINEARIZATIONS:
                rows.append(measure(robot, method, linearization, seconds))
        rows.append(measure(robot, "gnms", "node", seconds, GNMS_COARSE_DT, GNMS_COARSE_SUBSTEPS))
    for row in rows:
        print(
            f"{row['robot']:<7} {row['method']:<5} {row['linearization']:<7} "
            f"{1e3 * row['node_dt_s']:g} ms nodes: update "
            f"{row['policy_update_ms']['median']} ms median ({row['rate_hz']} Hz), "
            f"solver {row['solver_ms']['median']} ms, split {row['split_ms']}"
        )
    out = {
        "settings": {
            "horizon_s": HORIZON,
            "node_dt_s": NODE_DT,
            "substeps": SUBSTEPS,
            "linearizations": list(LINEARIZATIONS),
            "gnms_coarse": {"node_dt_s": GNMS_COARSE_DT, "substeps": GNMS_COARSE_SUBSTEPS},
            "threads": 2,
            "iterations_per_update": 1,
            "problem": "the published trot cost, trotting in place in the env (nominal)",
        },
        "machine": machine(),
        "load_average_before": [round(v, 2) for v in os.getloadavg()],
        "updates": rows,
    }
    if peer:
        from benchmarks.crocoddyl_peer import crocoddyl_one_iteration

        start = time.perf_counter()
        croc = crocoddyl_one_iteration(nodes=125, threads=2, repeats=5 if quick else 20)
        ours = {
            f"{r['method']}-{r['linearization']}": r
            for r in rows
            if r["robot"] == "anymal" and r["node_dt_s"] == NODE_DT
        }
        fddp = croc["one_iteration_stats_s"]["median"] * 1e3
        out["peer"] = {
            "crocoddyl_fddp": croc,
            "ours_anymal": ours,
            "fddp_ms_per_iteration": round(fddp, 3),
            "speedup_vs_fddp": {
                k: round(fddp / v["solver_ms"]["median"], 2) for k, v in ours.items()
            },
            "wall_s": round(time.perf_counter() - start, 1),
        }
        print(f"crocoddyl FDDP {fddp:.2f} ms / iteration; ours: {out['peer']['speedup_vs_fddp']}")
    out["load_average_after"] = [round(v, 2) for v in os.getloadavg()]
    write_json_atomic(RESULTS, out)
    return True


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--no-peer", action="store_true", help="skip the crocoddyl peer")
    args = parser.parse_args()
    raise SystemExit(0 if main(args.quick, not args.no_peer) else 1)
