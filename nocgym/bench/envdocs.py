"""One Markdown page per registered env: its task, observation and action layout, frames.

The leaderboard links these pages (``leaderboards/envs/<name>.md``) so that a reader
can see what a row's task is. Everything comes from the code: the env class's docstring
(its documentation page), ``obs_layout``, the action space and the registration.
"""

from __future__ import annotations

import inspect
import os
import re
from pathlib import Path

import gymnasium as gym
import numpy as np

from nocgym.io import write_text_atomic


def _bounds(low: np.ndarray, high: np.ndarray) -> str:
    if np.all(low == low.flat[0]) and np.all(high == high.flat[0]):
        return f"[{low.flat[0]:g}, {high.flat[0]:g}] each"
    return ", ".join(f"[{a:g}, {b:g}]" for a, b in zip(low, high, strict=True))


def _values(v: np.ndarray) -> str:
    if np.all(v == v.flat[0]):
        return f"{v.flat[0]:g} each"
    return "(" + ", ".join(f"{x:.3g}" for x in v) + ")"


def env_page(env_id: str, frames: Path | None, videos: dict[str, Path] | None = None) -> str:
    """The Markdown page of ``env_id``: ``frames`` a frame strip to show, ``videos``
    animated pictures by policy name (``nocgym video``), if there are any."""
    import nocgym

    reg = nocgym.ENVS[env_id]
    env = gym.make(env_id)
    u = env.unwrapped
    space = u.action_space
    doc = inspect.getdoc(type(u)) or ""
    task = u.task
    task_doc = inspect.getdoc(type(task))
    lines = [
        f"# {env_id}",
        "",
        f"`{reg.entry_point}`, tags {', '.join(f'`{t}`' for t in reg.tags) or 'none'}; "
        f"reference controller `{reg.reference}`; {reg.max_episode_steps} control steps "
        f"at {1 / u.dt:g} Hz (physics {1 / u.physics_dt:g} Hz). Generated from the code "
        "by `nocgym leaderboard`.",
        "",
    ]
    scaling = u.action_scaling
    if videos:  # side by side, one column per policy
        lines += [
            "| " + " | ".join(videos) + " |",
            "|" + "---|" * len(videos),
            "| " + " | ".join(f"![{p}]({v.as_posix()})" for p, v in videos.items()) + " |",
            "",
        ]
    if frames is not None:
        lines += [f"![frames]({frames.as_posix()})", ""]
    lines += [
        "## Action (default mode)",
        "",
        f"`action_mode = {u.action_mode!r}`: shape {tuple(space.shape)}, bounds "
        f"{_bounds(space.low, space.high)}: normalized, 0 at the nominal command "
        f"{_values(scaling.nominal)}, -1 and +1 at the physical limits "
        f"{_bounds(scaling.low, scaling.high)} (the bounds with `action_units='physical'`).",
        "",
        "## Observation layout",
        "",
        u.obs_layout.table(),
        "",
        "## Documentation (the class docstring)",
        "",
        _nested(doc),
    ]
    if task_doc:
        where = f"{type(task).__module__}:{type(task).__name__}"
        lines += ["", f"## The task: `{task.name}` (`{where}`)", "", _nested(task_doc)]
    env.close()
    return "\n".join(lines) + "\n"


def _nested(doc: str) -> str:
    """A docstring's headings one level down, under this page's."""
    return re.sub(r"^(#+) ", r"\1## ", doc, flags=re.MULTILINE)


PICTURES = Path("docs/img")  # strips and animated pictures (``nocgym video docs/img``)


# Policies with a GIF per env (docs/img/ENV-POLICY.gif): ppo is trained under nominal,
# ppo-ideal in the off-the-shelf simulator, both shown under nominal hardware.
VIDEO_POLICIES = ("reference", "mpc", "ppo", "ppo-ideal")


def videos_of(env_id: str, relative_to: Path, pictures: Path = PICTURES) -> dict[str, Path]:
    """The animated pictures of ``env_id`` by policy, as paths relative to a folder."""
    name = env_id.split("/")[-1]
    return {
        policy: Path(os.path.relpath(gif, relative_to))
        for policy in VIDEO_POLICIES
        if (gif := pictures / f"{name}-{policy}.gif").is_file()
    }


def write_env_pages(out: Path, frames_dir: Path = PICTURES) -> dict[str, Path]:
    """Writes ``out/<name>.md`` for every registered env; returns id -> page."""
    import nocgym

    pages = {}
    for env_id in sorted(nocgym.ENVS):
        name = env_id.split("/")[-1]
        strip = frames_dir / f"{name}.png"
        rel = Path(os.path.relpath(strip, out)) if strip.is_file() else None
        page = env_page(env_id, rel, videos_of(env_id, out, frames_dir))
        pages[env_id] = write_text_atomic(out / f"{name}.md", page)
    return pages
