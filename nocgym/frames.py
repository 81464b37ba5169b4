"""Frame strips: a few rendered frames of an episode in a grid, each with its time.

Without explicit times the frames are chosen where things happen: the episode is
rendered at ``candidates`` evenly spaced times and, after the start, each frame is the
moment of fastest motion (``Recording.activity``: how far the bodies have moved) in its
stretch of the episode, the stretches cut by a blend of elapsed time and of motion, so
a burst of motion (a push, a jump, a window pass) gets more frames than a quiet hover.
An episode that ended early (a fall) ends its strip on that moment.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from nocgym.video import (
    Recording,
    check_env_id,
    episode_seconds,
    format_time,
    record,
)

MAX_FRAMES = 24
MOTION_SHARE = 0.6  # of the spacing that follows motion; the rest follows time


def pick_frames(times: np.ndarray, activity: np.ndarray, count: int,
                motion_share: float = MOTION_SHARE, keep_last: bool = False) -> np.ndarray:
    """Indices (increasing) of ``count`` frames where things happen.

    The first frame is the start. The rest of the episode is cut into equal stretches of
    progress = ``motion_share`` x cumulative motion + (1 - ``motion_share``) x elapsed
    time (both scaled to [0, 1]), so a burst of motion spans more stretches than a quiet
    spell; each stretch gives its frame of fastest motion (the middle one where nothing
    moves), at least half a stretch (and a quarter of the episode's length over the
    stretches) after the frame before; stretches left without a frame (a jolt within one
    step) give their place to the frames farthest in time from the others. With
    ``keep_last`` the last
    frame is the last one (an episode that ended: the fall, the crash). All the frames
    when there are no more than ``count``.
    """
    times, activity = np.asarray(times, float), np.asarray(activity, float)
    if times.shape != activity.shape or times.ndim != 1 or times.size == 0:
        raise ValueError("times and activity must be 1-d arrays of one nonzero length")
    if not (isinstance(count, int | np.integer) and count >= 1):
        raise ValueError(f"count must be an int >= 1, got {count!r}")
    if not 0.0 <= motion_share <= 1.0:
        raise ValueError(f"motion_share must be in [0, 1], got {motion_share!r}")
    n = times.size
    if count >= n:
        return np.arange(n)
    if count == 1:
        return np.array([n - 1 if keep_last else 0])

    def unit(x: np.ndarray) -> np.ndarray:
        span = x[-1] - x[0]
        return (x - x[0]) / span if span > 0 else np.linspace(0.0, 1.0, n)

    progress = motion_share * unit(activity) + (1 - motion_share) * unit(times)
    # motion rate around each frame (one-sided at the ends)
    ahead, behind = np.r_[1:n, n - 1], np.r_[0, 0:n - 1]
    dt = np.maximum(times[ahead] - times[behind], 1e-12)
    rate = (activity[ahead] - activity[behind]) / dt
    slots = count - 1 - int(keep_last)
    last = n - 1 if keep_last else n  # frames the stretches choose from: 1 .. last - 1
    chosen = [0]
    edges = np.linspace(0.0, 1.0, slots + 1)
    gap = (times[-1] - times[0]) / (4 * max(slots, 1))  # and a quarter of a time stretch
    for lo, hi in itertools.pairwise(edges):
        inside = np.flatnonzero((progress > lo) & (progress <= hi))
        inside = inside[(inside > chosen[-1]) & (inside < last)]
        if inside.size == 0:
            continue
        # half a stretch from the last pick: two stretches' peaks at their common edge
        # would show one moment twice
        apart = inside[(progress[inside] >= progress[chosen[-1]] + (hi - lo) / 2)
                       & (times[inside] >= times[chosen[-1]] + gap)]
        if apart.size == 0:
            continue
        inside = apart
        if rate[inside].max() <= 1e-12:  # nothing moves: the middle of the stretch
            i = inside[np.argmin(np.abs(progress[inside] - (lo + hi) / 2))]
        else:
            i = inside[np.argmax(rate[inside])]
        chosen.append(int(i))
    if keep_last:
        chosen.append(n - 1)
    # a burst within one step leaves stretches empty: the frames farthest in time from
    # those chosen fill in
    while len(chosen) < count:
        free = np.setdiff1d(np.arange(n), chosen)
        far = np.min(np.abs(times[free][:, None] - times[chosen][None, :]), axis=1)
        chosen.append(int(free[np.argmax(far)]))
    return np.asarray(sorted(chosen))


def strip_figure(rec: Recording, path: str | Path, *, columns: int | None = None,
                 title: str | None = None) -> Path:
    """Writes the frames of ``rec`` as a grid (``columns`` wide), each titled with its
    time, the whole titled with the env and the policy."""
    from matplotlib.figure import Figure

    n = len(rec.frames)
    if n == 0:
        raise ValueError("the recording has no frame")
    cols = min(n, columns or n)
    if cols < 1:
        raise ValueError(f"columns must be >= 1, got {columns!r}")
    rows = -(-n // cols)
    h, w = rec.frames[0].shape[:2]
    dpi = 100
    head, label = 0.32, 0.24  # inches: the title, each frame's label
    fig = Figure(figsize=(cols * w / dpi, rows * (h / dpi + label) + head), dpi=dpi)
    height = fig.get_figheight()
    for i, (t, frame) in enumerate(zip(rec.times, rec.frames, strict=True)):
        r, c = divmod(i, cols)
        top = 1 - (head + r * (h / dpi + label) + label) / height
        ax = fig.add_axes((c / cols, top - (h / dpi) / height, 1 / cols, (h / dpi) / height))
        ax.imshow(frame, interpolation="nearest")
        ax.set_axis_off()
        end = " (end)" if rec.ended is not None and t >= rec.ended else ""
        fig.text((c + 0.5) / cols, top + 0.04 / height, format_time(t) + end,
                 ha="center", va="bottom", fontsize=10)
    fig.text(0.5, 1 - 0.06 / height, title or f"{rec.name}, {rec.policy}", ha="center",
             va="top", fontsize=11, weight="bold")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp.png")
    fig.savefig(tmp, dpi=dpi, facecolor="white")
    tmp.replace(path)
    return path


def frame_strip(
    env_id: str,
    path: str | Path,
    times: Sequence[float] | None = None,
    *,
    count: int = 6,
    columns: int = 3,
    seconds: float | None = None,
    candidates: int = 48,
    seed: int = 0,
    width: int = 320,
    height: int = 240,
    policy: str = "reference",
    profile: str = "nominal",
    env_kwargs: Mapping[str, Any] | None = None,
) -> Path:
    """Renders ``env_id`` under ``policy`` (reference, mpc, zero or PATH.zip) into a grid
    of frames labelled with their times, written to ``path`` (PNG).

    ``times`` [s] picks the frames; without them ``count`` frames are chosen from
    ``candidates`` renders over the first ``seconds`` (default: the whole episode) where
    things happen (``pick_frames``). A frame after the episode ended is not drawn: the
    last one shows the end, labelled so.
    """
    check_env_id(env_id)
    if not (isinstance(count, int | np.integer) and 1 <= count <= MAX_FRAMES):
        raise ValueError(f"count must be an int in [1, {MAX_FRAMES}], got {count!r}")
    if not (isinstance(columns, int | np.integer) and 1 <= columns <= MAX_FRAMES):
        raise ValueError(f"columns must be an int in [1, {MAX_FRAMES}], got {columns!r}")
    if not (isinstance(candidates, int | np.integer) and 2 <= candidates <= 1000):
        raise ValueError(f"candidates must be an int in [2, 1000], got {candidates!r}")
    if times is not None:
        if not 1 <= len(times) <= MAX_FRAMES:
            raise ValueError(f"times must hold 1 to {MAX_FRAMES} times, got {len(times)}")
        rec = record(env_id, times, policy=policy, seed=seed, width=width, height=height,
                     profile=profile, env_kwargs=env_kwargs)
    else:
        span = episode_seconds(env_id) if seconds is None else seconds
        if not (np.isfinite(span) and span > 0):
            raise ValueError(f"seconds must be > 0, got {seconds!r}")
        rec = record(env_id, np.linspace(0.0, span, candidates), policy=policy, seed=seed,
                     width=width, height=height, profile=profile, env_kwargs=env_kwargs)
        rec = rec.subset(pick_frames(rec.times, rec.activity, count,
                                     keep_last=rec.ended is not None))
    return strip_figure(rec, path, columns=columns)
