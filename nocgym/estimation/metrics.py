"""Localization metrics: trajectory, velocity and tag map errors, availability, gaps.

``run_localization`` runs an estimator policy through one episode of the localization
env and records what the metrics need; the metric functions read that record.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from nocgym.geometry import angle_between, quat_angle, quat_to_matrix


@dataclass
class LocalizationRecord:
    """One episode: per step the truth and the estimate (workspace frame), per camera
    frame its time and number of detections, and the true tag poses."""

    time: np.ndarray
    true_position: np.ndarray
    true_quat: np.ndarray
    true_velocity: np.ndarray
    position: np.ndarray
    quat: np.ndarray
    velocity: np.ndarray
    valid: np.ndarray
    frame_time: np.ndarray
    frame_detections: np.ndarray
    frame_reason: list[str]
    true_tags: dict[int, tuple[np.ndarray, np.ndarray]]
    outcome: dict[str, Any] = field(default_factory=dict)


def run_localization(
    env: gym.Env, policy: Any, seed: int, options: dict[str, Any] | None = None
) -> LocalizationRecord:
    """Runs ``policy`` (``reset()``, ``act(obs)``) for one episode of a localization env."""
    obs, info = env.reset(seed=seed, options=options)
    policy.reset()
    tags = info["tags"]
    rows, frames = [], []
    to_physical = env.unwrapped.action_scaling.to_physical
    while True:
        action = policy.act(obs)
        obs, _, terminated, truncated, info = env.step(action)
        a = to_physical(action)  # the estimate in metres, m/s and a unit quaternion
        ts = info["true_state"]
        truth = (ts["position"], ts["quat"], ts["velocity"])
        rows.append((info["time"], *truth, a[0:3], a[3:7], a[7:10], a[10] > 0.5))
        if "frame_reason" in info:
            frames.append((info["time"], info["detections"], info["frame_reason"]))
        if terminated or truncated:
            break
    cols = list(zip(*rows, strict=True))
    t, tp, tq, tv, p, q, v, ok = (np.array(c) for c in cols)
    return LocalizationRecord(
        time=t,
        true_position=tp,
        true_quat=tq,
        true_velocity=tv,
        position=p,
        quat=q,
        velocity=v,
        valid=ok.astype(bool),
        frame_time=np.array([f[0] for f in frames]),
        frame_detections=np.array([f[1] for f in frames]),
        frame_reason=[f[2] for f in frames],
        true_tags=tags,
        outcome=dict(info.get("outcome", {})),
    )


def attitude_errors(quats: np.ndarray, true_quats: np.ndarray) -> np.ndarray:
    """Rotation angles [rad] between estimated and true quaternions (w, x, y, z)."""
    q = quats / np.maximum(np.linalg.norm(quats, axis=1, keepdims=True), 1e-12)
    return quat_angle(q, true_quats)


def trajectory_errors(rec: LocalizationRecord, mask: np.ndarray | None = None) -> dict[str, float]:
    """Absolute trajectory error (position RMS [m], attitude RMS [deg]) and velocity
    error RMS [m/s] over the steps with an estimate (and ``mask``, if given)."""
    m = rec.valid if mask is None else rec.valid & mask
    if not m.any():
        return {
            "position_rms": float("nan"),
            "attitude_rms_deg": float("nan"),
            "velocity_rms": float("nan"),
            "steps": 0,
        }
    dp = np.linalg.norm(rec.position[m] - rec.true_position[m], axis=1)
    dv = np.linalg.norm(rec.velocity[m] - rec.true_velocity[m], axis=1)
    da = attitude_errors(rec.quat[m], rec.true_quat[m])
    return {
        "position_rms": float(np.sqrt(np.mean(dp**2))),
        "attitude_rms_deg": float(np.degrees(np.sqrt(np.mean(da**2)))),
        "velocity_rms": float(np.sqrt(np.mean(dv**2))),
        "steps": int(m.sum()),
    }


def availability(rec: LocalizationRecord) -> float:
    """Fraction of steps with an estimate."""
    return float(rec.valid.mean())


def detection_gaps(rec: LocalizationRecord) -> list[tuple[float, float]]:
    """(start, end) [s] of every run of camera frames without a detection."""
    gaps, start = [], None
    for t, n in zip(rec.frame_time, rec.frame_detections, strict=True):
        if n == 0 and start is None:
            start = t
        elif n > 0 and start is not None:
            gaps.append((start, t))
            start = None
    if start is not None:
        gaps.append((start, float(rec.time[-1])))
    return gaps


def estimate_through_gaps(rec: LocalizationRecord) -> float:
    """Fraction of the steps inside detection gaps (after the first estimate) that have
    an estimate."""
    first = np.argmax(rec.valid) if rec.valid.any() else len(rec.valid)
    inside = np.zeros(len(rec.time), dtype=bool)
    for a, b in detection_gaps(rec):
        inside |= (rec.time >= a) & (rec.time < b)
    inside[:first] = False
    return float(rec.valid[inside].mean()) if inside.any() else 1.0


def tag_map_errors(
    estimated: dict[int, tuple[np.ndarray, np.ndarray]],
    truth: dict[int, tuple[np.ndarray, np.ndarray]],
) -> dict[int, dict[str, float]]:
    """Per mapped tag: error of its position [m] and rotation [deg] relative to the
    reference tag (the workspace frame), against the true relative pose.

    ``estimated`` maps ids to (position, rotation matrix), ``truth`` to (position, quat).
    """
    out = {}
    for i, (p, r) in estimated.items():
        if i not in truth:
            continue
        tp, tq = truth[i]
        tr = quat_to_matrix(tq / np.linalg.norm(tq))
        out[i] = {
            "position_error": float(np.linalg.norm(np.asarray(p) - tp)),
            "rotation_error_deg": float(np.degrees(angle_between(np.asarray(r), tr))),
        }
    return out


def summary(rec: LocalizationRecord, ekf: Any | None = None) -> dict[str, Any]:
    """All metrics of one episode (and of the EKF's map and loop closures, if given)."""
    out: dict[str, Any] = {
        **trajectory_errors(rec),
        "availability": availability(rec),
        "estimate_through_gaps": estimate_through_gaps(rec),
        "frames_without_tags": float(np.mean(rec.frame_detections == 0)),
        "gaps": len(detection_gaps(rec)),
        "longest_gap": max((b - a for a, b in detection_gaps(rec)), default=0.0),
    }
    if ekf is not None:
        errs = tag_map_errors(ekf.tag_poses(), rec.true_tags)
        others = [e for i, e in errs.items() if i != ekf.reference_tag]
        out["tags_mapped"] = len(errs)
        out["tag_position_error_max"] = max((e["position_error"] for e in others), default=0.0)
        out["tag_rotation_error_max_deg"] = max(
            (e["rotation_error_deg"] for e in others), default=0.0
        )
        out["tag_position_error_mean"] = (
            float(np.mean([e["position_error"] for e in others])) if others else 0.0
        )
        out["loop_closures"] = list(ekf.loop_closures)
        out["rejected"] = dict(ekf.rejected)
    return out
