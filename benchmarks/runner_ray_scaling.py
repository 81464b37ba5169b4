"""Episodes per minute of the Ray backend with 1 and 2 local workers on a CPU-bound suite.

Target: 2 workers reach >= 1.7x the episodes per minute of 1 worker. The suite is
CPU-bound: the ballbot balancing under its LQR for 20 s of simulated time per episode
(about a second of computation, no I/O). Each worker count gets its own local Ray
instance; one warm-up episode per worker (imports, env and policy construction) runs
before the clock starts, so the figure is the throughput of a running cluster. Measure
on an otherwise idle machine: the load average before the run is recorded with it.
"""

from __future__ import annotations

import os
import platform
import time
from pathlib import Path

import nocgym
from nocgym.bench import parse_suite
from nocgym.bench.runner import _ray
from nocgym.io import write_json_atomic
from nocgym.machine import cpu_model

RESULTS = Path(__file__).parent / "results" / "runner_ray_scaling.json"
TARGET = 1.7


def suite(seeds: int):
    return parse_suite(
        {
            "name": "ray-scaling",
            "envs": ["nocgym/Ballbot-Balance-v0"],
            "profiles": ["nominal"],
            "seeds": seeds,
            "policies": [{"name": "reference", "kind": "reference"}],
        },
        "runner_ray_scaling",
    )


def episodes_per_minute(workers: int, seeds: int) -> dict:
    import ray

    ray.init(
        num_cpus=workers, include_dashboard=False, log_to_driver=False, configure_logging=False
    )
    try:
        warm = suite(workers).tasks()
        list(_ray(warm, workers, None))
        tasks = suite(seeds).tasks()
        start = time.perf_counter()
        records = list(_ray(tasks, workers, None))
        wall = time.perf_counter() - start
    finally:
        ray.shutdown()
    assert all(r["error"] is None for r in records)
    return {
        "workers": workers,
        "episodes": len(records),
        "wall_s": wall,
        "episodes_per_minute": 60 * len(records) / wall,
        "worker_processes": len({r["measured"]["worker"] for r in records}),
    }


def main(quick: bool = False) -> bool:
    seeds = 4 if quick else 32
    load_before = os.getloadavg()
    one = episodes_per_minute(1, seeds)
    two = episodes_per_minute(2, seeds)
    speedup = two["episodes_per_minute"] / one["episodes_per_minute"]
    passed = speedup >= TARGET
    write_json_atomic(
        RESULTS,
        {
            "benchmark": "runner_ray_scaling",
            "suite": "Ballbot-Balance-v0 x reference x nominal",
            "runs": [one, two],
            "speedup_2_over_1": speedup,
            "target": TARGET,
            "passed": passed,
            "load_average_before_1_5_15": list(load_before),
            "load_average_after_1_5_15": list(os.getloadavg()),
            "machine": {
                "python": platform.python_version(),
                "cpu": cpu_model(),
                "cores": os.cpu_count(),
                "nocgym": nocgym.__version__,
            },
        },
    )
    print(f"Ray backend, {seeds} CPU-bound episodes (load average before: {load_before[0]:.2f}):")
    for run in (one, two):
        print(f"  {run['workers']} worker(s): {run['episodes_per_minute']:6.1f} episodes/min")
    print(f"  speedup {speedup:.2f}x (target >= {TARGET}: {'ok' if passed else 'MISSED'})")
    print(f"wrote {RESULTS}")
    return passed


if __name__ == "__main__":
    raise SystemExit(0 if main() else 1)
