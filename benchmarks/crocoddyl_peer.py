"""Crocoddyl's FDDP on a quadruped walking OCP: the wall time of one solver iteration.

The peer figure for our quadruped NMPC: crocoddyl's own ANYmal walking example
(``crocoddyl.utils.quadruped.SimpleQuadrupedalGaitProblem.createWalkingProblem``,
ANYmal from example-robot-data, forward dynamics with rigid contacts, Euler
integration, zero-order-hold inputs), a static walking gait of two four-foot support
phases and four single-foot steps (RH, RF, LH, LF; the first two half length, as the
example makes them). The step and support knots are chosen so that the problem has
about ``nodes`` running nodes (``4 * step_knots + 2 * support_knots + 4``); the actual
count is reported.

The problem is first solved to convergence from the quasi-static guess. The timed
start is the MPC hand-over as crocoddyl does it: that solution as the guess and the
problem's initial state replaced by a "measured" one, its first state with 0.03 m/s more
forward base velocity (a push), so the first node has a gap to close. (The gait's
schedule of contact phases is fixed in time, and its foot-switch nodes have no inputs,
so the solution is not shifted.) Each repeat is one ``SolverFDDP.solve(xs, us, maxiter=1,
is_feasible=False)`` from that same start (wall time, ``time.perf_counter``): the
problem's ``calc`` and ``calcDiff`` over all nodes, the backward pass and the line
search with its rollouts. Crocoddyl has no built-in timers, so the split is timed
apart on the same start: ``problem.calc``, ``problem.calcDiff``, ``backwardPass``; the
rest of the iteration (line search, gaps, bookkeeping) is what remains of the median.

Threads: ``ShootingProblem.nthreads`` is set to ``threads`` and the child runs with
``OMP_NUM_THREADS=threads``. Whether the wheel really runs in parallel is checked by
libgomp being loaded and by timing the same iteration with one thread.

Crocoddyl 3.2.1 from PyPI needs pin 4.0.0 (with pin 4.1.0, what our environment has,
building a multibody problem raises MemoryError), so the measurement runs in a virtual
environment of its own under ``out/peer-venvs/crocoddyl``, made on first use with the
exact versions below; this file, run by that environment's python with ``--child``,
does the measurement and prints one JSON line. The module imports nothing of nocgym.

Run: ``python -m benchmarks.crocoddyl_peer [--nodes 125] [--threads 2] [--repeats 20]``
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
PEER_VENV = REPO / "out" / "peer-venvs" / "crocoddyl"
STAMP = PEER_VENV / "nocgym-peer-requirements.txt"
# The set pip resolves for crocoddyl 3.2.1 with pin 4.0.0, pinned whole.
REQUIREMENTS = (
    "crocoddyl==3.2.1",
    "libcrocoddyl==3.2.1",
    "pin==4.0.0",
    "libpinocchio==4.0.0",
    "example-robot-data==5.0.0",
    "example-robot-data-loaders==5.0.0",
    "coal==3.0.3",
    "libcoal==3.0.3",
    "eigenpy==3.13.0",
    "numpy==2.4.6",
    "jrl-cmakemodules==2.1.0",
    "cmeel==0.62.0",
    "cmeel-assimp==6.0.5",
    "cmeel-boost==1.90.0",
    "cmeel-console-bridge==1.0.2.3",
    "cmeel-octomap==1.10.0",
    "cmeel-qhull==8.0.2.1",
    "cmeel-tinyxml2==11.0.0",
    "cmeel-urdfdom==6.0.0",
    "cmeel-zlib==1.3.2",
)
STEP_LENGTH = 0.25
STEP_HEIGHT = 0.15
FEET = ("LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT")
COLD_MAXITER = 100
PUSH_MPS = 0.03  # forward base velocity added to the measured state
WARMUP = 2
THREAD_CHECK_REPEATS = 5
CHILD_TIMEOUT_S = 1800.0


def _tail(text: str, lines: int = 25) -> str:
    return "\n".join(text.strip().splitlines()[-lines:])


def _run(cmd: list[str], what: str, **kwargs) -> subprocess.CompletedProcess:
    proc = subprocess.run(cmd, capture_output=True, text=True, **kwargs)
    if proc.returncode != 0:
        raise RuntimeError(
            f"{what} failed (exit {proc.returncode}): {' '.join(cmd)}\n{_tail(proc.stderr)}"
        )
    return proc


def peer_python() -> Path:
    """The peer environment's python, made and filled with ``REQUIREMENTS`` if needed."""
    python = PEER_VENV / "bin" / "python"
    wanted = "\n".join(REQUIREMENTS) + "\n"
    if python.exists() and STAMP.exists() and STAMP.read_text() == wanted:
        return python
    if not python.exists():
        PEER_VENV.parent.mkdir(parents=True, exist_ok=True)
        _run([sys.executable, "-m", "venv", str(PEER_VENV)], "creating the peer venv")
    STAMP.unlink(missing_ok=True)
    _run(
        [str(python), "-m", "pip", "install", "--disable-pip-version-check", "-q", *REQUIREMENTS],
        "installing the crocoddyl peer (pip install)",
    )
    STAMP.write_text(wanted)
    return python


