"""The optimal control problem and its solvers: SLQ/iLQR and GNMS on the compiled core.

A problem is a model (``nocgym.controllers._nmpc`` model: continuous flow with exact
Jacobians, or a discrete linear model), a horizon of ``horizon`` nodes ``dt`` apart, an
integrator (``euler``, ``rk4``, ``symplectic_euler``; ``substeps`` integrator steps per
node, exact discrete sensitivities through all of them) and a cost

    J = e_N' H e_N / 2 + sum_k dt [ e_k' Q e_k / 2 + v_k' R v_k / 2
                                    + sum_p w_p(t_k) (x_k - x_p)' W_p (x_k - x_p) / 2
                                    + gain * soft(x_k, u_k) ]

with ``e = x - x_ref`` (angles wrapped), ``v = u - u_ref``, the Gaussian-in-time
waypoint weights ``w_p(t) = sqrt(rho_p / 2 pi) exp(-rho_p (t - t_p)^2 / 2)`` of thesis
eq. 3.5, and squared-hinge soft bounds on states and inputs whose gain grows by
``growth`` every iteration (Paper III: gamma_i = gamma_0^i). Inputs are also clamped to
hard limits in every rollout (the thesis's saturation).

A solve returns a ``Solution``: the time-varying affine policy
``u = u[k] + K[k] (x - x[k])``, the trajectories and diagnostics. Python calls the
compiled solver once per solve; every per-node loop runs in C++.

Every solver loop is bounded: a solve runs at most ``max_iterations`` iterations, each
with at most ``max_line_search`` trial steps (the smallest step is
``alpha_decay ** -(max_line_search - 1)``, 1/512 by default; no descent there ends the
solve), over ``horizon`` nodes of ``substeps`` integrator steps; the DARE of the LQR
stops after 100 doubling steps; ``predict`` runs at most the horizon.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nocgym.controllers import _nmpc

INTEGRATORS = ("euler", "rk4", "symplectic_euler", "discrete")
METHODS = ("ilqr", "gnms")
LINEARIZATIONS = ("substep", "node")


@dataclass(frozen=True)
class Waypoint:
    """A state to pass near at time ``time`` [s from the solve], eq. 3.5."""

    state: np.ndarray
    weight: np.ndarray  # (nx, nx), or (nx,) for a diagonal
    time: float
    spread: float  # rho [1/s^2]: the Gaussian's precision in time


@dataclass
class Solution:
    """What a solve designed: ``u = inputs[k] + gains[k] (x - states[k])`` at node k."""

    states: np.ndarray  # (N + 1, nx)
    inputs: np.ndarray  # (N, nu)
    gains: np.ndarray  # (N, nu, nx)
    dt: float
    info: dict[str, Any] = field(default_factory=dict)

    def node(self, t: float) -> int:
        """The node whose interval holds time ``t`` [s after the solve]."""
        return int(min(max(t / self.dt + 1e-9, 0), len(self.inputs) - 1))

    def state(self, t: float) -> np.ndarray:
        """The planned state at time ``t`` [s after the solve] (linear between nodes)."""
        s = min(max(t / self.dt, 0.0), len(self.states) - 1.0)
        k = min(int(s), len(self.states) - 2)
        return self.states[k] + (s - k) * (self.states[k + 1] - self.states[k])

    def control(self, t: float, x: np.ndarray) -> np.ndarray:
        """The policy's input at time ``t`` after the solve for the state ``x``."""
        k = self.node(t)
        return self.inputs[k] + self.gains[k] @ (x - self.states[k])

    @property
    def ok(self) -> bool:
        return bool(self.info.get("status", "").startswith("ok")) and bool(
            np.isfinite(self.inputs).all()
            and np.isfinite(self.gains).all()
            and np.isfinite(self.states).all()
        )


def _matrix(w: Any, n: int, name: str) -> np.ndarray:
    a = np.asarray(w, dtype=np.float64)
    if a.ndim == 1:
        if a.shape != (n,):
            raise ValueError(f"{name}: a diagonal needs {n} entries, got {a.shape[0]}")
        a = np.diag(a)
    if a.shape != (n, n):
        raise ValueError(f"{name} must be ({n}, {n}) or its diagonal, got {a.shape}")
    if not np.isfinite(a).all():
        raise ValueError(f"{name} has NaN or inf entries")
    return a


