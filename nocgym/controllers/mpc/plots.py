"""Figures of MPC episodes in the style of thesis Paper I.

- ``plans``: continuously recomputed, predicted paths (blue at their start to red at
  their end) and the executed path (green): Fig. 3.3 (ballbot, overhead) and the
  hexrotor's top and side views.
- ``window_passes``: position and roll at the pass of several flights: Fig. 3.6.
- ``gains``: the feedback gains the solver designed, over the episode: Fig. 3.4.
- ``solve_times``: time per update over the episode, and per horizon (Fig. 3.7).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import LineCollection

# Axes (state indices, label) of the views per model.
VIEWS = {
    "ballbot": [((0, 1), ("x [m]", "y [m]"))],
    "hexrotor": [((0, 1), ("x [m]", "y [m]")), ((1, 2), ("y [m]", "z [m]"))],
    "joint": [],
    "quadruped": [((0, 1), ("base x [m]", "base y [m]")), ((0, 2), ("base x [m]", "base z [m]"))],
}


def plans(path: str | Path, model: str, solves: list[Any], executed: np.ndarray,
          every: int = 10, title: str = "") -> Path:
    """Predicted paths of every ``every``-th solve and the executed path."""
    views = VIEWS.get(model, [])
    if not views:  # a 1-DoF system: position over time
        return _joint_plans(path, solves, executed, every, title)
    fig, axes = plt.subplots(1, len(views), figsize=(5.5 * len(views), 5), squeeze=False)
    for ax, ((i, j), (xl, yl)) in zip(axes[0], views, strict=True):
        for rec in solves[::every]:
            if rec.states is None:
                continue
            pts = rec.states[:, [i, j]]
            seg = np.stack([pts[:-1], pts[1:]], axis=1)
            lc = LineCollection(seg, cmap="coolwarm", linewidths=0.8, alpha=0.7)
            lc.set_array(np.linspace(0, 1, len(seg)))
            ax.add_collection(lc)
        ax.plot(executed[:, i], executed[:, j], color="tab:green", lw=2, label="executed")
        ax.plot(*executed[0, [i, j]], "ko", mfc="none", ms=9, label="start")
        ax.plot(*executed[-1, [i, j]], "ko", ms=5, label="end")
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.set_aspect("equal", adjustable="datalim")
        ax.autoscale()
        ax.grid(alpha=0.3)
    axes[0][0].legend(loc="best", fontsize=8)
    fig.suptitle(title or "predicted paths (blue: start, red: end) and executed path")
    return _save(fig, path)


def _joint_plans(path, solves, executed, every, title) -> Path:
    fig, ax = plt.subplots(figsize=(8, 4))
    for rec in solves[::every]:
        if rec.states is not None:
            t = rec.t + rec.horizon * np.linspace(0, 1, len(rec.states))
            ax.plot(t, rec.states[:, 0], color="tab:blue", lw=0.6, alpha=0.5)
    ax.plot(executed[:, -1], executed[:, 0], color="tab:green", lw=2, label="executed")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("position [m]")
    ax.legend()
    ax.set_title(title or "predicted (blue) and executed (green) position")
    return _save(fig, path)


def window_passes(path: str | Path, passes: list[dict[str, Any]], centre: np.ndarray,
                  roll: float, size: tuple[float, float], span: float = 0.64) -> Path:
    """Where the flights crossed the wall (y, z) with their roll, and the window."""
    fig, ax = plt.subplots(figsize=(6, 4.5))
    u = np.array([math.cos(roll), math.sin(roll)])  # long side in the (y, z) plane
    v = np.array([-u[1], u[0]])
    c = np.asarray(centre)[1:3]
    corners = [c + a * size[0] / 2 * u + b * size[1] / 2 * v
               for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1), (-1, -1))]
    ax.plot(*np.array(corners).T, color="k", lw=1.5, label="window")
    for k, p in enumerate(passes):
        y, z = p["position"][1], p["position"][2]
        r = p["roll"]
        d = 0.5 * span * np.array([math.cos(r), math.sin(r)])
        ax.plot([y - d[0], y + d[0]], [z - d[1], z + d[1]], lw=1.2,
                label="vehicle span at the pass" if k == 0 else None)
        ax.plot(y, z, "o", ms=3)
    ax.set_aspect("equal")
    ax.set_xlabel("y [m]")
    ax.set_ylabel("z [m]")
    errs = [p["offset_error"] for p in passes]
    rolls = [abs(math.degrees(p["roll_error"])) for p in passes]
    ax.set_title(f"{len(passes)} passes: offset <= {max(errs) * 100:.1f} cm, "
                 f"roll error <= {max(rolls):.1f} deg")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def gains(path: str | Path, solves: list[Any], entries: list[tuple[int, int, str]]) -> Path:
    """Selected entries ``(input, state, label)`` of the first node's gain over time."""
    recs = [r for r in solves if r.gains is not None]
    fig, ax = plt.subplots(figsize=(8, 4))
    t = np.array([r.t for r in recs])
    for i, j, label in entries:
        ax.plot(t, [r.gains[0, i, j] for r in recs], label=label)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("feedback gain")
    ax.set_title("feedback gains designed by the solver (first node)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def solve_times(path: str | Path, solves: list[Any],
                per_horizon: dict[float, list[float]] | None = None) -> Path:
    """Time per update over the episode; with ``per_horizon``, median time vs horizon."""
    n = 2 if per_horizon else 1
    fig, axes = plt.subplots(1, n, figsize=(6 * n, 4), squeeze=False)
    ax = axes[0][0]
    ax.plot([r.t for r in solves], [1e3 * r.seconds for r in solves], ".", ms=2)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("update time [ms]")
    median = 1e3 * np.median([r.seconds for r in solves])
    ax.set_title(f"{len(solves)} updates, median {median:.2f} ms")
    ax.grid(alpha=0.3)
    if per_horizon:
        ax = axes[0][1]
        hs = sorted(per_horizon)
        med = [1e3 * float(np.median(per_horizon[h])) for h in hs]
        ax.plot(hs, med, "o-", label="median")
        if len(hs) > 1:
            a, b = np.polyfit(hs, med, 1)
            ax.plot(hs, [a * h + b for h in hs], "--", label=f"fit {a:.2f} ms/s + {b:.2f} ms")
        ax.set_xlabel("time horizon [s]")
        ax.set_ylabel("policy lag [ms]")
        ax.set_title("policy lag vs horizon (Fig. 3.7)")
        ax.legend()
        ax.grid(alpha=0.3)
    return _save(fig, path)


def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
