"""``MPCPolicy``: the NMPC of the thesis as a policy of the nocgym envs (Algorithm 2).

Every ``resolve_every`` control steps it turns the observation into the model state
(through the task's estimator), builds the task cost from the observed task blocks,
warm starts from the previous solution shifted by the elapsed nodes (or from the LQR
about the current state), optionally predicts the state over the expected policy lag,
and solves. At every control step it applies ``u = u_ff + K (x - x_ref)`` of the
latest valid solution. A failed solve keeps the last valid law; without one, the LQR
about the goal acts. It never returns NaN. A GNMS real-time iteration that fails or
diverges (its plan costing over ``DIVERGED_COST_RATIO`` times the costliest since the
last fresh plan) is taken again from the initial policy at the current state before the
update counts as failed (``reinitializations`` in ``stats()``).

``asynchronous=True`` is the thesis's architecture (Fig. 3.11) in simulated time: the
solver runs beside the robot, a new plan takes effect only once its compute time has
passed in the env (the measured time of the update under ``latency = "measured"``,
scaled by ``compute_scale``; a fixed time under a numeric latency; none under
``"none"``), and the tracking law of the latest plan in effect acts at every control step
in between. The solver starts again as soon as it is free, from the observation of that
moment, so updates may take many control steps.

Observations are checked first (see ``MPCPolicy``): a wrong shape is a ValueError; a
non-finite or absurd one is never fed to the estimator or the solver.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from nocgym.controllers.mpc.adapter import Plan
from nocgym.controllers.mpc.config import load_cost, solver_settings
from nocgym.controllers.mpc.tasks import make_task
from nocgym.controllers.ocp import OptimalControlProblem, Solution
from nocgym.sim.actions import ActionScaling
from nocgym.sim.layout import ObsLayout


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
    delay: float = 0.0  # s of env time before the plan took effect (asynchronous mode)


# Observations with an entry beyond this magnitude are absurd: rejected like NaN.
OBS_LIMIT = 1e6
# m, rad, s and their rates: cost changes below this do not call for a new linearization
PLAN_TOLERANCE = 1e-3
# s: a plan whose compute time ends this close after a control step is in effect at it
TIME_EPSILON = 1e-9
# A GNMS real-time iteration whose plan costs more than this many times the costliest
# one since the last fresh plan is taken to have diverged (its full Gauss-Newton step has
# no line search to stop it); the costliest, not the last: a settled plan costs ~0.
DIVERGED_COST_RATIO = 10.0


class MPCPolicy:
    """NMPC policy for an env: ``MPCPolicy(env, cost=None, method=None, record=False)``.

    ``env`` is the env (or its id) whose observations the policy will get;
    ``MPCPolicy.from_spec(obs_layout, spec, action_scaling, **options)`` builds it from
    what a control engineer has instead (the layout, the spec sheet ``nominal_model()``).

    ``cost`` is a path to a TOML cost file, the name of a published one or a dict of
    overrides; by default the task's published file (``nocgym/controllers/costs``).
    ``method`` overrides the file's solver (``"ilqr"`` or ``"gnms"``; GNMS runs one
    real-time iteration per update, its preparation phase right after the action is
    computed). ``record`` keeps every plan (for plots). ``reset()`` between episodes;
    ``act(obs)`` returns the env action; ``stats()`` summarizes the solve times.

    ``asynchronous`` runs the solver beside the env (see the module docstring): the
    benchmark runner calls ``set_latency(latency)`` with the suite's latency mode, and
    the policy then charges its own compute time as plan delay instead of the runner
    holding its commands (which can only hold them up to one control step). In a loop of
    your own, call ``set_latency("measured")`` after construction: the default ``"none"``
    charges no compute time, which makes the asynchronous policy act as the synchronous one.
    ``compute_scale`` multiplies the measured update times, to model a CPU that much
    slower (> 1) or faster (< 1) than this one. GNMS keeps its two phases: a plan takes
    effect after its feedback phase, and the preparation of the next real-time iteration
    runs while that plan acts. The next update starts at the time the preparation was
    made for (the last cycle's compute time with a 10 % margin, in whole updates), the
    solver idling until then; if the preparation overruns it, the next update starts
    when the solver is free and prepares again.

    Observations: ``act`` refuses one whose shape is not the env's observation shape
    (ValueError with both shapes). An observation with a NaN or inf entry, an entry
    beyond ``OBS_LIMIT`` (1e6) in magnitude, or from which the task derives a non-finite
    state is *rejected*: it reaches neither the task's estimator nor the solver. In its
    place the state is the last valid plan's prediction at the current time (the latest
    valid state without a plan; the nominal input acts before any valid observation),
    the task's clock advances by one control step, an update due at that step is
    recorded as failed, and the solver's warm start is reset: the next update starts from
    the last valid plan moved to its own time (from the LQR, or the nominal input, when
    that plan no longer covers it). A failed solve resets the warm start the same way. So
    the action is finite whatever the observation, and a valid observation after bad
    ones gets a normal update. ``rejected`` counts the rejected observations.

    Time: every cost parameter is bounded at construction (``config``), so one ``act``
    costs at most one update of ``1 + max_iterations x 11`` rollouts (each iteration's
    line search tries at most 10 steps, down to 1/512),
    ``max_iterations`` linearizations and one prediction, each of at most
    ``nodes x substeps <= 2000`` integrator steps, plus the LQR's at most 100 DARE
    doubling steps when the goal changes; with GNMS also one preparation
    (linearization and backward sweep). Measured with the worst accepted parameters:
    ``benchmarks/mpc_bad_observation.py --worst``.
    """

    def __init__(
        self,
        env: gym.Env | str,
        cost: str | Path | dict[str, Any] | None = None,
        method: str | None = None,
        record: bool = False,
        asynchronous: bool = False,
        compute_scale: float = 1.0,
    ) -> None:
        if isinstance(env, str):  # an env id: its spec sheet and layout are the same
            env = gym.make(env)
        base = env.unwrapped
        self._build(
            base.obs_layout, base.nominal_model(), base.action_scaling,
            cost, method, record, asynchronous, compute_scale,
        )  # fmt: skip

    @classmethod
    def from_env(cls, env: gym.Env | str, **options: Any) -> MPCPolicy:
        """``MPCPolicy(env, **options)``, spelled as the other controllers."""
        return cls(env, **options)

    @classmethod
    def from_spec(
        cls,
        obs_layout: ObsLayout,
        spec: Any,
        action_scaling: ActionScaling | None = None,
        **options: Any,
    ) -> MPCPolicy:
        """The policy for observations of ``obs_layout`` on the robot of spec sheet
        ``spec``, acting in the units of ``action_scaling`` (physical without it);
        ``options`` as for ``MPCPolicy(env, ...)``."""
        policy = cls.__new__(cls)
        policy._build(obs_layout, spec, action_scaling, **options)
        return policy

    def _build(
        self,
        obs_layout: ObsLayout,
        spec: Any,
        action_scaling: ActionScaling | None,
        cost: str | Path | dict[str, Any] | None = None,
        method: str | None = None,
        record: bool = False,
        asynchronous: bool = False,
        compute_scale: float = 1.0,
    ) -> None:
        if not isinstance(asynchronous, bool):
            raise ValueError(f"asynchronous must be True or False, got {asynchronous!r}")
        number = isinstance(compute_scale, int | float) and not isinstance(compute_scale, bool)
        if not (number and 1e-3 <= compute_scale <= 1e3):
            raise ValueError(
                f"compute_scale must be a number in [0.001, 1000], got {compute_scale!r}"
            )
        self.asynchronous, self.compute_scale = asynchronous, float(compute_scale)
        self.latency: str | float = "none"
        self._scaling = action_scaling  # the plan is physical; the env's units may not be
        self.task = make_task(obs_layout, spec)
        self.config = cfg = load_cost(self.task.cost_name, cost)
        self.task.configure(cfg)
        self.control_dt = spec.control_dt
        self.settings = st = solver_settings(cfg, self.control_dt, method)
        self.method = st.method
        self.node_dt = st.node_dt
        self.horizon = st.nodes
        self.resolve_every = st.resolve_every
        self.shift_nodes = st.shift_nodes
        self.warm_start = st.warm_start
        self.predict_lag = st.predict_lag
        self.obs_shape = (obs_layout.size,)
        self.ocp = OptimalControlProblem(
            self.task.model, self.horizon, self.node_dt, st.integrator, st.substeps, self.method
        )
        self.ocp.set_threads(st.threads)
        self.ocp.set_linearization(st.linearization)
        c = cfg["cost"]
        # A model with actuator states (the task's configure) has more states than the
        # cost file's lists: those states are not weighted.
        nx = self.task.model.nx
        diag = lambda v: np.diag(np.pad(np.asarray(v, float), (0, max(0, nx - len(v)))))  # noqa: E731
        self.Q, self.R = diag(c["Q"]), np.diag(c["R"])
        # Terminal cost: the LQR at the goal (Q_lqr), or a fixed diagonal H. Without an
        # LQR the first solve starts from the nominal input without feedback.
        self.Q_lqr = diag(c["Q_lqr"]) if "Q_lqr" in c else None
        self.H_fixed = diag(c["H"]) if "H" in c else None
        self.ocp.set_options(st.max_iterations, st.tolerance)
        lo, hi = self.task.input_limits
        self.ocp.set_input_limits(lo, hi)
        b = cfg.get("bounds")
        if b:
            self.ocp.set_input_bounds(b["input_lower"], b["input_upper"], b["input_weight"])
            self.ocp.set_soft_gain(b["gain"], b["growth"], b["max_gain"])
        self.record = record
        self.reset()

    def _to_env(self, command: np.ndarray) -> np.ndarray:
        return command if self._scaling is None else self._scaling.to_env(command)

    # -- episode ----------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> None:
        """Forgets the episode: estimator, plan and statistics."""
        del seed  # deterministic
        self.task.reset()
        self.solution: Solution | None = None
        self.solves: list[SolveRecord] = []
        self.failures = 0
        self.fallbacks = 0
        self.rejected = 0
        self.reinitializations = 0  # GNMS iterations taken again from the initial policy
        self._rti_cost: float | None = None  # the costliest GNMS plan since a fresh one
        self._restart = False  # the warm start is to be reset from the last valid plan
        self._seen = False  # a valid observation this episode
        self._last_valid: np.ndarray | None = None
        self.last_state: np.ndarray | None = None
        self.last_time: float | None = None
        self._steps = 0
        self._t_solve = 0.0
        self._goal_key: tuple | None = None
        self._fallback_gain: np.ndarray | None = None
        self._plan: Plan | None = None
        self._prepared: Plan | None = None
        # asynchronous mode: a plan still being computed, as (solution, its start time on
        # the task's clock, the env time at which it takes effect)
        self._pending: tuple[Solution, float, float] | None = None
        self._busy_until = -np.inf  # env time at which the solver is free again
        self._next_start = -np.inf  # GNMS: env time its preparation was made for
        self._prep_delay = 0.0  # GNMS: env time of the latest preparation
        self._ocp_time = 0.0  # task time at which the solver's trajectory starts
        self._started = -(10**9)  # control step of the latest update's start

    def set_latency(self, latency: str | float) -> bool:
        """The runner's latency mode (``"none"``, ``"measured"`` or seconds per update).

        Returns True when the policy charges its compute time itself (asynchronous mode),
        so that the runner does not also hold its commands.
        """
        if not (
            latency in ("none", "measured")
            or (isinstance(latency, int | float) and math.isfinite(latency) and latency >= 0)
        ):
            raise ValueError(f"latency must be 'none', 'measured' or seconds >= 0, got {latency!r}")
        self.latency = latency
        return self.asynchronous

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = self._observation(obs)
        if self.asynchronous:  # on the env's clock: control steps since reset
            now = self._steps * self.control_dt
            self._receive(now)
            free = now >= max(self._busy_until, self._next_start) - TIME_EPSILON
            due = free and self._steps - self._started >= self.resolve_every
        else:
            due = self._steps % self.resolve_every == 0
        why = _rejection(obs)
        if why is None:
            x, t = self.task.state(obs)
            if not np.isfinite(x).all():
                why = "the state it gives has NaN or inf entries"
        else:
            self.task.skip()  # the task's clock, without the measurement
        if why is not None:
            return self._reject(why, due)
        self._seen = True
        self._last_valid = x
        self.last_state, self.last_time = x, t
        # A busy solver does not ask the task, so that a replanning event waits for it.
        solved = due or ((not self.asynchronous or free) and self.task.replan(obs))
        if solved:
            self._update(obs, x, t)
            if self.asynchronous:
                self._started = self._steps
                self._receive(now)  # in effect at once when it costs no env time
        self._steps += 1
        u = self._control(x, t)
        self.task.command(u)
        action = self.task.action(u, self._planned_state(t))
        planned = self.solution is not None or self._pending is not None
        if solved and self.method == "gnms" and planned and not self._restart:
            if self.asynchronous:
                self._prepare_ahead(obs, t, now)
            else:
                self._prepare(obs, t, self.shift_nodes)
        return self._to_env(action)

    def _prepare(self, obs: np.ndarray, t: float, nodes: int) -> float:
        """GNMS preparation phase of the real-time iteration ``nodes`` ahead of ``t``, off
        the critical path: linearize about the shifted plan with the cost of that update.
        Returns its wall-clock time."""
        start = time.perf_counter()
        try:
            self.ocp.shift(nodes)
            self._ocp_time = t_next = t + nodes * self.node_dt
            plan = self.task.plan(obs, t_next, self.horizon, self.node_dt, self.config)
            self._apply_cost(plan)
            self.solves[-1].phase["preparation"] = self.ocp.prepare()
            self._prepared = plan
        except (RuntimeError, ValueError):  # the next update prepares again or falls back
            self._prepared = None
        return time.perf_counter() - start

    def _prepare_ahead(self, obs: np.ndarray, t: float, now: float) -> None:
        """Asynchronous GNMS: prepares the update expected after this cycle's compute time."""
        unit = self.resolve_every * self.control_dt  # whole nodes and whole control steps
        guess = self.solves[-1].delay + self._prep_delay
        if self.latency == "measured":
            guess *= 1.1  # compute times vary: a margin, so that the preparation is in time
        ahead = max(1, math.ceil(guess / unit - 1e-9)) * unit
        seconds = self._prepare(obs, t, round(ahead / self.node_dt))
        self._prep_delay = seconds * self.compute_scale if self.latency == "measured" else 0.0
        self._busy_until = now + self.solves[-1].delay + self._prep_delay
        if self._busy_until <= now + ahead + TIME_EPSILON:
            self._next_start = now + ahead
        else:  # overran: the next update starts when the solver is free, and prepares again
            self._next_start, self._prepared = -np.inf, None

    # -- internals --------------------------------------------------------------------
    def _observation(self, obs: Any) -> np.ndarray:
        try:
            a = np.asarray(obs, dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise ValueError(f"obs must be numbers of shape {self.obs_shape}: {e}") from None
        if a.shape != self.obs_shape:
            raise ValueError(f"obs: expected shape {self.obs_shape}, got {a.shape}")
        return a

    def _receive(self, t: float) -> None:
        """Asynchronous mode: the pending plan takes effect once its compute time is over."""
        if self._pending is not None and t >= self._pending[2] - TIME_EPSILON:
            self.solution, self._t_solve, _ = self._pending
            self._pending = None

    def _compute_delay(self, seconds: float) -> float:
        """Env time an update of ``seconds`` (wall clock) takes under the latency mode."""
        if self.latency == "none":
            return 0.0
        if self.latency == "measured":
            return seconds * self.compute_scale
        return float(self.latency)

    def _reject(self, why: str, due: bool) -> np.ndarray:
        """The action at a rejected observation (see the class docstring)."""
        self.rejected += 1
        self._restart = True
        if self.last_time is None:  # before any valid observation
            t = self._steps * self.control_dt
        else:
            t = self.last_time + self.control_dt
        x = self._last_valid
        if self.solution is not None:
            x = self.solution.state(t - self._t_solve)
        self.last_state, self.last_time = x, t
        if due:
            self.failures += 1
            self.solves.append(
                SolveRecord(
                    t,
                    0.0,
                    0,
                    float("nan"),
                    False,
                    f"error: observation rejected: {why}",
                    self.horizon * self.node_dt,
                )
            )
        self._steps += 1
        if x is None:  # nothing known yet: the nominal input, the task is told nothing
            self.fallbacks += 1
            lo, hi = self.task.input_limits
            u = np.clip(self.task.nominal_input, lo, hi)
        else:
            u = self._control(x, t)
        if self._seen:
            self.task.command(u)
        return self._to_env(self.task.action(u, self._planned_state(t)))

    def _update(self, obs: np.ndarray, x: np.ndarray, t: float) -> None:
        start = time.perf_counter()
        try:
            if not np.isfinite(x).all():
                raise ValueError("the observed state has NaN or inf entries")
            plan = self.task.plan(obs, t, self.horizon, self.node_dt, self.config)
            self._plan = plan
            # GNMS: a preparation made with another cost (the task changed) is redone.
            stale = self._prepared is None or not _same_plan(plan, self._prepared)
            restart, self._restart = self._restart, False
            fresh = self.solution is None or self.warm_start == "lqr" or plan.new_goal
            elapsed = round((t - self._t_solve) / self.node_dt)  # nodes since the last plan
            behind = round((t - self._ocp_time) / self.node_dt)  # the solver's trajectory
            if self.asynchronous and not fresh:  # an update may outlast the whole horizon
                fresh = not 0 <= behind < self.horizon
            if restart and not fresh:  # the last valid plan, moved to now, if it covers now
                fresh = not 0 <= elapsed < self.horizon
                if not fresh:
                    last = self.solution
                    self.ocp.set_policy(last.states, last.inputs, last.gains)
                    self.ocp.shift(elapsed)
            if self.method != "gnms" or stale or restart:
                self._apply_cost(plan)
            x0 = (
                x
                if self.predict_lag <= 0 or self.solution is None
                else self.ocp.predict(x, self.predict_lag)
            )
            if fresh:
                self._initialize(x0, plan)
            elif restart:
                if self.method == "gnms":
                    self.ocp.prepare()
            elif self.asynchronous and (self.method != "gnms" or stale):
                self.ocp.shift(behind)  # the latest trajectory, moved on to this start
                if self.method == "gnms":
                    self.ocp.prepare()
            elif self.method != "gnms":
                self.ocp.shift(self.shift_nodes)
            elif stale:
                self.ocp.prepare()
            sol = self._rti(x0, plan, fresh) if self.method == "gnms" else self.ocp.solve(x0)
        except (RuntimeError, ValueError) as e:
            sol = Solution(
                np.empty(0),
                np.empty(0),
                np.empty(0),
                self.node_dt,
                {"status": f"error: {e}", "iterations": 0, "cost": np.nan},
            )
        ok, seconds = sol.ok, time.perf_counter() - start
        self._ocp_time = t
        delay = self._compute_delay(seconds) if self.asynchronous else 0.0
        now = self._steps * self.control_dt  # the env's clock (asynchronous bookkeeping)
        if ok and self.asynchronous:
            self._pending = (sol, t, now + delay)
        elif ok:
            self.solution, self._t_solve = sol, t
        else:
            self.failures += 1
            self._restart = True  # the solver state is unusable: restart from the last plan
        if self.asynchronous:
            self._busy_until = now + delay  # a failed update took its time too
        self.solves.append(
            SolveRecord(
                t=t,
                seconds=seconds,
                iterations=int(sol.info.get("iterations", 0)),
                cost=float(sol.info.get("cost", np.nan)),
                ok=ok,
                status=str(sol.info.get("status", "")),
                horizon=self.horizon * self.node_dt,
                states=sol.states.copy() if self.record and ok else None,
                gains=sol.gains.copy() if self.record and ok else None,
                phase={k: float(v) for k, v in sol.info.get("time", {}).items()},
                delay=delay,
            )
        )

    def _initialize(self, x0: np.ndarray, plan: Plan) -> None:
        """The solver's start at a fresh plan: the LQR about the goal (Algorithm 2), or
        the goal input held, from ``x0``."""
        if self.Q_lqr is None:
            self.ocp.set_policy(x0, plan.goal_input, np.zeros((self.task.model.nu, x0.size)))
        else:
            self.ocp.initialize_lqr(x0, plan.goal_input, self.Q_lqr, self.R)

    def _rti(self, x0: np.ndarray, plan: Plan, fresh: bool) -> Solution:
        """GNMS's real-time iteration from ``x0``, guarded against a diverged step. One
        that fails, or whose plan costs more than ``DIVERGED_COST_RATIO`` times the
        costliest plan accepted since the last fresh one, is taken again from the
        initial policy at ``x0`` (as at a fresh plan); if that one diverges too, the
        update fails and the last plan goes on acting. A full Gauss-Newton step has no
        line search: on Ballbot-GoTo under ``harsh`` one planned through 2 rad of tilt,
        the next through 220 rad, and every backward sweep failed after it."""
        scale = None if fresh else self._rti_cost

        def diverged(sol: Solution) -> bool:
            cost = float(sol.info.get("cost", np.nan))
            return scale is not None and not cost <= DIVERGED_COST_RATIO * scale

        sol = self.ocp.rti(x0)
        if not fresh and (not sol.ok or diverged(sol)):
            self.reinitializations += 1
            self._initialize(x0, plan)
            sol = self.ocp.rti(x0)
            if sol.ok and diverged(sol):  # not ok: the last plan acts
                cost = sol.info["cost"]
                sol.info["status"] = (
                    f"error: the real-time step diverged (cost {cost:.4g}, the costliest "
                    f"plan since the last fresh one {scale:.4g})"
                )
        if sol.ok:
            self._rti_cost = max(scale or 0.0, float(sol.info["cost"]))
        return sol

    def _apply_cost(self, plan: Plan) -> None:
        # The weights change with the terminal cost only: the LQR at the goal (Paper I),
        # or a fixed H, set once per episode.
        key = ()
        if self.H_fixed is None:
            key = tuple(np.round(plan.goal, 9)) + tuple(np.round(plan.goal_input, 9))
        if key != self._goal_key:
            if self.H_fixed is None:
                K, self._H = self.ocp.lqr(plan.goal, plan.goal_input, self.Q_lqr, self.R)
                self._fallback_gain = K
            else:
                self._H = self.H_fixed
            self.ocp.set_weights(self.Q, self.R, self._H, self.task.angles)
            self._goal_key = key
        self.ocp.set_reference(plan.x_ref, plan.u_ref)
        self.ocp.set_waypoints(plan.waypoints)

    def _planned_state(self, t: float) -> np.ndarray | None:
        """The state the latest plan expects at ``t`` (joint targets of ``pd_ff``)."""
        if self.solution is None:
            return None
        return self.solution.state(t - self._t_solve + self.control_dt)

    def _control(self, x: np.ndarray, t: float) -> np.ndarray:
        lo, hi = self.task.input_limits
        u = None
        if self.solution is not None and not self.task.feedback:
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
        delays = np.array([s.delay for s in self.solves]) if self.solves else np.zeros(0)
        pct = (lambda q: float(np.percentile(secs, q))) if secs.size else (lambda q: float("nan"))
        return {
            "solves": len(self.solves),
            "failures": self.failures,
            "fallback_steps": self.fallbacks,
            "rejected_observations": self.rejected,
            "reinitializations": self.reinitializations,
            "solve_time_median": pct(50),
            "solve_time_p95": pct(95),
            "solve_time_max": float(secs.max()) if secs.size else float("nan"),
            "iterations_mean": float(its.mean()) if its.size else float("nan"),
            "method": self.method,
            "horizon": self.horizon * self.node_dt,
            "mode": "asynchronous" if self.asynchronous else "synchronous",
            "latency": self.latency,
            "compute_scale": self.compute_scale,
            "plan_delay_mean": float(delays.mean()) if delays.size else float("nan"),
            "plan_delay_max": float(delays.max()) if delays.size else float("nan"),
        }


def _rejection(obs: np.ndarray) -> str | None:
    """Why an observation is rejected, or None."""
    if not np.isfinite(obs).all():
        return "it has NaN or inf entries"
    if obs.size and float(np.abs(obs).max()) > OBS_LIMIT:
        return f"it has entries beyond +-{OBS_LIMIT:g}"
    return None


def _same_plan(a: Plan, b: Plan) -> bool:
    """Whether two plans set the same cost, up to ``PLAN_TOLERANCE``: a GNMS update keeps
    the preparation made for a plan that differs by less (as a real-time iteration keeps
    its prepared problem while an estimate such as the ground height drifts), and
    prepares again, a whole linearization, for one that differs by more."""

    def close(u: Any, v: Any) -> bool:
        if u is v:  # a task's constant arrays (nominal input, weights) are shared
            return True
        u, v = np.asarray(u), np.asarray(v)
        return u.shape == v.shape and bool((np.abs(u - v) <= PLAN_TOLERANCE).all())

    return (
        close(a.x_ref, b.x_ref)
        and close(a.u_ref, b.u_ref)
        and close(a.goal, b.goal)
        and len(a.waypoints) == len(b.waypoints)
        and all(
            abs(w.time - v.time) <= PLAN_TOLERANCE
            and close(w.state, v.state)
            and close(w.weight, v.weight)
            and w.spread == v.spread
            for w, v in zip(a.waypoints, b.waypoints, strict=True)
        )
    )