class OptimalControlProblem:
    """A discretized OCP and the solver state that warm starts the next solve.

    ``method`` picks SLQ/iLQR (``"ilqr"``: single shooting, feedback rollout, line
    search) or GNMS (``"gnms"``: multiple shooting with defects; ``rti`` runs its
    real-time iteration split into ``rti`` (feedback) and ``prepare`` (preparation)).
    """

    def __init__(
        self,
        model: _nmpc.Model,
        horizon: int,
        dt: float,
        integrator: str = "rk4",
        substeps: int = 1,
        method: str = "ilqr",
        fixed_size: bool = True,
    ) -> None:
        if integrator not in INTEGRATORS:
            raise ValueError(f"unknown integrator {integrator!r}; choose from {INTEGRATORS}")
        if method not in METHODS:
            raise ValueError(f"unknown method {method!r}; choose from {METHODS}")
        self.model, self.method = model, method
        self.nx, self.nu = model.nx, model.nu
        self.solver = _nmpc.Solver(
            model, int(horizon), float(dt), integrator, int(substeps), fixed_size
        )
        self.horizon, self.dt = int(horizon), float(dt)
        self.Q = np.zeros((self.nx, self.nx))
        self.R = np.eye(self.nu)
        self.H = np.zeros((self.nx, self.nx))

    # -- cost -----------------------------------------------------------------------------
    def set_cost(
        self,
        Q: Any,
        R: Any,
        H: Any,
        x_ref: Any,
        u_ref: Any,
        angles: Any = None,
    ) -> None:
        """Quadratic tracking: weights (matrices or diagonals) and references, each a
        single vector or a trajectory ((N + 1, nx) states, (N, nu) inputs).
        ``set_weights`` and ``set_reference`` set each half alone."""
        self.set_weights(Q, R, H, angles)
        self.set_reference(x_ref, u_ref)

    def set_weights(self, Q: Any, R: Any, H: Any, angles: Any = None) -> None:
        """The cost's weights (matrices or diagonals) and the state entries that are
        angles (their errors wrap at +-pi)."""
        n, m = self.nx, self.nu
        self.Q, self.R, self.H = _matrix(Q, n, "Q"), _matrix(R, m, "R"), _matrix(H, n, "H")
        self.solver.set_weights(self.Q, self.R, self.H)
        if angles is not None:
            mask = np.zeros(n)
            mask[list(angles)] = 1.0
            self.solver.set_angles(mask)

    def set_reference(self, x_ref: Any, u_ref: Any) -> None:
        """The references the weights track: a single vector or a trajectory each."""
        n, m, N = self.nx, self.nu, self.horizon
        xr = np.broadcast_to(np.asarray(x_ref, dtype=np.float64), (N + 1, n))
        ur = np.broadcast_to(np.asarray(u_ref, dtype=np.float64), (N, m))
        self.solver.set_reference(np.ascontiguousarray(xr), np.ascontiguousarray(ur))

    def set_waypoints(self, waypoints: list[Waypoint]) -> None:
        self.solver.set_waypoints(
            [
                (
                    np.asarray(w.state, float),
                    _matrix(w.weight, self.nx, "waypoint weight"),
                    float(w.time),
                    float(w.spread),
                )
                for w in waypoints
            ]
        )

    def set_state_bounds(self, lower: Any, upper: Any, weight: Any) -> None:
        """Soft box on the states: weight 0 leaves a state free."""
        n = self.nx
        self.solver.set_state_bounds(
            *(np.broadcast_to(np.asarray(a, float), (n,)).copy() for a in (lower, upper, weight))
        )

    def set_input_bounds(self, lower: Any, upper: Any, weight: Any) -> None:
        """Soft box on the inputs (inside the hard clamp, to keep rollouts off it)."""
        m = self.nu
        self.solver.set_input_bounds(
            *(np.broadcast_to(np.asarray(a, float), (m,)).copy() for a in (lower, upper, weight))
        )

    def set_input_limits(self, lower: Any, upper: Any) -> None:
        """Hard limits: every rollout saturates the inputs there."""
        m = self.nu
        self.solver.set_clamp(
            *(np.broadcast_to(np.asarray(a, float), (m,)).copy() for a in (lower, upper))
        )

    def set_soft_gain(self, initial: float = 1.0, growth: float = 3.0, maximum: float = 1e8):
        self.solver.set_soft_gain(initial, growth, maximum)

    def set_options(
        self,
        max_iterations: int = 5,
        tolerance: float = 1e-3,
        max_line_search: int = 10,
        alpha_decay: float = 2.0,
    ) -> None:
        self.solver.set_options(max_iterations, tolerance, max_line_search, alpha_decay)

    def set_threads(self, threads: int) -> None:
        """Threads for the sensitivities and the cost quadratization (per node, OpenMP)."""
        self.solver.set_threads(int(threads))

    def set_linearization(self, linearization: str) -> None:
        """Where the dynamics are linearized for a node's sensitivities: ``"substep"``
        (default) at every integrator step, chained exactly, or ``"node"`` once, at the
        node's middle substep, and carried over all its substeps (``A = a^S``,
        ``B = sum a^i b``). ``"node"`` evaluates the model's derivatives once per node
        instead of ``substeps`` times; rollouts and defects stay exact, the sensitivities
        are an approximation (Gauss-Newton with an inexact Jacobian)."""
        if linearization not in LINEARIZATIONS:
            raise ValueError(
                f"unknown linearization {linearization!r}; choose from {LINEARIZATIONS}"
            )
        self.solver.set_node_linearization(linearization == "node")

    # -- initial policies (thesis Algorithm 2) ------------------------------------------
    def lqr(self, x: Any, u: Any, Q: Any = None, R: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Infinite-horizon LQR about (x, u) on the node step: gain K (u = u + K dx) and
        the Riccati solution P, for stage weights dt Q, dt R (the OCP's by default)."""
        Q = self.Q if Q is None else _matrix(Q, self.nx, "Q")
        R = self.R if R is None else _matrix(R, self.nu, "R")
        return self.solver.lqr(np.asarray(x, float), np.asarray(u, float), Q, R)

    def set_policy(self, states: Any, inputs: Any, gains: Any) -> None:
        """The policy the next solve starts from (broadcast over the horizon)."""
        N, n, m = self.horizon, self.nx, self.nu
        self.solver.set_trajectory(
            np.ascontiguousarray(np.broadcast_to(np.asarray(states, float), (N + 1, n))),
            np.ascontiguousarray(np.broadcast_to(np.asarray(inputs, float), (N, m))),
            np.ascontiguousarray(np.broadcast_to(np.asarray(gains, float), (N, m, n))),
        )

    def initialize_lqr(self, x0: Any, u0: Any, Q: Any = None, R: Any = None) -> np.ndarray:
        """Starts from the LQR that stabilizes (x0, u0) (Algorithm 2); returns its gain."""
        K, _ = self.lqr(x0, u0, Q, R)
        self.set_policy(x0, u0, K)
        return K

    # -- solving --------------------------------------------------------------------------
    def solve(self, x0: Any) -> Solution:
        """Solves from ``x0`` with the configured method, warm started from the current
        policy (iLQR) or trajectories (GNMS)."""
        x0 = np.asarray(x0, dtype=np.float64)
        info = (self.solver.solve_ilqr if self.method == "ilqr" else self.solver.solve_gnms)(x0)
        return self.solution(info)

    def rti(self, x0: Any) -> Solution:
        """GNMS real-time iteration: the feedback phase from ``x0``."""
        return self.solution(self.solver.rti(np.asarray(x0, dtype=np.float64)))

    def prepare(self) -> float:
        """GNMS preparation phase for the next ``rti``; returns its time [s]."""
        return self.solver.prepare()

    def shift(self, nodes: int) -> None:
        """Moves the warm start ``nodes`` ahead (the MPC advanced that far)."""
        self.solver.shift(int(nodes))

    def predict(self, x0: Any, duration: float) -> np.ndarray:
        """The state after running the current policy ``duration`` s from ``x0``;
        ``duration`` in [0, horizon x dt] (at most the horizon's integrator steps)."""
        duration = float(duration)
        span = self.horizon * self.dt
        if not 0.0 <= duration <= span * (1 + 1e-12):
            raise ValueError(
                f"predict: duration must be in [0, {span:g}] s (the horizon), got {duration!r}"
            )
        return self.solver.predict(np.asarray(x0, dtype=np.float64), duration)

    def solution(self, info: dict[str, Any]) -> Solution:
        s = self.solver
        return Solution(s.states, s.inputs, s.gains, self.dt, info)

    def cost(self, states: Any, inputs: Any) -> float:
        return self.solver.cost(np.asarray(states, float), np.asarray(inputs, float))
