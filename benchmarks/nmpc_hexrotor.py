"""The thesis's solver benchmark (Paper I, Figs. 3.7 and 3.8) on the hexrotor window task.

A full MPC update is Algorithm 2: the LQR about the goal (its Riccati solution is the
terminal cost H), the task cost from the observation, the LQR about the current state
as the initial policy, then SLQ/iLQR to convergence (at most 5 iterations) - the cost
file's integrator at 10 ms nodes, 4 s horizon (400 nodes). The start states and task
costs are those of a recorded ``MPCPolicy`` flight through the window
(``nmpc_flight``), so the problems are the ones the controller meets. Every state is
re-solved ``repeats`` times, the repeats in turns over the whole flight; a state's
figure is the median of its repeats, and the reported median / p95 are over the states.

Also: the policy lag (the update time) against the horizon, 0.5 to 4 s, with a linear
fit and a plot like Fig. 3.7 (``results/nmpc_policy_lag.png``), the time split of the
update by phase (Fig. 3.8), and the GNMS real-time iteration at 4 s: its feedback phase
(the critical path from a new state) and its preparation phase.

Target: a full update in at most 2.5 ms (median) at 4 s.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np

from benchmarks.nmpc_flight import (
    NODE_DT,
    Sample,
    WindowProblem,
    load,
    machine,
    pct,
    record_flight,
)
from nocgym.io import write_json_atomic

RESULTS = Path(__file__).parent / "results" / "nmpc_hexrotor.json"
PLOT = Path(__file__).parent / "results" / "nmpc_policy_lag.png"
HORIZONS = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0)  # s
TARGET_MS = 2.5
PHASES = (
    "lqr_goal",
    "lqr_initial",
    "cost_setup",
    "rollout",
    "sensitivities",
    "backward",
    "line_search",
)


def per_state_median(samples: list[list[dict]], key: str) -> list[float]:
    return [statistics.median(r[key] for r in reps) for reps in samples]


def iterations_summary(its: list[int], converged: list[bool]) -> dict:
    return {
        "mean": float(np.mean(its)),
        "median": float(np.median(its)),
        "max": int(max(its)),
        "histogram": {str(k): int(v) for k, v in enumerate(np.bincount(its)) if v},
        "converged_fraction": float(np.mean(converged)),
    }


def gnms_rti(flight, samples: list[Sample], nodes: int, repeats: int) -> dict:
    """GNMS real-time iterations along the flight: prepare (with the next task cost, after
    shifting one node) then the feedback phase from the next recorded state."""
    prob = WindowProblem(flight, nodes, method="gnms")
    ocp = prob.ocp
    H = prob.terminal_cost(samples[0].plan)
    feedback, feedback_call, preparation = [], [], []
    for _ in range(repeats):
        first = samples[0]
        prob.set_task(first.plan, H)
        ocp.initialize_lqr(first.x0, first.plan.goal_input, prob.Q_lqr, prob.R)
        ocp.rti(first.x0)  # the first one prepares itself
        for s in samples[1:]:
            ocp.shift(1)
            prob.set_task(s.plan, H)
            preparation.append(ocp.prepare())
            t0 = time.perf_counter()
            sol = ocp.rti(s.x0)
            feedback_call.append(time.perf_counter() - t0)
            feedback.append(sol.info["time"]["feedback"])
            if not sol.ok:
                raise RuntimeError(f"GNMS RTI failed: {sol.info['status']}")
    ms = lambda v: {"median": 1e3 * statistics.median(v), "p95": 1e3 * pct(v, 95)}  # noqa: E731
    return {
        "horizon_s": nodes * NODE_DT,
        "nodes": nodes,
        "iterations": len(feedback),
        "feedback_phase_ms": ms(feedback),
        "rti_call_ms": ms(feedback_call),
        "preparation_phase_ms": ms(preparation),
        "note": "feedback phase: the solver's own timer (forward pass of the prepared LQ step "
        "from the new state); rti_call adds the cost evaluation and the Python call",
    }


def full_update(flight, samples: list[Sample], repeats: int, threads: int = 1) -> dict:
    """The 4 s full update over ``samples`` (median over repeats per state), on its own:
    for the figures beside the main one (two threads, the hardware-aware model)."""
    prob = WindowProblem(flight, 400, threads=threads)
    runs: list[list[dict]] = [[] for _ in samples]
    its = []
    for r in range(repeats):
        for i, s in enumerate(samples):
            sol, times = prob.update(s)
            if not sol.ok:
                raise RuntimeError(f"solve from state {i} failed: {sol.info['status']}")
            runs[i].append(times)
            if r == 0:
                its.append(int(sol.info["iterations"]))
    total = per_state_median(runs, "total")
    return {
        "states": len(samples),
        "repeats": repeats,
        "threads": threads,
        "state_size": prob.task.model.nx,
        "integrator": prob.integrator,
        "full_update_ms": {"median": 1e3 * statistics.median(total), "p95": 1e3 * pct(total, 95)},
        "phase_median_ms": {k: 1e3 * statistics.median(per_state_median(runs, k)) for k in PHASES},
        "iterations_mean": float(np.mean(its)),
    }


def plot(lag: dict, fit: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h = np.array(lag["horizon_s"])
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(h, lag["median_ms"], "o-", label="median full update (wall)")
    ax.fill_between(h, lag["p25_ms"], lag["p75_ms"], alpha=0.25, label="25-75 % of states")
    ax.plot(h, lag["cpu_median_ms"], "s--", label="median thread CPU time")
    ax.plot(
        h,
        fit["intercept_ms"] + fit["slope_ms_per_s"] * h,
        ":",
        color="k",
        label=f"fit {fit['intercept_ms']:.2f} + {fit['slope_ms_per_s']:.2f} ms/s * T",
    )
    ax.axhline(TARGET_MS, color="r", lw=0.8, label=f"target {TARGET_MS} ms at 4 s")
    ax.set_xlabel("time horizon [s]")
    ax.set_ylabel("policy lag [ms]")
    ax.set_title("SLQ-MPC policy lag, hexrotor window task (10 ms nodes)")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(quick: bool = False) -> bool:
    load_before = load()
    flight = record_flight()
    states = flight.samples
    # quick: every 10th state, 2 repeats; full: every state at 4 s, every 5th per horizon
    stride_full, stride_lag, repeats = (10, 20, 2) if quick else (1, 5, 5)
    head = states[::stride_full]
    lag_states = states[::stride_lag]
    nodes_of = {h: round(h / NODE_DT) for h in HORIZONS}
    problems = {h: WindowProblem(flight, n) for h, n in nodes_of.items()}
    main_problem = problems[4.0]
    # the 4 s runs: per state, per repeat; the lag runs: per horizon, per state, per repeat
    runs: list[list[dict]] = [[] for _ in head]
    lag_runs = {h: [[] for _ in lag_states] for h in HORIZONS}
    its, conv = [], []
    start = time.perf_counter()
    for r in range(repeats):
        for i, s in enumerate(head):
            sol, times = main_problem.update(s)
            if not sol.ok:
                raise RuntimeError(f"solve from state {i} failed: {sol.info['status']}")
            times["iterations"] = sol.info["iterations"]
            runs[i].append(times)
            if r == 0:
                its.append(int(sol.info["iterations"]))
                conv.append(bool(sol.info["converged"]))
        for i, s in enumerate(lag_states):
            for h in HORIZONS:
                sol, times = problems[h].update(s)
                times["iterations"] = sol.info["iterations"]
                lag_runs[h][i].append(times)
    seconds = time.perf_counter() - start
    load_after = load()

    total = per_state_median(runs, "total")
    cpu = per_state_median(runs, "cpu")
    raw_total = [t["total"] for reps in runs for t in reps]
    phase_ms = {k: 1e3 * statistics.median(per_state_median(runs, k)) for k in PHASES}
    mean_total = float(np.mean(total))
    phase_mean_ms = {k: 1e3 * float(np.mean(per_state_median(runs, k))) for k in PHASES}
    phase_mean_ms["other"] = 1e3 * mean_total - sum(phase_mean_ms.values())
    fractions = {k: v / (1e3 * mean_total) for k, v in phase_mean_ms.items()}
    n_it = np.array(its, dtype=float)
    per_iteration_us_per_node = {
        k: 1e6 * float(np.median(np.array(per_state_median(runs, k)) / n_it)) / 400
        for k in ("sensitivities", "backward", "line_search")
    }
    full = {
        "horizon_s": 4.0,
        "nodes": 400,
        "states": len(head),
        "repeats": repeats,
        "full_update_ms": {
            "median": 1e3 * statistics.median(total),
            "p95": 1e3 * pct(total, 95),
            "max": 1e3 * max(total),
            "p95_all_runs": 1e3 * pct(raw_total, 95),
        },
        "full_update_thread_cpu_ms": {
            "median": 1e3 * statistics.median(cpu),
            "p95": 1e3 * pct(cpu, 95),
        },
        "iterations": iterations_summary(its, conv),
        "phase_median_ms": phase_ms,
        "phase_mean_ms": phase_mean_ms,
        "phase_fraction_of_mean_update": fractions,
        "per_iteration_us_per_node": per_iteration_us_per_node,
        "policy_flight": {
            "success": flight.success,
            "updates": len(states),
            "warm_started_update_median_ms": 1e3 * flight.solve_seconds_median,
        },
    }

    lag = {"horizon_s": list(HORIZONS), "nodes": [nodes_of[h] for h in HORIZONS]}
    for key, name, q in (
        ("total", "median_ms", 50),
        ("total", "p25_ms", 25),
        ("total", "p75_ms", 75),
        ("total", "p95_ms", 95),
        ("cpu", "cpu_median_ms", 50),
    ):
        lag[name] = [1e3 * pct(per_state_median(lag_runs[h], key), q) for h in HORIZONS]
    lag["iterations_mean"] = [
        float(np.mean(per_state_median(lag_runs[h], "iterations"))) for h in HORIZONS
    ]
    lag["states"] = len(lag_states)
    h = np.array(HORIZONS)
    y = np.array(lag["median_ms"])
    slope, intercept = np.polyfit(h, y, 1)
    resid = y - (intercept + slope * h)
    fit = {
        "slope_ms_per_s": float(slope),
        "intercept_ms": float(intercept),
        "r2": float(1 - resid.var() / y.var()),
        "slope_us_per_node": float(slope) * NODE_DT * 1e3,
    }
    c_slope, c_intercept = np.polyfit(h, np.array(lag["cpu_median_ms"]), 1)
    fit["cpu_slope_ms_per_s"], fit["cpu_intercept_ms"] = float(c_slope), float(c_intercept)
    plot(lag, fit, PLOT)

    gnms = gnms_rti(
        flight, states[:: 2 if quick else 1][: 60 if quick else None], 400, 1 if quick else 3
    )
    # Beside the thesis's problem: the same with the sensitivities on both cores, and the
    # published cost as flown (the [hardware] options: six rotor-lag states, RK4).
    two_threads = full_update(flight, head, repeats, threads=2)
    hardware_flight = record_flight(cost={})
    hardware = full_update(hardware_flight, hardware_flight.samples[:: 5 * stride_full], 2)

    median_ms = full["full_update_ms"]["median"]
    passed = {"full_update_median_4s": median_ms <= TARGET_MS}
    write_json_atomic(
        RESULTS,
        {
            "benchmark": "nmpc_hexrotor",
            "env": "nocgym/Hexrotor-Window-v0",
            "problem": "window task cost (published hexrotor-window.toml, horizon set per run) "
            "as the thesis solves it: without the [hardware] options (12 states, symplectic "
            "Euler), 10 ms nodes, input clamp [0, f_max], one thread; "
            "update = LQR about the goal (H) + cost set-up + LQR about the state "
            "(initial policy) + iLQR to convergence",
            "quick": quick,
            "full_update_4s": full,
            "policy_lag_vs_horizon": {**lag, "fit": fit, "plot": PLOT.name},
            "gnms_rti_4s": gnms,
            "full_update_4s_two_threads": two_threads,
            "full_update_4s_published_hardware_cost": hardware,
            "targets": {"full_update_median_4s_ms": TARGET_MS},
            "passed": passed,
            "measurement_seconds": seconds,
            "load": {"before": load_before, "after": load_after},
            "machine": machine(),
        },
    )
    f = full["full_update_ms"]
    c = full["full_update_thread_cpu_ms"]
    print(f"hexrotor window MPC, 4 s / 400 nodes, {len(head)} flight states x {repeats}:")
    print(
        f"  full update  median {f['median']:.2f} ms  p95 {f['p95']:.2f} ms  "
        f"(thread CPU median {c['median']:.2f} ms)  target <= {TARGET_MS}: "
        f"{'ok' if passed['full_update_median_4s'] else 'MISSED'}"
    )
    print(
        f"  iterations   mean {full['iterations']['mean']:.2f}  "
        f"histogram {full['iterations']['histogram']}"
    )
    print("  phases [ms, median]  " + "  ".join(f"{k} {v:.2f}" for k, v in phase_ms.items()))
    print("  fractions            " + "  ".join(f"{k} {v:.0%}" for k, v in fractions.items()))
    print(
        f"  policy lag fit  {fit['intercept_ms']:.2f} ms + {fit['slope_ms_per_s']:.2f} ms/s "
        f"* T  (r2 {fit['r2']:.3f})"
    )
    for hh, m in zip(HORIZONS, lag["median_ms"], strict=True):
        print(f"    T = {hh:.1f} s  {m:6.2f} ms")
    print(
        f"  GNMS RTI 4 s: feedback {gnms['feedback_phase_ms']['median']:.3f} ms, "
        f"preparation {gnms['preparation_phase_ms']['median']:.2f} ms (medians)"
    )
    for name, r in (("two threads", two_threads), ("published [hardware] cost", hardware)):
        print(
            f"  {name}: {r['state_size']} states, {r['integrator']}, full update median "
            f"{r['full_update_ms']['median']:.2f} ms, {r['iterations_mean']:.2f} iterations"
        )
    print(
        f"  load {load_before['1min']:.2f} -> {load_after['1min']:.2f} on {load_after['cpus']} CPUs"
    )
    print(f"wrote {RESULTS} and {PLOT}")
    return all(passed.values())


if __name__ == "__main__":
    import sys

    raise SystemExit(0 if main(quick="--quick" in sys.argv) else 1)