def walking_knots(nodes: int) -> tuple[int, int, int]:
    """(step_knots, support_knots, running nodes) of the walking problem closest to ``nodes``.

    ``createWalkingProblem`` makes two support phases of ``support_knots`` nodes and four
    steps of ``step_knots`` swing nodes plus a foot-switch node each, and keeps the last
    support node as terminal. Ties go to the example's two support knots.
    """
    best = None
    for support in range(1, 11):
        step = max(1, round((nodes - 4 - 2 * support) / 4))
        total = 4 * step + 2 * support + 4
        key = (abs(total - nodes), abs(support - 2))
        if best is None or key < best[0]:
            best = (key, (step, support, total))
    return best[1]


def _stats(times: list[float]) -> dict:
    ordered = sorted(times)
    p90 = ordered[min(len(ordered) - 1, round(0.9 * (len(ordered) - 1)))]
    return {"median": statistics.median(ordered), "min": ordered[0], "p90": p90}


def _gomp_loaded() -> bool:
    try:
        return "libgomp" in Path("/proc/self/maps").read_text()
    except OSError:
        return False


def _cpu_busy_s() -> float:
    """Busy CPU seconds of the whole machine so far (all cores, from /proc/stat)."""
    try:
        fields = [int(v) for v in Path("/proc/stat").read_text().split("\n")[0].split()[1:]]
    except OSError:
        return float("nan")
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0)
    return (sum(fields[:8]) - idle) / os.sysconf("SC_CLK_TCK")


