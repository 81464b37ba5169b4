"""Speed of the Paper VII EKF against the number of tags in its state.

Target: >= 10x real time with 20 tags (the paper: a single core struggled above ~20).
Measured in CPU time of the process; one simulated second is 200 IMU predictions, 20
covariance propagations (one per camera frame, the batched structured form) and 20
updates with 3 tags in view. Reports the time
per prediction, per propagation and per update for 0-40 tags, and the update through
filterpy's dense algebra for comparison. Runs with single-threaded BLAS: at these sizes
(n <= 261) threads cost more than they give, and other processes share the machine.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

RESULTS = Path(__file__).parent / "results" / "ekf.json"
TARGET = 10.0
TAG_COUNTS = (0, 5, 10, 20, 30, 40)


def _filter(n_tags: int, structured: bool = True):
    import numpy as np

    from nocgym.estimation import EKFConfig, FiducialEKF
    from nocgym.geometry import so3_exp

    rng = np.random.default_rng(n_tags)
    k = np.array([[457.3, 0.0, 375.5], [0.0, 457.3, 239.5], [0.0, 0.0, 1.0]])
    r_bv = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    e = FiducialEKF(k, 752, 480, 0.16, np.array([0.05, -0.04, 0.0]), r_bv, 0,
                    EKFConfig(structured=structured))  # fmt: skip
    e.initialize(np.array([0.0, 0.0, 9.81]))
    for i in range(n_tags):
        e.tag_ids.append(i)
        t = np.array([rng.uniform(-0.3, 0.3), rng.uniform(-0.2, 0.2), rng.uniform(1.2, 2.0)])
        e.tag_r = np.vstack([e.tag_r, t])
        e.tag_R = np.concatenate([e.tag_R, so3_exp(rng.normal(size=3) * 0.2)[None]])
        p = np.eye(e.dim) * 1e-4
        p[: e.dim - 6, : e.dim - 6] = e.P
        e.P = p
    return e, rng


def clock() -> float:
    """CPU time of this process [s]: with one BLAS thread, the filter's own compute time,
    which other processes on a shared machine do not inflate (wall time is also kept)."""
    return time.process_time()


def measure(n_tags: int, frames: int, structured: bool = True) -> dict[str, float]:
    """CPU seconds per prediction, propagation and update, and the real-time factor."""
    import numpy as np

    wall = time.perf_counter()
    e, rng = _filter(n_tags, structured)
    # Hovering and turning back and forth: the tags stay in view.
    w = np.array([0.1, -0.2, 0.3])
    seen = list(range(min(3, n_tags)))
    t_pred = t_flush = t_upd = 0.0
    for frame in range(frames):
        a = clock()
        for _ in range(10):
            e.predict(e.R.T @ [0.0, 0.0, 9.81] + e.bf, w * (-1) ** frame, 0.005)
        b = clock()
        e.flush()
        c = clock()
        dets = []
        for i in seen:
            h, _, _ = e._predicted(e.tag_ids.index(i))
            dets.append((i, h.reshape(4, 2) + rng.normal(scale=0.5, size=(4, 2))))
        d = clock()
        report = e.update(dets)
        t_upd += clock() - d
        t_pred, t_flush = t_pred + b - a, t_flush + c - b
        if len(report["updated"]) != len(seen):
            raise RuntimeError(f"benchmark frame refused: {report}")
    per_second = (t_pred + t_flush + t_upd) / frames * 20
    wall = time.perf_counter() - wall
    return {
        "realtime_factor_wall": frames / 20 / wall,
        "state_dim": e.dim,
        "predict_us": t_pred / (10 * frames) * 1e6,
        "propagate_us": t_flush / frames * 1e6,
        "update_us": t_upd / frames * 1e6,
        "realtime_factor": 1.0 / per_second,
    }


def _run(quick: bool) -> bool:
    from nocgym.io import write_json_atomic

    frames = 40 if quick else 400
    rows = {n: measure(n, frames) for n in TAG_COUNTS}
    dense = {n: measure(n, frames // 4, structured=False) for n in (5, 20)}
    rt20 = rows[20]["realtime_factor"]
    write_json_atomic(
        RESULTS,
        {
            "benchmark": "ekf",
            "simulated_second": "200 predictions, 20 propagations, 20 updates of 3 tags",
            "frames": frames,
            "by_tags": {str(n): r for n, r in rows.items()},
            "dense_filterpy_update": {str(n): r for n, r in dense.items()},
            "target_realtime_20_tags": TARGET,
            "passed": rt20 >= TARGET,
        },
    )
    print(f"Paper VII EKF, time per step vs tags in the state (target >= {TARGET:g}x at 20):")
    print(
        f"  {'tags':>4} {'dim':>4} {'predict':>9} {'propagate':>10} {'update':>9} {'real time':>10}"
    )
    for n, r in rows.items():
        print(
            f"  {n:>4} {r['state_dim']:>4} {r['predict_us']:>7.0f}us {r['propagate_us']:>8.0f}us "
            f"{r['update_us']:>7.0f}us {r['realtime_factor']:>9.1f}x"
        )
    for n, r in dense.items():
        print(f"  dense filterpy update, {n} tags: {r['update_us']:.0f} us")
    print(f"wrote {RESULTS}")
    return rt20 >= TARGET


def main(quick: bool = False) -> bool:
    if os.environ.get("OPENBLAS_NUM_THREADS") == "1":
        return _run(quick)
    # BLAS reads its thread count when it loads: measure in a fresh process.
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    args = [sys.executable, "-m", "benchmarks.ekf", *(["--quick"] if quick else [])]
    return subprocess.run(args, env=env, cwd=Path(__file__).parent.parent).returncode == 0


if __name__ == "__main__":
    raise SystemExit(0 if main(quick="--quick" in sys.argv) else 1)
