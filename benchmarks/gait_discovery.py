"""Gait discovery by trajectory optimization through contacts (thesis Paper II).

Offline iLQR on the whole-body model with the smooth contact model of eq. 3.34, from a
stance initial policy (the standing gravity torques and the joint PD), with no contact
schedule: the cost asks the base to follow a straight path to 2 m ahead at constant speed,
level and at standing height, to end there, and regularizes the joints and torques. The
feet's contacts in the optimized trajectory (foot height under 1 cm) give the gait: the
script scores how well each foot pairing moves together (trot: diagonals; pace: sides;
bound: front and hind pairs) and how much of the time all feet are in the air, and
plots the contact pattern over time, as Paper II's figures do. Variants change the time
allowed (the speed) and the joint regularization.

``python -m benchmarks.gait_discovery [--quick] [--robot hyq|anymal]``; writes
``results/gait_discovery.json`` and ``results/gait_discovery.png``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from tqdm import tqdm

from nocgym.controllers.models.quadruped import (
    NQ,
    NX,
    YAW,
    contact_model,
    quadruped_model,
)
from nocgym.controllers.mpc.config import load_cost
from nocgym.controllers.mpc.quadruped import standing_torques
from nocgym.controllers.ocp import OptimalControlProblem
from nocgym.envs.quadruped import ANYmalEnv, HyQEnv
from nocgym.io import write_json_atomic

RESULTS = Path(__file__).parent / "results" / "gait_discovery.json"
PLOT = Path(__file__).parent / "results" / "gait_discovery.png"
TARGET = 2.0  # m ahead (Paper II)
DT, SUBSTEPS = 0.01, 10  # 10 ms nodes, 1 ms symplectic Euler steps
CONTACT_HEIGHT = 0.01  # m: a foot this close to the ground is in contact
RAMP_REST = 0.5  # s at the target at the end
FEET = ("LF", "LH", "RF", "RH")
# Foot pairings that move together in each gait (indices into FEET).
GAITS = {
    "trot": ((0, 3), (1, 2)),
    "pace": ((0, 1), (2, 3)),
    "bound": ((0, 2), (1, 3)),
}
VARIANTS = [  # (name, time for the 2 m [s], joint weight scale)
    ("2 m in 1.5 s", 1.5, 1.0),
    ("2 m in 2 s", 2.0, 1.0),
    ("2 m in 3 s", 3.0, 1.0),
    ("2 m in 2 s, loose joints", 2.0, 0.1),
]
ROBOTS = {"hyq": HyQEnv, "anymal": ANYmalEnv}


def gait_scores(contact: np.ndarray) -> dict[str, float]:
    """Share of the stepping time in which each gait's pairs move together and the two
    pairs differ (contact: steps x 4 booleans), and the share with all four feet in the
    air (flight)."""
    stepping = ~contact.all(axis=1)  # not all four feet down
    n = max(1, int(stepping.sum()))
    c = contact[stepping]
    scores = {}
    for gait, ((a, b), (d, e)) in GAITS.items():
        together = (c[:, a] == c[:, b]) & (c[:, d] == c[:, e]) & (c[:, a] != c[:, d])
        scores[gait] = float(together.sum()) / n
    scores["flight"] = float((~c.any(axis=1)).sum()) / n
    return scores


def gait_name(contact: np.ndarray) -> str:
    """The gait whose pairings fit best; "flying" when a fifth of the stepping time or
    more has all feet in the air."""
    if (~contact.all(axis=1)).mean() < 0.05:
        return "no steps"
    scores = gait_scores(contact)
    best = max(GAITS, key=scores.get)
    return f"flying {best}" if scores["flight"] >= 0.2 else best


def optimize(robot: str, horizon: float, joint_scale: float, iterations: int) -> dict:
    env = ROBOTS[robot](action_mode="pd_ff")
    spec = env.nominal_model()
    env.close()
    config = load_cost(f"{robot}-trot")
    model = quadruped_model(spec, contact_model(config["contact"]))
    u0 = standing_torques(spec)
    N = round(horizon / DT)
    ocp = OptimalControlProblem(model, N, DT, "symplectic_euler", SUBSTEPS, "ilqr")
    ocp.set_threads(2)
    x0 = np.zeros(NX)
    x0[2] = _standing_height(model, spec)
    x0[6:NQ] = spec.standing_pose
    goal = x0.copy()
    goal[0] = TARGET
    # Running cost: stay upright at standing height, joints near the standing pose, no
    # contact schedule and no base path; the terminal cost asks for the target.
    q = np.zeros(NX)
    q[0], q[1], q[2], q[3], q[4], q[YAW] = 100.0, 100.0, 1e3, 1e3, 1e3, 1e2
    q[6:NQ] = 5.0 * joint_scale
    q[NQ : NQ + 6] = 1.0
    q[NQ] = 50.0  # forward speed along the reference
    q[NQ + 6 :] = 0.05
    h = np.zeros(NX)
    h[0:2] = 2e4
    h[2:6] = 2e3
    h[6:NQ] = 20.0
    h[NQ : NQ + 3] = 1e3
    # The base reference moves to the target at constant speed and waits there for the
    # last RAMP_REST s: a path for the trunk, none for the feet.
    refs = np.tile(goal, (N + 1, 1))
    t = np.arange(N + 1) * DT
    ramp = max(DT, horizon - RAMP_REST)
    refs[:, 0] = TARGET * np.minimum(1.0, t / ramp)
    refs[:, NQ] = np.where(t < ramp, TARGET / ramp, 0.0)
    u_ref = np.tile(u0, (N, 1))
    ocp.set_cost(np.diag(q), 1e-4 * np.eye(12), np.diag(h), refs, u_ref, (YAW,))
    lim = np.full(12, spec.torque_limit)
    ocp.set_input_limits(-lim, lim)
    ocp.set_options(iterations, 1e-3)
    # Stance initial policy: the standing torques with the robot's joint PD about the pose.
    K = np.zeros((12, NX))
    K[:, 6:NQ] = -spec.kp * np.eye(12)
    K[:, NQ + 6 :] = -spec.kd * np.eye(12)
    ocp.set_policy(x0, u0, K)
    start = time.perf_counter()
    sol = ocp.solve(x0)
    seconds = time.perf_counter() - start
    xs = sol.states
    feet = np.array([model.foot_positions(x)[:, 2] for x in xs]) - spec.foot_radius
    contact = feet < CONTACT_HEIGHT
    scores = gait_scores(contact)
    stepping = float((~contact.all(axis=1)).mean())
    gait = gait_name(contact)
    return {
        "robot": robot,
        "horizon_s": horizon,
        "joint_weight_scale": joint_scale,
        "nodes": N,
        "iterations": int(sol.info["iterations"]),
        "status": sol.info["status"],
        "cost": {"initial": float(sol.info["initial_cost"]), "final": float(sol.info["cost"])},
        "solve_s": round(seconds, 2),
        "final_base_x_m": round(float(xs[-1, 0]), 3),
        "final_base_z_m": round(float(xs[-1, 2]), 3),
        "max_tilt_deg": round(float(np.degrees(np.abs(xs[:, 3:5]).max())), 2),
        "stepping_share": round(stepping, 3),
        "gait_scores": {k: round(v, 3) for k, v in scores.items()},
        "gait": gait,
        "contact": contact.astype(int).tolist(),
    }


def _standing_height(model, spec) -> float:
    """Base height at which the contact springs carry the weight."""
    x = np.zeros(NX)
    x[6:NQ] = spec.standing_pose
    lo, hi = spec.standing_height - 0.05, spec.standing_height + 0.05
    for _ in range(50):
        x[2] = 0.5 * (lo + hi)
        load = model.contact_forces(x)[:, 2].sum()
        lo, hi = (x[2], hi) if load > spec.total_mass * spec.gravity else (lo, x[2])
    return float(x[2])


def plot(rows: list[dict], path: Path) -> None:
    fig, axes = plt.subplots(len(rows), 1, figsize=(9, 1.6 * len(rows) + 0.6), squeeze=False)
    for ax, row in zip(axes[:, 0], rows, strict=True):
        c = np.array(row["contact"])
        t = np.arange(len(c)) * DT
        for i in range(len(FEET)):
            on = c[:, i] > 0
            ax.fill_between(t, i - 0.4, i + 0.4, where=on, step="post", color="k", lw=0)
        ax.set_yticks(range(4), FEET)
        ax.set_xlim(0, t[-1])
        ax.set_title(
            f"{row['robot']}: {row['variant']} -> {row['gait']} "
            f"(base ends at x = {row['final_base_x_m']} m)",
            fontsize=9,
        )
    axes[-1, 0].set_xlabel("time [s] (black: foot on the ground)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(quick: bool = False, robot: str = "hyq") -> bool:
    iterations = 30 if quick else 150
    rows = []
    for name, horizon, scale in tqdm(VARIANTS, desc="gait discovery", unit="variant"):
        row = optimize(robot, horizon, scale, iterations)
        row["variant"] = name
        rows.append(row)
        print(
            f"{name:<28} {row['gait']:<9} scores {row['gait_scores']} "
            f"x_end {row['final_base_x_m']} m, {row['iterations']} iterations, "
            f"{row['solve_s']} s"
        )
    plot(rows, PLOT)
    write_json_atomic(RESULTS, {"target_m": TARGET, "node_dt_s": DT, "variants": rows})
    return True


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--robot", choices=sorted(ROBOTS), default="hyq")
    args = parser.parse_args()
    raise SystemExit(0 if main(args.quick, args.robot) else 1)