def _own_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def _child(nodes: int, threads: int, repeats: int, dt: float) -> dict:
    """The measurement, run by the peer venv's python."""
    import crocoddyl
    import example_robot_data
    import numpy as np
    import pinocchio
    from crocoddyl.utils.quadruped import SimpleQuadrupedalGaitProblem

    load_before = os.getloadavg()
    anymal = example_robot_data.load("anymal")
    q0 = anymal.model.referenceConfigurations["standing"].copy()
    x0 = np.concatenate([q0, np.zeros(anymal.model.nv)])
    step_knots, support_knots, _ = walking_knots(nodes)
    gait = SimpleQuadrupedalGaitProblem(anymal.model, *FEET)
    problem = gait.createWalkingProblem(x0, STEP_LENGTH, STEP_HEIGHT, dt, step_knots, support_knots)
    problem.nthreads = threads
    solver = crocoddyl.SolverFDDP(problem)

    start = time.perf_counter()
    converged = solver.solve(
        [x0] * (problem.T + 1), problem.quasiStatic([x0] * problem.T), COLD_MAXITER, False
    )
    cold = {
        "converged": bool(converged),
        "iterations": int(solver.iter),
        "cost": float(solver.cost),
        "wall_s": time.perf_counter() - start,
    }

    # MPC hand-over: the converged solution as guess, the measured state off its first
    # node by a push; the solver closes that gap (crocoddyl's own MPC pattern).
    xs_ws = [np.array(x) for x in solver.xs]
    us_ws = [np.array(u) for u in solver.us]
    measured = xs_ws[0].copy()
    measured[anymal.model.nq] += PUSH_MPS
    problem.x0 = measured

    def one_iteration() -> tuple[float, float]:
        t0 = time.perf_counter()
        solver.solve(xs_ws, us_ws, 1, False)
        return time.perf_counter() - t0, float(solver.stepLength)

    for _ in range(WARMUP):
        one_iteration()
    busy0, own0, wall0 = _cpu_busy_s(), _own_cpu_s(), time.perf_counter()
    runs = [one_iteration() for _ in range(repeats)]
    wall = time.perf_counter() - wall0
    other = max(0.0, (_cpu_busy_s() - busy0) - (_own_cpu_s() - own0))
    other_share = other / (wall * (os.cpu_count() or 1))
    times = [t for t, _ in runs]

    def timed(fn) -> float:
        t0 = time.perf_counter()
        fn()
        return time.perf_counter() - t0

    calc, calc_diff, backward = [], [], []
    solver.setCandidate(xs_ws, us_ws, False)
    for _ in range(repeats):
        calc.append(timed(lambda: problem.calc(xs_ws, us_ws)))
        calc_diff.append(timed(lambda: problem.calcDiff(xs_ws, us_ws)))
        try:
            backward.append(timed(solver.backwardPass))
        except Exception:  # a failed factorisation: the split is left out
            backward = []
            break
    median = statistics.median(times)
    split = {
        "problem_calc_s": statistics.median(calc),
        "problem_calcDiff_s": statistics.median(calc_diff),
    }
    rest = median - split["problem_calc_s"] - split["problem_calcDiff_s"]
    if backward:
        split["backward_pass_s"] = statistics.median(backward)
        split["line_search_and_rest_s"] = rest - split["backward_pass_s"]
    else:
        split["backward_pass_and_rest_s"] = rest

    thread_check = None
    if threads != 1:
        problem.nthreads = 1
        one_thread = [one_iteration()[0] for _ in range(THREAD_CHECK_REPEATS)]
        problem.nthreads = threads
        thread_check = {
            "one_thread_median_s": statistics.median(one_thread),
            "speedup_vs_one_thread": statistics.median(one_thread) / median,
        }
    gomp = _gomp_loaded()
    note = (
        f"libgomp {'loaded' if gomp else 'not loaded'} by the wheel; "
        f"problem.nthreads reads {problem.nthreads}"
    )
    if thread_check:
        note += f"; {thread_check['speedup_vs_one_thread']:.2f}x over one thread"
    if other_share > 0.05:
        note += (
            f"; other processes took {100 * other_share:.0f} % of the machine's CPU while "
            "timing, which slows the threaded solve most"
        )

    return {
        "peer": "crocoddyl SolverFDDP",
        "crocoddyl_version": crocoddyl.__version__,
        "pinocchio_version": pinocchio.__version__,
        "python": sys.version.split()[0],
        "problem": {
            "robot": "ANYmal (example-robot-data 'anymal')",
            "builder": "crocoddyl.utils.quadruped.SimpleQuadrupedalGaitProblem"
            ".createWalkingProblem (forward dynamics, euler, zero-order hold)",
            "gait": "walking: support, RH, RF (half steps), support, LH, LF",
            "step_length_m": STEP_LENGTH,
            "step_height_m": STEP_HEIGHT,
            "step_knots": step_knots,
            "support_knots": support_knots,
            "nodes_requested": nodes,
            "nodes": int(problem.T),
            "dt_s": dt,
            "horizon_s": problem.T * dt,
            "nx": int(problem.runningModels[0].state.nx),
            "ndx": int(problem.runningModels[0].state.ndx),
            "nu": int(problem.runningModels[0].nu),
            "threads": threads,
        },
        "cold_solve": cold,
        "warm_start": "converged solution; problem.x0 = its first state with "
        f"{PUSH_MPS} m/s more forward base velocity",
        "repeats": repeats,
        "one_iteration_s": times,
        "one_iteration_stats_s": _stats(times),
        "accepted_step_lengths": sorted({a for _, a in runs}),
        "split_median_s": split,
        "threads": {
            "problem_nthreads": int(problem.nthreads),
            "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS"),
            "libgomp_loaded": gomp,
            "cpu_count": os.cpu_count(),
            "load_average_before": list(load_before),
            "other_cpu_share_while_timing": other_share,
            "check": thread_check,
            "note": note,
        },
    }


def crocoddyl_one_iteration(
    nodes: int = 125, threads: int = 2, repeats: int = 20, dt: float = 0.004
) -> dict:
    """Wall time of one warm-started FDDP iteration of crocoddyl, as a JSON-ready dict."""
    python = peer_python()
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    cmd = [str(python), "-I", str(Path(__file__).resolve()), "--child"]
    cmd += ["--nodes", str(nodes), "--threads", str(threads)]
    cmd += ["--repeats", str(repeats), "--dt", repr(dt)]
    proc = _run(cmd, "the crocoddyl peer run", env=env, timeout=CHILD_TIMEOUT_S)
    lines = [line for line in proc.stdout.splitlines() if line.startswith("{")]
    if not lines:
        raise RuntimeError(f"the crocoddyl peer printed no JSON:\n{_tail(proc.stdout)}")
    result = json.loads(lines[-1])
    result["peer_venv"] = str(PEER_VENV)
    result["peer_requirements"] = list(REQUIREMENTS)
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.crocoddyl_peer",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--nodes", type=int, default=125, help="running nodes wanted")
    parser.add_argument("--threads", type=int, default=2, help="problem.nthreads")
    parser.add_argument("--repeats", type=int, default=20, help="timed iterations")
    parser.add_argument("--dt", type=float, default=0.004, help="node time step [s]")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        result = _child(args.nodes, args.threads, args.repeats, args.dt)
    else:
        result = crocoddyl_one_iteration(args.nodes, args.threads, args.repeats, args.dt)
    print(json.dumps(result, indent=None if args.child else 2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
