"""Shared by the NMPC benchmarks: realistic hexrotor MPC problems from a recorded flight.

``record_flight`` flies ``nocgym/Hexrotor-Window-v0`` with ``MPCPolicy`` (the published
window cost as the thesis solves it, ``THESIS_COST``, here with a 4 s horizon) and keeps,
for every MPC update, the state the solve started from and the task cost (``Plan``) the
policy built from the observation.
``WindowProblem`` re-creates that update on a fresh ``OptimalControlProblem`` of any
horizon: the terminal cost from the LQR about the goal, the window waypoints, and the
LQR about the current state as the initial policy (thesis Algorithm 2).
"""

from __future__ import annotations

import os
import platform
import time
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

import nocgym
from nocgym.controllers.mpc import MPCPolicy
from nocgym.controllers.mpc.adapter import Plan
from nocgym.controllers.ocp import OptimalControlProblem, Solution
from nocgym.machine import cpu_model

ENV_ID = "nocgym/Hexrotor-Window-v0"
NODE_DT = 0.01  # s, the published window cost's node step
# The thesis's problem (Paper I): the published cost without its ``[hardware]`` options
# (no rotor-lag states, no delay compensation, no disturbance estimate), integrated by
# symplectic Euler: the 12-state OCP the solver benchmarks and their peers compare on.
THESIS_COST = {
    "solver": {"integrator": "symplectic_euler"},
    "hardware": {"actuator_lag": False, "command_delay": 0.0, "disturbance": False},
}


@dataclass
class Sample:
    """One MPC update of the flight: its start state, env time and task cost."""

    x0: np.ndarray
    t: float
    plan: Plan


@dataclass
class Flight:
    samples: list[Sample]
    policy: MPCPolicy  # holds the task (model, limits) and the cost weights
    success: bool
    solve_seconds_median: float  # of the policy's own (warm-started) updates


def record_flight(seed: int = 0, horizon: float = 4.0, cost: dict | None = None) -> Flight:
    """Flies one window episode with the MPC policy and keeps every update's problem;
    ``cost`` overrides the published cost (default ``THESIS_COST``; ``{}``: as published)."""
    cost = THESIS_COST if cost is None else cost
    env = gym.make(ENV_ID)
    solver = {**cost.get("solver", {}), "horizon": horizon}
    policy = MPCPolicy(env, cost={**cost, "solver": solver})
    starts: list[np.ndarray] = []
    solve = policy.ocp.solve

    def recording_solve(x0):
        starts.append(np.array(x0, dtype=np.float64))
        return solve(x0)

    policy.ocp.solve = recording_solve
    obs, _ = env.reset(seed=seed)
    policy.reset()
    samples: list[Sample] = []
    info: dict = {}
    while True:
        n = len(starts)
        action = policy.act(obs)
        if len(starts) > n:  # this step ran an update
            samples.append(Sample(starts[-1], policy.solves[-1].t, policy._plan))
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    env.close()
    policy.ocp.solve = solve
    stats = policy.stats()
    return Flight(samples, policy, bool(info.get("is_success", False)), stats["solve_time_median"])


class WindowProblem:
    """The window OCP of ``flight`` on ``nodes`` nodes: ``update(sample)`` is one full MPC
    update (both LQRs, cost set-up, iLQR to convergence) with its phase times."""

    def __init__(self, flight: Flight, nodes: int, method: str = "ilqr", threads: int = 1) -> None:
        p = flight.policy
        cfg = p.config["solver"]
        self.task, self.Q, self.R, self.Q_lqr = p.task, p.Q, p.R, p.Q_lqr
        self.nodes, self.dt = nodes, NODE_DT
        self.integrator = cfg["integrator"]
        self.ocp = OptimalControlProblem(
            self.task.model, nodes, NODE_DT, cfg["integrator"], int(cfg["substeps"]), method
        )
        self.max_iterations, self.tolerance = int(cfg["max_iterations"]), float(cfg["tolerance"])
        self.ocp.set_options(self.max_iterations, self.tolerance)
        self.ocp.set_input_limits(*self.task.input_limits)
        self.ocp.set_threads(threads)

    def terminal_cost(self, plan: Plan) -> np.ndarray:
        """H: the Riccati solution of the LQR about the goal (Algorithm 2, final cost)."""
        _, P = self.ocp.lqr(plan.goal, plan.goal_input, self.Q_lqr, self.R)
        return P

    def set_task(self, plan: Plan, H: np.ndarray) -> None:
        self.ocp.set_cost(self.Q, self.R, H, plan.x_ref, plan.u_ref, self.task.angles)
        self.ocp.set_waypoints(plan.waypoints)

    def update(self, sample: Sample) -> tuple[Solution, dict[str, float]]:
        """One full MPC update from ``sample``; wall times [s] of its parts and the thread
        CPU time of the whole (``cpu``), which contention on a shared machine inflates
        less than the wall time."""
        clock, cpu = time.perf_counter, time.thread_time
        plan, x0 = sample.plan, sample.x0
        c0 = cpu()
        t0 = clock()
        H = self.terminal_cost(plan)
        t1 = clock()
        self.set_task(plan, H)
        t2 = clock()
        self.ocp.initialize_lqr(x0, plan.goal_input, self.Q_lqr, self.R)
        t3 = clock()
        sol = self.ocp.solve(x0)
        t4 = clock()
        c1 = cpu()
        times = {
            "total": t4 - t0,
            "cpu": c1 - c0,
            "lqr_goal": t1 - t0,
            "cost_setup": t2 - t1,
            "lqr_initial": t3 - t2,
            "solve": t4 - t3,
            **{k: float(v) for k, v in sol.info["time"].items()},
        }
        return sol, times


def weighted_waypoints(plan: Plan, nodes: int, dt: float, count: int = 2):
    """Per-node waypoint weights ``w_p(t_k)`` (eq. 3.5, as the solver computes them) and
    the waypoint states, padded with zero-weight waypoints to ``count``."""
    g = np.zeros((count, nodes + 1))
    xs = np.zeros((count, plan.x_ref.shape[-1]))
    t = np.arange(nodes + 1) * dt
    for i, w in enumerate(plan.waypoints[:count]):
        g[i] = np.sqrt(w.spread / (2 * np.pi)) * np.exp(-0.5 * w.spread * (t - w.time) ** 2)
        xs[i] = w.state
    return g, xs


def load() -> dict[str, float]:
    one, five, fifteen = os.getloadavg()
    return {"1min": one, "5min": five, "15min": fifteen, "cpus": os.cpu_count() or 0}


def machine() -> dict[str, Any]:
    import casadi

    from nocgym.controllers import _nmpc

    return {
        "python": platform.python_version(),
        "cpu": cpu_model(),
        "nocgym": nocgym.__version__,
        "numpy": np.__version__,
        "casadi": casadi.__version__,
        "nmpc_build": _nmpc.build,  # the solver's instruction sets: native or portable
    }


def pct(values, q: float) -> float:
    return float(np.percentile(np.asarray(values, dtype=float), q))
