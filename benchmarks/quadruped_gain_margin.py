"""Paper VI on the whole HyQ: the factor on the joint PD gains where it goes unstable.

For ``ideal``, ``nominal`` and ``harsh`` and both postures of
``nocgym.analysis.quadruped_stability`` (``stand``: on the ground with the reference
controller; ``air``: without gravity, legs free, as swing legs): the critical factor
(scan by 1.25x, then four bisections) for three seeds (initial joint offsets, noise and,
in ``harsh``, the drawn delays and masses differ), the one-joint analysis of a free
shank for comparison, and for seed 0 a full scan of the standing factors 1.25^k up to
about 70, because the stance need not stay unstable above the first failure (it does
not in ``ideal``). ANYmal (series-elastic) gets the same two critical factors for
seed 0, for comparison.
"""

from __future__ import annotations

import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from nocgym.analysis.quadruped_stability import (
    AIR_HEIGHT,
    DURATION,
    GRID_RATIO,
    JOINT_OFFSET,
    POSTURES,
    critical_factor,
    free_shank_margin,
    shank_inertia,
    stand,
)
from nocgym.envs.quadruped import ANYmalEnv, HyQEnv
from nocgym.io import write_json_atomic

RESULTS = Path(__file__).parent / "results" / "quadruped_gain_margin.json"
PROFILES = ("ideal", "nominal", "harsh")
SEEDS = (0, 1, 2)
START = {"stand": 1.0, "air": 0.25}  # first factor of the scan


def main(quick: bool = False) -> bool:
    start = time.perf_counter()
    found: dict[str, dict[str, dict]] = {posture: {} for posture in POSTURES}
    scans = {}
    for posture in POSTURES:
        for profile in PROFILES:
            per_seed = {}
            for seed in SEEDS[:1] if quick else SEEDS:
                c = critical_factor(
                    profile,
                    posture=posture,
                    start=START[posture],
                    bisections=1 if quick else 4,
                    seed=seed,
                )
                per_seed[str(seed)] = {
                    "critical_factor": c.factor,
                    "last_stable": c.last_stable,
                    "first_unstable": c.first_unstable,
                }
            factors = [row["critical_factor"] for row in per_seed.values()]
            found[posture][profile] = {
                "critical_factor_median": float(np.median(factors)),
                "critical_factor_min": min(factors),
                "critical_factor_max": max(factors),
                "seeds": per_seed,
            }
    if not quick:
        for profile in PROFILES:
            runs = (stand(profile, float(f)) for f in GRID_RATIO ** np.arange(0, 20))
            scans[profile] = [asdict(r) | {"stable": r.stable} for r in runs]
    analysis = {p: free_shank_margin(p) for p in PROFILES}
    anymal: dict[str, dict[str, float | str]] = {posture: {} for posture in POSTURES}
    for posture in POSTURES:
        for profile in PROFILES:
            try:
                c = critical_factor(
                    profile,
                    posture=posture,
                    start=START[posture],
                    bisections=1 if quick else 3,
                    robot=ANYmalEnv,
                )
                anymal[posture][profile] = c.factor
            except ValueError as e:  # stable over the whole scan, or unstable at its start
                anymal[posture][profile] = str(e)
    # With the hardware models on, the margins must be clearly below the bare simulator's.
    passed = all(
        found[posture][p]["critical_factor_max"]
        < 0.8 * found[posture]["ideal"]["critical_factor_min"]
        for posture in POSTURES
        for p in ("nominal", "harsh")
    )
    write_json_atomic(
        RESULTS,
        {
            "benchmark": "quadruped_gain_margin",
            "robot": "hyq",
            "nominal_gains": {"kp": HyQEnv.facts.kp, "kd": HyQEnv.facts.kd},
            "action_mode": "pd_ff",
            "postures": {
                "stand": "on the ground, StandingController (pose + gravity compensation)",
                "air": f"no gravity, base {AIR_HEIGHT} m up, legs free, pose targets only",
            },
            "run_seconds": DURATION,
            "initial_joint_offset_rad": JOINT_OFFSET,
            "critical": found,
            "free_shank_analysis": {
                "shank_inertia_kg_m2": shank_inertia(),
                "gain_margin": analysis,
            },
            "stand_scan": scans,
            "anymal": {
                "nominal_gains": {"kp": ANYmalEnv.facts.kp, "kd": ANYmalEnv.facts.kd},
                "critical_factor_seed0": anymal,
            },
            "wall_seconds": time.perf_counter() - start,
            "passed": passed,
        },
    )
    print("HyQ joint PD gains: factor at which the robot goes unstable (median, seed range)")
    for profile in PROFILES:
        cells = []
        for posture in POSTURES:
            row = found[posture][profile]
            cells.append(
                f"{posture} {row['critical_factor_median']:5.2f} "
                f"({row['critical_factor_min']:.2f}-{row['critical_factor_max']:.2f})"
            )
        print(f"  {profile:<8} {'   '.join(cells)}   free-shank analysis {analysis[profile]:.2f}")
    print("ANYmal, seed 0:", anymal)
    print(f"wrote {RESULTS}")
    return passed
