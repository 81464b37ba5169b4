"""Accuracy of the Paper VII EKF on the localization env and in closed-loop hover.

Per layout (``nominal`` profile, several seeds): the EKF's trajectory, velocity and tag
map errors, availability and behaviour in detection gaps, against the vision-only
baseline (per-frame PnP, finite-differenced velocity); on the loop layout the loop
closure (first sighting of the first tags after the round trip: the mean corner
reprojection error and the offset of the predicted tag position from PnP, as in Paper
VII, and the true position error then). Closed loop: the cascade controller flying on
the EKF (``Hexrotor-FiducialHover-v0``) against the same controller on motion capture
(``Hexrotor-Hover-v0``), same seeds. Writes the figures of the README too.

Targets (acceptance): table, after 30 s, tag position error <= 5 mm and rotation error
<= 0.5 deg, rig position RMS <= 3 cm; sparse, an estimate through every gap and a
velocity error RMS at least 3x below the vision-only one; fiducial hover within 10 cm
RMS.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np

RESULTS = Path(__file__).parent / "results" / "ekf_accuracy.json"
FIGURES = Path(__file__).parent.parent / "docs" / "img"


def _layout(name: str, seeds: list[int], duration: float | None, figure: bool) -> dict:
    from nocgym.envs.fiducial import FiducialLocalizationEnv
    from nocgym.estimation.metrics import run_localization, summary, trajectory_errors
    from nocgym.estimation.plots import plot_record
    from nocgym.estimation.policy import FiducialEKFPolicy, VisionOnlyPolicy

    env = FiducialLocalizationEnv(layout=name, profile="nominal", duration=duration)
    runs = []
    for seed in seeds:
        ekf = FiducialEKFPolicy.from_env(env)
        rec = run_localization(env, ekf, seed)
        base = run_localization(env, VisionOnlyPolicy.from_env(env), seed)
        s = summary(rec, ekf.ekf)
        v = summary(base)
        same = trajectory_errors(rec, base.valid)
        row = {
            "seed": seed,
            "ekf": {k: s[k] for k in s if k not in ("loop_closures",)},
            "vision_only": v,
            "ekf_on_vision_steps": same,
            "velocity_rms_ratio": v["velocity_rms"] / s["velocity_rms"],
            "velocity_rms_ratio_same_steps": v["velocity_rms"] / same["velocity_rms"],
        }
        if name == "loop":
            closures = [c for c in s["loop_closures"] if c["gap"] > 20.0]
            for c in closures:
                k = int(np.searchsorted(rec.time, c["time"]))
                c["true_position_error"] = float(
                    np.linalg.norm(rec.position[k] - rec.true_position[k])
                )
            row["loop_closures"] = closures
            row["travelled"] = float(
                np.sum(np.linalg.norm(np.diff(rec.true_position, axis=0), axis=1))
            )
        runs.append(row)
        if figure and seed == seeds[0]:
            title = (
                f"{name} layout (nominal, seed {seed}): EKF position RMS "
                f"{s['position_rms'] * 100:.1f} cm, velocity RMS {s['velocity_rms']:.3f} m/s "
                f"(vision only {v['velocity_rms']:.2f} m/s); no tag in "
                f"{s['frames_without_tags'] * 100:.0f} % of the frames"
            )
            plot_record(rec, FIGURES / f"fiducial_{name}.png", base, title)
    return {"duration": env.duration, "runs": runs}


def _hover(seeds: list[int]) -> dict:
    from nocgym.controllers.hexrotor import HexrotorCascade
    from nocgym.estimation.policy import FiducialCascade

    out = {"fiducial": [], "motion_capture": []}
    for seed in seeds:
        for key, env_id, make in (
            ("fiducial", "nocgym/Hexrotor-FiducialHover-v0", FiducialCascade),
            ("motion_capture", "nocgym/Hexrotor-Hover-v0", HexrotorCascade),
        ):
            env = gym.make(env_id, profile="nominal")
            policy = make.from_env(env)
            obs, _ = env.reset(seed=seed)
            policy.reset()
            while True:
                obs, _, terminated, truncated, info = env.step(policy.act(obs))
                if terminated or truncated:
                    break
            o = info["outcome"]
            out[key].append(
                {"seed": seed, "position_rms": o["position_rms"], "failure": o["failure"]}
            )
            env.close()
    return out


def main(quick: bool = False) -> bool:
    from nocgym.io import write_json_atomic

    seeds = [1] if quick else [1, 2, 3]
    table = _layout("table", seeds, 30.0, figure=True)
    sparse = _layout("sparse", seeds, 30.0 if quick else None, figure=True)
    loop = _layout("loop", [1], 20.0 if quick else None, figure=not quick)
    hover = _hover(seeds if quick else [0, 1, 2, 3, 4])
    checks = {
        "table_tag_position_error_max_m": max(
            r["ekf"]["tag_position_error_max"] for r in table["runs"]
        ),
        "table_tag_rotation_error_max_deg": max(
            r["ekf"]["tag_rotation_error_max_deg"] for r in table["runs"]
        ),
        "table_position_rms_max_m": max(r["ekf"]["position_rms"] for r in table["runs"]),
        "sparse_estimate_through_gaps_min": min(
            r["ekf"]["estimate_through_gaps"] for r in sparse["runs"]
        ),
        "sparse_velocity_ratio_min": min(r["velocity_rms_ratio"] for r in sparse["runs"]),
        "sparse_velocity_ratio_same_steps_min": min(
            r["velocity_rms_ratio_same_steps"] for r in sparse["runs"]
        ),
        "sparse_vision_availability_max": max(
            r["vision_only"]["availability"] for r in sparse["runs"]
        ),
        "hover_fiducial_position_rms_max_m": max(r["position_rms"] for r in hover["fiducial"]),
        "hover_motion_capture_position_rms_max_m": max(
            r["position_rms"] for r in hover["motion_capture"]
        ),
    }
    passed = {
        "table_tags": checks["table_tag_position_error_max_m"] <= 0.005
        and checks["table_tag_rotation_error_max_deg"] <= 0.5,
        "table_rig": checks["table_position_rms_max_m"] <= 0.03,
        "sparse_gaps": checks["sparse_estimate_through_gaps_min"] == 1.0,
        "sparse_velocity": checks["sparse_velocity_ratio_same_steps_min"] >= 3.0
        and checks["sparse_velocity_ratio_min"] >= 3.0,
        "hover": checks["hover_fiducial_position_rms_max_m"] <= 0.10,
    }
    write_json_atomic(
        RESULTS,
        {
            "benchmark": "ekf_accuracy",
            "profile": "nominal",
            "quick": quick,
            "table": table,
            "sparse": sparse,
            "loop": loop,
            "hover": hover,
            "checks": checks,
            "passed": passed,
        },
    )
    print("Paper VII EKF accuracy (nominal):")
    for k, v in checks.items():
        print(f"  {k:<42} {v:.4g}")
    for k, v in passed.items():
        print(f"  {k:<42} {'ok' if v else 'MISSED'}")
    for r in loop["runs"]:
        for c in r.get("loop_closures", [])[:3]:
            print(
                f"  loop closure, tag {c['tag']} after {c['gap']:.0f} s: "
                f"{c['reprojection_px']:.1f} px, offset {c['position_offset'] * 100:.1f} cm, "
                f"true error {c['true_position_error'] * 100:.1f} cm "
                f"(travelled {r['travelled']:.0f} m)"
            )
    print(f"wrote {RESULTS}")
    return all(passed.values())


if __name__ == "__main__":
    import sys

    raise SystemExit(0 if main(quick="--quick" in sys.argv) else 1)
