"""Figures in the style of Paper VII (Figs. 4.14-4.20): estimated against true position,
orientation and velocity, and the strip of frames without any detection.

``python -m nocgym.estimation.plots --layout sparse --out fig.png`` runs the EKF (and
the vision-only baseline) on one episode and draws it.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from nocgym.estimation.metrics import LocalizationRecord


def _euler(quats: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw [rad] of (w, x, y, z) quaternions."""
    q = np.asarray(quats)
    return Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_euler("xyz")


def plot_record(
    rec: LocalizationRecord,
    path: str | Path,
    baseline: LocalizationRecord | None = None,
    title: str = "",
) -> Path:
    """Position, orientation and velocity (estimate blue, truth red, the baseline's
    grey dots) and the availability strip (1: no tag detected in the frame)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(
        4, 3, figsize=(12, 8.5), sharex=True, gridspec_kw={"height_ratios": [3, 3, 3, 1]}
    )
    t, ok = rec.time, rec.valid
    b = baseline
    rows = [
        ("position [m]", rec.position, rec.true_position, None if b is None else b.position),
        ("orientation [rad]", _euler(rec.quat), _euler(rec.true_quat), None),
        ("velocity [m/s]", rec.velocity, rec.true_velocity, None if b is None else b.velocity),
    ]
    if b is not None:
        rows[1] = (*rows[1][:3], _euler(b.quat))
    labels = (("x", "y", "z"), ("roll", "pitch", "yaw"), ("x", "y", "z"))
    for r, (name, est, true, base) in enumerate(rows):
        for c in range(3):
            ax = axes[r, c]
            if base is not None:
                m = baseline.valid
                ax.plot(baseline.time[m], base[m, c], ".", ms=1.5, color="0.6", label="vision only")
            ax.plot(t, true[:, c], color="tab:red", lw=1.0, label="truth")
            ax.plot(t[ok], est[ok, c], color="tab:blue", lw=0.8, label="EKF")
            ax.set_title(f"{name.split()[0]} {labels[r][c]}", fontsize=9)
            if c == 0:
                ax.set_ylabel(name)
            if r == 2 and base is not None:
                lo, hi = true[:, c].min(), true[:, c].max()
                pad = 0.5 * (hi - lo) + 0.1
                ax.set_ylim(lo - pad, hi + pad)  # finite differences spike far out
    axes[0, 0].legend(fontsize=7, loc="upper right")
    for c in range(3):
        ax = axes[3, c]
        ax.step(rec.frame_time, (rec.frame_detections == 0).astype(float), where="post", lw=0.8)
        ax.set_ylim(-0.2, 1.2)
        ax.set_yticks([0, 1])
        ax.set_xlabel("time [s]")
    axes[3, 0].set_ylabel("no tag")
    fig.suptitle(title or f"{rec.outcome.get('layout', '')} layout")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    import gymnasium as gym

    import nocgym  # noqa: F401  (registers the envs)
    from nocgym.estimation.metrics import run_localization, summary
    from nocgym.estimation.policy import FiducialEKFPolicy, VisionOnlyPolicy

    p = argparse.ArgumentParser(prog="python -m nocgym.estimation.plots", description=__doc__)
    p.add_argument("--layout", default="sparse", choices=["table", "sparse", "loop"])
    p.add_argument("--profile", default="nominal")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--duration", type=float, default=None)
    p.add_argument("--out", required=True, help="PNG file to write")
    args = p.parse_args(argv)
    env = gym.make(  # the env truncates itself at its layout's duration: no TimeLimit
        "nocgym/Fiducial-Localization-v0",
        max_episode_steps=-1,
        layout=args.layout,
        profile=args.profile,
        duration=args.duration,
    )
    ekf = FiducialEKFPolicy.from_env(env)
    rec = run_localization(env, ekf, args.seed)
    base = run_localization(env, VisionOnlyPolicy.from_env(env), args.seed)
    s = summary(rec, ekf.ekf)
    title = (
        f"{args.layout} layout, {args.profile}: EKF position RMS {s['position_rms'] * 100:.1f} cm, "
        f"velocity RMS {s['velocity_rms']:.3f} m/s; frames without tags "
        f"{s['frames_without_tags'] * 100:.0f} %"
    )
    print(plot_record(rec, args.out, base, title))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
