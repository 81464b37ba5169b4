"""``MPCPolicy``: the NMPC of the thesis as a policy of the nocgym envs (Algorithm 2).

Every ``resolve_every`` control steps it turns the observation into the model state
(through the task's estimator), builds the task cost from the observed task blocks,
warm starts from the previous solution shifted by the elapsed nodes (or from the LQR
about the current state), optionally predicts the state over the expected policy lag,
and solves. At every control step it applies ``u = u_ff + K (x - x_ref)`` of the
latest valid solution. A failed solve keeps the last valid law; without one, the LQR
about the goal acts. It never returns NaN.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from nocgym.controllers.mpc.config import load_cost
from nocgym.controllers.mpc.tasks import Plan, make_task
from nocgym.controllers.ocp import OptimalControlProblem, Solution


@dataclass
class SolveRecord:
    """One solve: when, how long, how it went, and (if recorded) what it planned."""

    t: float  # s, env time of the state it started from
    seconds: float  # wall-clock time of the update (cost set-up, warm start, solve)
    iterations: int
    cost: float
    ok: bool
    status: str
    horizon: float  # s
    states: np.ndarray | None = None
    gains: np.ndarray | None = None
    phase: dict[str, float] = field(default_factory=dict)


class MPCPolicy:
    """NMPC policy for an env: ``MPCPolicy(env, cost=None, method=None, record=False)``.

    ``env`` is the env (or its id) whose observations the policy will get.

    ``cost`` is a path to a TOML cost file, the name of a published one or a dict of
    overrides; by default the task's published file (``nocgym/controllers/costs``).
    ``method`` overrides the file's solver (``"ilqr"`` or ``"gnms"``; GNMS runs one
    real-time iteration per update, its preparation phase right after the action is
    computed). ``record`` keeps every plan (for plots). ``reset()`` between episodes;
    ``act(obs)`` returns the env action; ``stats()`` summarizes the solve times.
    """

    def __init__(
        self,
        env: gym.Env | str,
        cost: str | Path | dict[str, Any] | None = None,
        method: str | None = None,
        record: bool = False,
    ) -> None:
        if isinstance(env, str):  # an env id: its spec sheet and layout are the same
            env = gym.make(env)
        base = env.unwrapped
        self._scaling = base.action_scaling  # the plan is physical; the env's units may not be
        self.task = make_task(base)
        self.config = cfg = load_cost(self.task.cost_name, cost)
        if hasattr(self.task, "configure"):  # a model that takes the cost file's parameters
            self.task.configure(cfg)
        s = cfg["solver"]
        self.method = method or s["method"]
        self.control_dt = base.dt
        self.node_dt = float(s["dt"])
        self.horizon = max(1, round(float(s["horizon"]) / self.node_dt))
        self.resolve_every = int(s["resolve_every"])
        if self.resolve_every < 1:
            raise ValueError("solver.resolve_every must be >= 1 control step")
        nodes = self.resolve_every * self.control_dt / self.node_dt
        if abs(nodes - round(nodes)) > 1e-9 or round(nodes) < 1:
            raise ValueError(
                f"solver.resolve_every ({self.resolve_every}) control steps of "
                f"{self.control_dt} s must be a whole number of solver.dt ({self.node_dt} s)"
            )
        self.shift_nodes = round(nodes)
        if s["warm_start"] not in ("shift", "lqr"):
            raise ValueError("solver.warm_start must be 'shift' or 'lqr'")
        self.warm_start = s["warm_start"]
        self.predict_lag = float(s["predict_lag"])
        self.ocp = OptimalControlProblem(
            self.task.model,
            self.horizon,
            self.node_dt,
            s["integrator"],
            int(s["substeps"]),
            "gnms" if self.method == "gnms" else "ilqr",
        )
        self.ocp.set_threads(int(s.get("threads", 1)))
        c = cfg["cost"]
        self.Q, self.R = np.diag(c["Q"]), np.diag(c["R"])
        # Terminal cost: the LQR at the goal (Q_lqr), or a fixed diagonal H. Without an
        # LQR the first solve starts from the nominal input without feedback.
        self.Q_lqr = np.diag(c["Q_lqr"]) if "Q_lqr" in c else None
        self.H_fixed = np.diag(c["H"]) if "H" in c else None
        if (self.Q_lqr is None) == (self.H_fixed is None):
            raise ValueError("the cost needs exactly one of cost.Q_lqr and cost.H")
        self.ocp.set_options(int(s["max_iterations"]), float(s["tolerance"]))
        lo, hi = self.task.input_limits
        self.ocp.set_input_limits(lo, hi)
        b = cfg.get("bounds")
        if b:
            self.ocp.set_input_bounds(b["input_lower"], b["input_upper"], b["input_weight"])
            self.ocp.set_soft_gain(b["gain"], b["growth"], b["max_gain"])
        self.record = record
        self.reset()

    # -- episode ----------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> None:
        """Forgets the episode: estimator, plan and statistics."""
        del seed  # deterministic
        self.task.reset()
        self.solution: Solution | None = None
        self.solves: list[SolveRecord] = []
        self.failures = 0
        self.fallbacks = 0
        self._steps = 0
        self._t_solve = 0.0
        self._goal_key: tuple | None = None
        self._fallback_gain: np.ndarray | None = None
        self._plan: Plan | None = None
        self._prepared: Plan | None = None

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        x, t = self.task.state(obs)
        self.last_state, self.last_time = x, t
        solved = self._steps % self.resolve_every == 0 or self.task.replan(obs)
        if solved:
            self._update(obs, x, t)
        self._steps += 1
        u = self._control(x, t)
        self.task.command(u)
        action = self.task.action(u, self._planned_state(t))
        if solved and self.method == "gnms" and self.solution is not None:
            # Preparation phase of the next real-time iteration, off the critical path:
            # linearize about the shifted plan with the cost of the next update.
            try:
                self.ocp.shift(self.shift_nodes)
                t_next = t + self.shift_nodes * self.node_dt
                plan = self.task.plan(obs, t_next, self.horizon, self.node_dt, self.config)
                self._apply_cost(plan)
                self.solves[-1].phase["preparation"] = self.ocp.prepare()
                self._prepared = plan
            except (RuntimeError, ValueError):  # the next update prepares again or falls back
                self._prepared = None
        return self._scaling.to_env(action)

    # -- internals --------------------------------------------------------------------
    def _update(self, obs: np.ndarray, x: np.ndarray, t: float) -> None:
        start = time.perf_counter()
        try:
            if not np.isfinite(x).all():
                raise ValueError("the observed state has NaN or inf entries")
            plan = self.task.plan(obs, t, self.horizon, self.node_dt, self.config)
            self._plan = plan
            # GNMS: a preparation made with another cost (the task changed) is redone.
            stale = self._prepared is None or not _same_plan(plan, self._prepared)
            if self.method != "gnms" or stale:
                self._apply_cost(plan)
            x0 = (
                x
                if self.predict_lag <= 0 or self.solution is None
                else self.ocp.predict(x, self.predict_lag)
            )
            fresh = self.solution is None or self.warm_start == "lqr" or plan.new_goal
            if fresh and self.Q_lqr is None:
                self.ocp.set_policy(x0, plan.goal_input, np.zeros((self.task.model.nu, x0.size)))
            elif fresh:
                self.ocp.initialize_lqr(x0, plan.goal_input, self.Q_lqr, self.R)
            elif self.method != "gnms":
                self.ocp.shift(self.shift_nodes)
            elif stale:
                self.ocp.prepare()
            sol = self.ocp.rti(x0) if self.method == "gnms" else self.ocp.solve(x0)
        except (RuntimeError, ValueError) as e:
            sol = Solution(
                np.empty(0),
                np.empty(0),
                np.empty(0),
                self.node_dt,
                {"status": f"error: {e}", "iterations": 0, "cost": np.nan},
            )
        ok = sol.ok
        if ok:
            self.solution, self._t_solve = sol, t
        else:
            self.failures += 1
            if self.solution is not None:  # the solver state is unusable: restart it
                self.ocp.set_policy(self.solution.states, self.solution.inputs, self.solution.gains)
        self.solves.append(
            SolveRecord(
                t=t,
                seconds=time.perf_counter() - start,
                iterations=int(sol.info.get("iterations", 0)),
                cost=float(sol.info.get("cost", np.nan)),
                ok=ok,
                status=str(sol.info.get("status", "")),
                horizon=self.horizon * self.node_dt,
                states=sol.states.copy() if self.record and ok else None,
                gains=sol.gains.copy() if self.record and ok else None,
                phase={k: float(v) for k, v in sol.info.get("time", {}).items()},
            )
        )

    def _apply_cost(self, plan: Plan) -> None:
        key = tuple(np.round(plan.goal, 9)) + tuple(np.round(plan.goal_input, 9))
        if self.H_fixed is not None:
            self._H = self.H_fixed
        elif key != self._goal_key:  # terminal cost: the LQR at the goal (Paper I)
            K, P = self.ocp.lqr(plan.goal, plan.goal_input, self.Q_lqr, self.R)
            self._H, self._fallback_gain, self._goal_key = P, K, key
        self.ocp.set_cost(self.Q, self.R, self._H, plan.x_ref, plan.u_ref, self.task.angles)
        self.ocp.set_waypoints(plan.waypoints)

    def _planned_state(self, t: float) -> np.ndarray | None:
        """The state the latest plan expects at ``t`` (joint targets of ``pd_ff``)."""
        if self.solution is None:
            return None
        return self.solution.state(t - self._t_solve + self.control_dt)

    def _control(self, x: np.ndarray, t: float) -> np.ndarray:
        lo, hi = self.task.input_limits
        u = None
        if self.solution is not None and not getattr(self.task, "feedback", True):
            u = self.solution.inputs[self.solution.node(t - self._t_solve)]
        elif self.solution is not None:
            u = self.solution.control(t - self._t_solve, x)
        if u is None or not np.isfinite(u).all():
            self.fallbacks += 1
            plan = self._plan
            if plan is not None and self._fallback_gain is not None:
                u = plan.goal_input + self._fallback_gain @ (x - plan.goal)
            if u is None or not np.isfinite(u).all():
                u = self.task.nominal_input.copy()
        return np.clip(u, lo, hi)

    def stats(self) -> dict[str, Any]:
        """Solve-time statistics of the episode so far."""
        secs = np.array([s.seconds for s in self.solves]) if self.solves else np.zeros(0)
        its = np.array([s.iterations for s in self.solves]) if self.solves else np.zeros(0)
        pct = (lambda q: float(np.percentile(secs, q))) if secs.size else (lambda q: float("nan"))
        return {
            "solves": len(self.solves),
            "failures": self.failures,
            "fallback_steps": self.fallbacks,
            "solve_time_median": pct(50),
            "solve_time_p95": pct(95),
            "solve_time_max": float(secs.max()) if secs.size else float("nan"),
            "iterations_mean": float(its.mean()) if its.size else float("nan"),
            "method": self.method,
            "horizon": self.horizon * self.node_dt,
        }


def _same_plan(a: Plan, b: Plan) -> bool:
    """Whether two plans set the same cost."""
    return (
        np.array_equal(a.x_ref, b.x_ref)
        and np.array_equal(a.u_ref, b.u_ref)
        and np.array_equal(a.goal, b.goal)
        and len(a.waypoints) == len(b.waypoints)
        and all(
            w.time == v.time and np.array_equal(w.state, v.state)
            for w, v in zip(a.waypoints, b.waypoints, strict=True)
        )
    )
