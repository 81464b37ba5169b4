"""Time of ``import nocgym`` in a fresh interpreter.

Target: under 1 s. ``import nocgym`` registers every env id without importing the env
modules (MuJoCo's model builders, pinocchio, OpenCV, SciPy come with ``gym.make``). Each
repeat is a new process timing the import from inside (interpreter start-up excluded);
the figure is the fastest repeat (other processes only ever add time), the median
beside it. For scale, the same for importing every env module too (what ``import
nocgym`` did when it imported them eagerly).

``python -m benchmarks.import_time [--quick]`` writes benchmarks/results/import_time.json.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
from pathlib import Path

from nocgym.io import write_json_atomic

RESULTS = Path(__file__).parent / "results" / "import_time.json"
TARGET = 1.0  # s
HEAVY = ("dm_control", "pinocchio", "cv2", "scipy", "mujoco")

LIGHT = """
import sys, time
t = time.perf_counter()
import nocgym
dt = time.perf_counter() - t
print(dt, ",".join(m for m in HEAVY if m in sys.modules))
"""
# Every env module, as ``import nocgym`` used to load them.
EAGER = """
import importlib, sys, time
t = time.perf_counter()
import nocgym
for reg in nocgym.ENVS.values():
    importlib.import_module(reg.entry_point.split(":")[0])
dt = time.perf_counter() - t
print(dt, ",".join(m for m in HEAVY if m in sys.modules))
"""


def time_import(code: str, repeats: int) -> dict:
    times, loaded = [], set()
    for _ in range(repeats):
        out = subprocess.run(
            [sys.executable, "-c", f"HEAVY = {HEAVY!r}\n{code}"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.split()
        times.append(float(out[0]))
        loaded |= set(out[1].split(",")) if len(out) > 1 else set()
    return {
        "min_s": min(times),
        "median_s": statistics.median(times),
        "first_s": times[0],
        "repeats": repeats,
        "heavy_modules_loaded": sorted(loaded),
    }


def main(quick: bool = False) -> bool:
    repeats = 3 if quick else 10
    light = time_import(LIGHT, repeats)
    eager = time_import(EAGER, max(3, repeats // 2))
    ok = light["min_s"] < TARGET and not light["heavy_modules_loaded"]
    result = {
        "target_s": TARGET,
        "ok": ok,
        "import_nocgym": light,
        "import_every_env_module": eager,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "load_average": os.getloadavg(),
    }
    write_json_atomic(RESULTS, result)
    print(
        f"import nocgym: {light['min_s']:.3f} s (median {light['median_s']:.3f}, target "
        f"< {TARGET} s); with every env module: {eager['min_s']:.3f} s -> {RESULTS}"
    )
    return ok


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    raise SystemExit(0 if main(parser.parse_args().quick) else 1)
