"""Leaderboard figures: score vs compute time per env, and the RL training curves."""

from __future__ import annotations

import io
import json
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from nocgym.bench.metrics import Row
from nocgym.io import write_text_atomic

MARKERS = {"nominal": "o", "ideal": "s", "harsh": "^"}
DPI = 110
FONT = 9.0  # points, the smallest text of a figure: 13.75 px at DPI, readable at 1:1
# The pages show figures at their saved size (index.html: at most the page's width).


def _save(fig, path: Path) -> Path:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, metadata={"Software": None})
    plt.close(fig)
    return write_text_atomic(path, buf.getvalue())


def score_vs_compute(env_id: str, rows: list[Row], path: Path) -> Path:
    """Mean return (95 % CI) against the median compute time of ``act`` per step."""
    # Tall enough for a legend of every row at FONT (about 0.22 in per entry).
    fig, ax = plt.subplots(figsize=(9.6, max(4.0, 0.8 + 0.24 * len(rows))))
    colors: dict[str, str] = {}
    for row in rows:
        color = colors.setdefault(row.policy, f"C{len(colors) % 10}")
        x = max(row.compute_p50_us, 0.1)
        y, lo, hi = row.ret.value, row.ret.low, row.ret.high
        lag = "" if row.latency == "none" else f", latency {row.latency}"
        ax.errorbar(
            x,
            y,
            yerr=[[y - lo], [hi - y]],
            fmt=MARKERS.get(row.profile, "D"),
            color=color,
            capsize=3,
            ms=7,
            alpha=0.85,
            label=f"{row.policy} ({row.profile}{lag}): {100 * row.success.value:.0f} % success",
        )
    ax.set_xscale("log")
    ax.legend(fontsize=FONT, loc="center left", bbox_to_anchor=(1.01, 0.5), frameon=False)
    ax.set_xlabel("median compute time of act() per control step [us] (log)", fontsize=FONT + 1)
    ax.set_ylabel("episode return (mean over seeds, 95 % CI)", fontsize=FONT + 1)
    ax.tick_params(labelsize=FONT)
    ax.set_title(f"{env_id}: score vs compute time", fontsize=FONT + 2)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


def _number(x: object) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def learning_curves(curves: Path, path: Path) -> Path | None:
    """Evaluation return vs env steps of every training curve under ``curves``
    (``ALGO/PROFILE/seedS/ENV.json``): one panel per env, one colour per (algorithm,
    training profile), one line per training seed."""
    found: dict[str, dict[tuple, list[dict]]] = defaultdict(lambda: defaultdict(list))
    for file in sorted(curves.glob("**/*.json")):
        try:
            data = json.loads(file.read_text(encoding="utf-8"))
        except (OSError, ValueError) as e:
            raise ValueError(f"training curve {file}: not a JSON file ({e})") from None
        if not isinstance(data, dict) or not data.get("timesteps"):
            continue  # not a curve, or one without an evaluation yet
        n = len(data["timesteps"]) if isinstance(data["timesteps"], list) else -1
        for key in ("timesteps", "return_mean", "return_std"):
            v = data.get(key)
            if not isinstance(v, list) or len(v) != n or not all(_number(x) for x in v):
                raise ValueError(f"training curve {file}: {key} must be a list of {n} numbers")
        for key in ("env_id", "algo"):
            if not isinstance(data.get(key), str):
                raise ValueError(f"training curve {file}: {key} must be a string")
        found[data["env_id"]][(data["algo"], str(data.get("profile", "")))].append(data)
    if not found:
        return None
    n = len(found)
    cols = min(4, n)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4.0 * cols, 3.0 * rows), squeeze=False)
    for ax, (env_id, runs) in zip(axes.flat, sorted(found.items()), strict=False):
        for color, ((algo, profile), seeds) in enumerate(sorted(runs.items())):
            label = f"{algo.upper()} {profile} ({len(seeds)} seeds)"
            for i, data in enumerate(seeds):
                t, m = data["timesteps"], data["return_mean"]
                s = data["return_std"]
                ax.plot(t, m, "o-", ms=2, lw=1, color=f"C{color}", label=None if i else label)
                ax.fill_between(
                    t,
                    [a - b for a, b in zip(m, s, strict=True)],
                    [a + b for a, b in zip(m, s, strict=True)],
                    color=f"C{color}",
                    alpha=0.1,
                )
        ax.set_title(env_id.split("/")[-1], fontsize=FONT + 1)
        ax.set_xlabel("env steps", fontsize=FONT)
        ax.set_ylabel("eval return", fontsize=FONT)
        ax.tick_params(labelsize=FONT)
        ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 0))
        ax.xaxis.get_offset_text().set_fontsize(FONT)
        ax.yaxis.get_offset_text().set_fontsize(FONT)
        ax.legend(fontsize=FONT)
        ax.grid(True, alpha=0.3)
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    fig.tight_layout()
    return _save(fig, path)
