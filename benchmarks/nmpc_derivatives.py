"""Analytic vs finite-difference model derivatives in the solver (thesis Paper V).

The models' analytic Jacobians (hand-derived for the hexrotor, generated code for the
ballbot) against central differences (``model.finite_differences = True``: 2 (nx + nu)
flow evaluations per Jacobian). A single ``model.jacobian`` call from Python costs
mostly the call itself, so the main figure is the linearization pass of the solver
(``info["time"]["sensitivities"]``: every node's step sensitivities plus the cost
quadratization) while solving one fixed problem with each setting, per pass and node,
with RK4 (4 Jacobians per node, the benchmark setting) and explicit Euler (1 Jacobian
per node, closest to the Jacobian alone). The solves run a fixed 5 iterations
(tolerance 0) so both settings do the same work; the settings run in turns, figures are
medians over repeats. Also: the whole solve with the published options (iterations to
convergence and time) and the accuracy of the differences (Jacobian errors along the
solution and the effect on the solution).

Problems: hexrotor - the window OCP from a state of a recorded MPC flight (4 s, 400
nodes, ``nmpc_flight``); ballbot - GoTo 1 m ahead and 0.5 m left from rest (the
published ballbot-goto cost, 1.5 s, 150 nodes, LQR terminal cost and initial policy).

Reference: the thesis reports Auto-Diff codegen derivatives 10-40x faster than
numerical differences for rigid-body models (single derivative timings, Paper V). The
like-for-like figure is ``jacobian_compiled``: one Jacobian evaluation timed in
compiled code (``model.time_jacobian``), analytic vs central differences, at states
along the solution; the target is checked on it. The linearization pass adds the
integrator's sensitivity chain, which costs the same with either derivative.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

from benchmarks.nmpc_flight import NODE_DT, load, machine, record_flight
from nocgym.controllers import _nmpc
from nocgym.controllers.mpc import load_cost
from nocgym.controllers.ocp import OptimalControlProblem
from nocgym.io import write_json_atomic

RESULTS = Path(__file__).parent / "results" / "nmpc_derivatives.json"
THESIS_RANGE = (10.0, 40.0)


class Fixed:
    """One fixed OCP of a model: ``solve(fd, integrator)`` from the same initial policy."""

    def __init__(
        self, model, nodes, Q, R, H, x_ref, u_ref, waypoints, limits, x0, u0, Q_lqr, angles, options
    ) -> None:
        self.model, self.nodes, self.x0, self.u0 = model, nodes, x0, u0
        self.Q_lqr, self.R, self.options = Q_lqr, R, options
        self.ocps = {}
        for integrator in ("rk4", "euler"):
            ocp = OptimalControlProblem(model, nodes, NODE_DT, integrator)
            ocp.set_cost(Q, R, H, x_ref, u_ref, angles)
            ocp.set_waypoints(waypoints)
            ocp.set_input_limits(*limits)
            self.ocps[integrator] = ocp

    def solve(self, fd: bool, integrator: str = "rk4", fixed_iterations: int | None = 5):
        ocp = self.ocps[integrator]
        if fixed_iterations:
            ocp.set_options(fixed_iterations, 0.0)
        else:
            ocp.set_options(*self.options)
        ocp.initialize_lqr(self.x0, self.u0, self.Q_lqr, self.R)
        self.model.finite_differences = fd
        try:
            t0 = time.perf_counter()
            sol = ocp.solve(self.x0)
            seconds = time.perf_counter() - t0
        finally:
            self.model.finite_differences = False
        if not sol.ok:
            raise RuntimeError(f"{self.model.name} solve failed: {sol.info['status']}")
        return sol, seconds


def hexrotor_problem() -> Fixed:
    flight = record_flight()
    p = flight.policy
    s = flight.samples[len(flight.samples) // 3]  # on the way to the window
    cfg = p.config["solver"]
    _, H = OptimalControlProblem(p.task.model, 1, NODE_DT).lqr(
        s.plan.goal, s.plan.goal_input, p.Q_lqr, p.R
    )
    return Fixed(
        p.task.model,
        400,
        p.Q,
        p.R,
        H,
        s.plan.x_ref,
        s.plan.u_ref,
        s.plan.waypoints,
        p.task.input_limits,
        s.x0,
        s.plan.goal_input,
        p.Q_lqr,
        p.task.angles,
        (int(cfg["max_iterations"]), float(cfg["tolerance"])),
    )


def ballbot_problem() -> Fixed | None:
    """None while the ballbot model is not built into the compiled core."""
    try:
        from nocgym.controllers.models.ballbot import ballbot_parameters
    except ImportError:
        return None
    if not hasattr(_nmpc, "BallbotModel"):
        return None
    env = gym.make("nocgym/Ballbot-GoTo-v0", action_mode="torque")
    spec = env.unwrapped.nominal_model()
    env.close()
    model = _nmpc.BallbotModel(ballbot_parameters(spec))
    cfg = load_cost("ballbot-goto")
    s, c = cfg["solver"], cfg["cost"]
    nodes = round(float(s["horizon"]) / NODE_DT)
    Q, R, Q_lqr = np.diag(c["Q"]), np.diag(c["R"]), np.diag(c["Q_lqr"])
    goal = np.zeros(10)
    goal[:2] = (1.0, 0.5)
    u0 = np.zeros(3)
    _, H = OptimalControlProblem(model, 1, NODE_DT).lqr(goal, u0, Q_lqr, R)
    limits = (np.full(3, -spec.torque_limit), np.full(3, spec.torque_limit))
    return Fixed(
        model,
        nodes,
        Q,
        R,
        H,
        goal,
        u0,
        [],
        limits,
        np.zeros(10),
        u0,
        Q_lqr,
        (4,),
        (int(s["max_iterations"]), float(s["tolerance"])),
    )


def python_call_us(model, x, u, n: int, repeats: int) -> dict[str, float]:
    """Mean us per Python call of ``model.jacobian`` (each setting) and ``model.flow``."""
    samples = {"analytic": [], "finite_differences": [], "flow": []}
    for _ in range(repeats):
        for name in samples:
            model.finite_differences = name == "finite_differences"
            call = model.flow if name == "flow" else model.jacobian
            t0 = time.perf_counter()
            for _ in range(n):
                call(x, u)
            samples[name].append((time.perf_counter() - t0) / n * 1e6)
        model.finite_differences = False
    return {k: statistics.median(v) for k, v in samples.items()}


def accuracy(prob: Fixed, sol) -> dict[str, float]:
    """FD vs analytic Jacobians of the flow at every node of ``sol``."""
    m = prob.model
    abs_err, rel_err = [], []
    for x, u in zip(sol.states[:-1], sol.inputs, strict=True):
        A, B = m.jacobian(x, u)
        m.finite_differences = True
        Af, Bf = m.jacobian(x, u)
        m.finite_differences = False
        J, Jf = np.hstack([A, B]), np.hstack([Af, Bf])
        abs_err.append(np.abs(J - Jf).max())
        rel_err.append(np.linalg.norm(J - Jf) / max(np.linalg.norm(J), 1e-300))
    return {
        "jacobian_max_abs_error": float(max(abs_err)),
        "jacobian_rel_frobenius_error_median": float(np.median(rel_err)),
        "jacobian_rel_frobenius_error_max": float(max(rel_err)),
        "fd_step": float(m.fd_step),
    }


def compiled_jacobian(model, sol, repeats: int) -> dict:
    """ns per Jacobian evaluation in C++, analytic vs finite differences, in turns, at
    nine states along the solution (median over states and repeats). The speedup is the
    median of the ratios of back-to-back pairs: the machine's speed drifts between
    pairs, hardly within one."""
    picks = np.linspace(0, len(sol.inputs) - 1, 9).astype(int)
    times = {False: [], True: []}
    for _ in range(repeats):
        for k in picks:
            for fd in (False, True):
                model.finite_differences = fd
                times[fd].append(model.time_jacobian(sol.states[k], sol.inputs[k], 2000))
    model.finite_differences = False
    an, fd = (1e9 * statistics.median(times[f]) for f in (False, True))
    pairs = [f / a for a, f in zip(times[False], times[True], strict=True)]
    return {
        "analytic_ns": an,
        "finite_differences_ns": fd,
        "speedup": statistics.median(pairs),
        "speedup_pairs_p10_p90": [float(np.percentile(pairs, 10)), float(np.percentile(pairs, 90))],
    }


def measure(prob: Fixed, repeats: int) -> dict:
    nx, nu = prob.model.nx, prob.model.nu
    out: dict = {"nodes": prob.nodes, "nx": nx, "nu": nu, "flows_per_fd_jacobian": 2 * (nx + nu)}
    passes = {(i, fd): [] for i in ("rk4", "euler") for fd in (False, True)}
    fixed_solve = {fd: [] for fd in (False, True)}
    converged = {fd: [] for fd in (False, True)}
    sols = {}
    for _ in range(repeats):
        for integrator in ("rk4", "euler"):
            for fd in (False, True):
                sol, sec = prob.solve(fd, integrator)
                it = sol.info["iterations"]
                passes[integrator, fd].append(sol.info["time"]["sensitivities"] / it / prob.nodes)
                if integrator == "rk4":
                    fixed_solve[fd].append(sec / it)
        for fd in (False, True):
            sol, sec = prob.solve(fd, "rk4", fixed_iterations=None)
            converged[fd].append((sec, sol))
            sols[fd] = sol
    for integrator in ("rk4", "euler"):
        an = statistics.median(passes[integrator, False]) * 1e6
        fd = statistics.median(passes[integrator, True]) * 1e6
        out[f"linearization_{integrator}"] = {
            "analytic_us_per_node": an,
            "finite_differences_us_per_node": fd,
            "speedup": fd / an,
            "jacobians_per_node": 4 if integrator == "rk4" else 1,
        }
    an, fd = (statistics.median(fixed_solve[f]) * 1e3 for f in (False, True))
    out["solve_ms_per_iteration_rk4"] = {
        "analytic": an,
        "finite_differences": fd,
        "speedup": fd / an,
    }
    conv = {}
    for f, name in ((False, "analytic"), (True, "finite_differences")):
        secs = [s for s, _ in converged[f]]
        sol = converged[f][-1][1]
        conv[name] = {
            "ms_median": 1e3 * statistics.median(secs),
            "iterations": int(sol.info["iterations"]),
            "converged": bool(sol.info["converged"]),
            "cost": float(sol.info["cost"]),
        }
    conv["speedup"] = conv["finite_differences"]["ms_median"] / conv["analytic"]["ms_median"]
    a, b = sols[False], sols[True]
    out["published_options_solve"] = conv
    out["accuracy"] = accuracy(prob, a) | {
        "solution_cost_rel_diff": float(abs(b.info["cost"] / a.info["cost"] - 1)),
        "solution_input_max_abs_diff": float(np.abs(a.inputs - b.inputs).max()),
    }
    out["jacobian_compiled"] = compiled_jacobian(prob.model, a, repeats)
    x, u = a.states[len(a.states) // 2], a.inputs[len(a.inputs) // 2]
    calls = python_call_us(prob.model, x, u, 2000 if repeats > 2 else 500, repeats)
    out["python_call_us"] = calls | {
        "speedup": calls["finite_differences"] / calls["analytic"],
        "note": "one model.jacobian call from Python: the binding's conversions dominate "
        "(compare model.flow, a single flow evaluation)",
    }
    return out


def main(quick: bool = False) -> bool:
    load_before = load()
    repeats = 2 if quick else 9
    results = {"hexrotor": measure(hexrotor_problem(), repeats)}
    ballbot = ballbot_problem()
    results["ballbot"] = measure(ballbot, repeats) if ballbot is not None else {"available": False}
    load_after = load()
    # the thesis's low end, on single Jacobian evaluations (as Paper V timed them)
    passed = {
        f"{name}_jacobian_speedup_at_least_{THESIS_RANGE[0]:.0f}x": r["jacobian_compiled"][
            "speedup"
        ]
        >= THESIS_RANGE[0]
        for name, r in results.items()
        if "jacobian_compiled" in r
    }
    write_json_atomic(
        RESULTS,
        {
            "benchmark": "nmpc_derivatives",
            "quick": quick,
            "repeats": repeats,
            "results": results,
            "thesis_speedup_range": THESIS_RANGE,
            "passed": passed,
            "load": {"before": load_before, "after": load_after},
            "machine": machine(),
        },
    )
    print("analytic vs finite-difference derivatives (us per node and linearization pass):")
    for name, r in results.items():
        if "linearization_rk4" not in r:
            print(f"  {name}: model not available")
            continue
        for integ in ("rk4", "euler"):
            lin = r[f"linearization_{integ}"]
            print(
                f"  {name:<8} {integ:<5} analytic {lin['analytic_us_per_node']:7.2f}  "
                f"FD {lin['finite_differences_us_per_node']:7.2f}  "
                f"speedup {lin['speedup']:5.1f}x"
            )
        j = r["jacobian_compiled"]
        print(
            f"  {name:<8} one Jacobian (compiled): analytic {j['analytic_ns']:.0f} ns, "
            f"FD {j['finite_differences_ns']:.0f} ns, speedup {j['speedup']:.1f}x"
        )
        c = r["published_options_solve"]
        print(
            f"  {name:<8} solve to convergence: analytic {c['analytic']['ms_median']:.2f} ms "
            f"({c['analytic']['iterations']} it), FD {c['finite_differences']['ms_median']:.2f} "
            f"ms ({c['finite_differences']['iterations']} it), {c['speedup']:.1f}x"
        )
        a = r["accuracy"]
        print(
            f"  {name:<8} FD Jacobian rel. error median "
            f"{a['jacobian_rel_frobenius_error_median']:.1e}, max abs "
            f"{a['jacobian_max_abs_error']:.1e}; solution cost diff "
            f"{a['solution_cost_rel_diff']:.1e}"
        )
    for key, ok in passed.items():
        print(f"  {key}: {'ok' if ok else 'MISSED'}")
    print(f"  load {load_before['1min']:.2f} -> {load_after['1min']:.2f}")
    print(f"wrote {RESULTS}")
    return all(passed.values())


if __name__ == "__main__":
    import sys

    raise SystemExit(0 if main(quick="--quick" in sys.argv) else 1)
