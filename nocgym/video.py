"""Moving pictures of the envs: episodes rendered headless to GIF, MP4 or WebM, and
MuJoCo's interactive viewer where a display exists.

``record`` steps an env under a policy and renders it at the requested times (the env's
own camera, ``MUJOCO_GL=egl`` by default); ``write_video`` writes the frames, each with
its time and the policy's name in a corner; ``video`` does both. ``view`` opens
``mujoco.viewer`` and steps the env in real time when ``$DISPLAY`` or
``$WAYLAND_DISPLAY`` is set, and writes a video otherwise.

A policy is named as on the command line: ``reference`` (the env's registered classic
controller), ``mpc`` (``MPCPolicy``; the quadrupeds in ``action_mode="pd_ff"``),
``zero``, or the path of a Stable-Baselines3 policy file (``.zip``, loaded with its
sidecar by ``nocgym.rl.artifact``).

``python -m nocgym.video [FOLDER] [ID ...]`` writes the README's pictures: a GIF of
the reference controller of every env, one of the MPC where it has a model, and a
frame strip of each (``nocgym.frames``) into FOLDER (``docs/img``).
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

import nocgym

FORMATS = (".gif", ".mp4", ".webm")
MAX_SECONDS = 600.0  # one video, simulated time
MAX_FPS = 60
MIN_SIDE, MAX_SIDE = 16, 3840
VIEWER_FRAME = 1 / 60  # s of simulated time between two updates of the viewer's window
# Envs whose robot MPCPolicy has a model (the fiducial tasks have none).
MPC_ENVS = (
    "nocgym/Joint-v0",
    "nocgym/Ballbot-Balance-v0",
    "nocgym/Ballbot-GoTo-v0",
    "nocgym/Ballbot-Joystick-v0",
    "nocgym/Hexrotor-Hover-v0",
    "nocgym/Hexrotor-GoTo-v0",
    "nocgym/Hexrotor-Window-v0",
    "nocgym/Hexrotor-TwoWindow-v0",
    "nocgym/HyQ-Stand-v0",
    "nocgym/HyQ-Trot-v0",
    "nocgym/HyQ-SquatJump-v0",
    "nocgym/HyQ-WalkTo-v0",
    "nocgym/ANYmal-Stand-v0",
    "nocgym/ANYmal-Trot-v0",
    "nocgym/ANYmal-SquatJump-v0",
)


def check_env_id(env_id: str) -> None:
    """``ValueError`` unless ``env_id`` is a registered nocgym id."""
    if env_id not in nocgym.ENVS:
        raise ValueError(f"env_id must be a nocgym id, got {env_id!r}; known: "
                         f"{', '.join(sorted(nocgym.ENVS))}")


def policy_spec(env_id: str, policy: str):
    """The benchmark's ``PolicySpec`` of ``policy`` (reference, mpc, zero or PATH.zip)."""
    from nocgym.bench.policy import PolicySpec

    check_env_id(env_id)
    if policy == "reference":
        if nocgym.ENVS[env_id].reference is None:
            raise ValueError(f"{env_id} registers no reference controller")
        return PolicySpec("reference", "reference")
    if policy == "mpc":
        pd_ff = "quadruped" in nocgym.ENVS[env_id].tags  # torques and targets
        return PolicySpec(
            "mpc", "class", target="nocgym.controllers.mpc:MPCPolicy",
            env_kwargs={"action_mode": "pd_ff"} if pd_ff else {},
        )
    if policy == "zero":
        return PolicySpec("zero", "zero")
    if policy.endswith(".zip"):
        if not Path(policy).is_file():
            raise ValueError(f"policy file {policy!r} does not exist")
        return PolicySpec(Path(policy).stem, "sb3", path=policy)
    raise ValueError(
        f"policy must be 'reference', 'mpc', 'zero' or the path of an SB3 .zip, got {policy!r}"
    )


def learned_policy_files(name: str) -> dict[str, str]:
    """The shipped PPO policies of env ``name`` (``Joint-v0``) shown on its pages: trained
    under nominal hardware (``ppo``) and in the off-the-shelf simulator (``ppo-ideal``),
    training seed 0 of each."""
    folder = Path(nocgym.__file__).parents[1] / "leaderboards" / "policies" / "ppo"
    return {
        "ppo": str(folder / "nominal" / "seed0" / f"{name}.zip"),
        "ppo-ideal": str(folder / "ideal" / "seed0" / f"{name}.zip"),
    }


def policy_label(policy: str) -> str:
    """The name shown on pictures: ``reference``, ``mpc``, ``zero``; for a policy file,
    ``ALGO (trained PROFILE, seed S)`` from its sidecar, else the file's folder and name."""
    if not policy.endswith(".zip"):
        return policy
    p = Path(policy)
    try:
        meta = json.loads(p.with_suffix(".json").read_text())
        return f"{meta['algo']} (trained {meta['profile']}, seed {meta['seed']})"
    except (OSError, ValueError, KeyError, TypeError):
        return f"{p.parent.name}/{p.stem}" if p.parent.name else p.stem


def episode_seconds(env_id: str, env: Any | None = None) -> float:
    """The default episode length of ``env_id`` [s] (``max_episode_steps`` control steps)."""
    import gymnasium as gym

    reg = nocgym.ENVS[env_id]
    if env is None:
        env = gym.make(env_id)
        dt = env.unwrapped.dt
        env.close()
    else:
        dt = env.unwrapped.dt
    return reg.max_episode_steps * dt


def _check_range(name: str, value: float, low: float, high: float) -> None:
    if not (np.isfinite(value) and low <= value <= high):
        raise ValueError(f"{name} must be in [{low:g}, {high:g}], got {value!r}")


def check_size(width: int, height: int) -> None:
    """``ValueError`` unless both sides are even integers in [MIN_SIDE, MAX_SIDE] pixels
    (video codecs need even sides)."""
    for name, v in (("width", width), ("height", height)):
        if not isinstance(v, int | np.integer) or isinstance(v, bool):
            raise ValueError(f"{name} must be an int, got {v!r}")
        _check_range(name, v, MIN_SIDE, MAX_SIDE)
        if v % 2:
            raise ValueError(f"{name} must be even (video codecs need it), got {v}")


@dataclass
class Recording:
    """Frames of one episode under one policy.

    times[i] is the simulated time [s] of frames[i]; activity[i] the summed path length
    [m] of every body up to it (how much has moved: where things happen). ``ended`` is
    the time the episode ended before the last requested frame (a fall, a crash, the
    task's end), else None; then the last frame shows that moment. ``outcome`` is the
    env's ``info["outcome"]`` when the episode ended.
    """

    env_id: str
    policy: str
    times: np.ndarray
    frames: list[np.ndarray]
    activity: np.ndarray
    ended: float | None = None
    outcome: dict[str, Any] | None = None
    wall_seconds: float = 0.0
    render_seconds: float = 0.0
    env_info: dict[str, Any] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.env_id.split("/")[-1]

    def subset(self, keep: np.ndarray | Sequence[int]) -> Recording:
        """The same recording with only the frames ``keep`` (indices or a mask)."""
        idx = np.arange(len(self.frames))[np.asarray(keep)]
        return replace(self, times=self.times[idx], frames=[self.frames[i] for i in idx],
                       activity=self.activity[idx])


def record(
    env_id: str,
    times: Iterable[float],
    *,
    policy: str = "reference",
    seed: int = 0,
    width: int = 320,
    height: int = 240,
    profile: str = "nominal",
    env_kwargs: Mapping[str, Any] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Recording:
    """Runs one episode of ``env_id`` under ``policy`` and renders it at ``times`` [s].

    A time is taken at the nearest control step; the episode stops after the last time,
    or earlier when it ends (its last frame is then the end). ``progress(i, n)`` is called
    after every frame. ``ValueError`` for an unknown id or policy, a policy that cannot be
    built for the env (MPC without a model), or a time outside [0, MAX_SECONDS].
    """
    import gymnasium as gym

    spec = policy_spec(env_id, policy)
    check_size(width, height)
    targets = np.sort(np.asarray(list(times), dtype=float))
    if targets.size == 0:
        raise ValueError("times must hold at least one time")
    for t in (targets[0], targets[-1]):
        _check_range("times", float(t), 0.0, MAX_SECONDS)
    kwargs = {**spec.env_kwargs, **(env_kwargs or {})}
    started = time.perf_counter()
    try:
        env = gym.make(
            env_id, render_mode="rgb_array", width=width, height=height, profile=profile,
            **kwargs,
        )
    except TypeError as e:  # an unknown keyword of the env
        raise ValueError(f"{env_id}: {e}") from None
    try:
        actor = spec.build(env, env_id)
        base = env.unwrapped
        dt = base.dt
        obs, _ = env.reset(seed=seed)
        actor.reset(seed)
        data = base.data
        frames: list[np.ndarray] = []
        shown: list[int] = []  # control step of each frame
        activity: list[float] = []
        moved, step, ended, outcome, rendering = 0.0, 0, None, None, 0.0
        steps = np.rint(targets / dt).astype(int)
        for target in steps:
            while step < target and ended is None:
                before = data.xpos[1:].copy()
                obs, _, terminated, truncated, info = env.step(actor.act(obs))
                moved += float(np.linalg.norm(data.xpos[1:] - before, axis=1).sum())
                step += 1
                if terminated or truncated:
                    ended, outcome = step, info.get("outcome")
            if not shown or shown[-1] < step:  # two times at one control step: one frame
                a = time.perf_counter()
                frames.append(env.render())
                rendering += time.perf_counter() - a
                shown.append(step)
                activity.append(moved)
                if progress is not None:
                    progress(len(frames), len(steps))
            if ended is not None:
                break
    finally:
        env.close()
    early = ended is not None and ended < steps[-1]
    return Recording(
        env_id=env_id, policy=policy_label(policy), times=np.asarray(shown) * dt,
        frames=frames, activity=np.asarray(activity), ended=ended * dt if early else None,
        outcome=outcome,
        wall_seconds=time.perf_counter() - started, render_seconds=rendering,
        env_info={"profile": profile, "seed": seed, "control_dt": dt, **kwargs},
    )


def format_time(t: float) -> str:
    """``t = 1.2 s``: at most two decimals, no trailing zeros."""
    text = f"{t:.2f}".rstrip("0").rstrip(".")
    return f"t = {text} s"


def _font(size: int):
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow without FreeType: the fixed bitmap font
        return ImageFont.load_default()


def caption(frame: np.ndarray, text: str) -> np.ndarray:
    """``frame`` with ``text`` in white on a dark box in its top left corner."""
    from PIL import Image, ImageDraw

    image = Image.fromarray(frame).convert("RGB")
    h = image.height
    font = _font(max(10, h // 16))
    draw = ImageDraw.Draw(image, "RGBA")
    pad = max(2, h // 80)
    box = draw.textbbox((2 * pad, 2 * pad), text, font=font)
    draw.rectangle((box[0] - pad, box[1] - pad, box[2] + pad, box[3] + pad),
                   fill=(0, 0, 0, 150))
    draw.text((2 * pad, 2 * pad), text, font=font, fill=(255, 255, 255, 255))
    return np.asarray(image)


def labelled_frames(rec: Recording) -> list[np.ndarray]:
    """Every frame of ``rec`` captioned with its time and the policy."""
    out = []
    for t, frame in zip(rec.times, rec.frames, strict=True):
        end = " (end)" if rec.ended is not None and t >= rec.ended else ""
        out.append(caption(frame, f"t = {t:.2f} s   {rec.policy}{end}"))
    return out


def _write_gif(frames: Sequence[np.ndarray], path: Path, fps: float, colors: int) -> None:
    from PIL import Image

    images = [Image.fromarray(f) for f in frames]
    # One palette for every frame (from a few frames side by side), no dithering (it
    # changes every frame); the last index is transparent: a pixel whose colour is the
    # one already shown is left as it is, so that still parts cost next to nothing.
    picks = [images[i] for i in np.linspace(0, len(images) - 1, min(6, len(images))).astype(int)]
    w, h = picks[0].size
    sheet = Image.new("RGB", (w * len(picks), h))
    for i, im in enumerate(picks):
        sheet.paste(im, (i * w, 0))
    quantizer = sheet.quantize(colors=colors - 1, method=Image.Quantize.MEDIANCUT)
    colours = quantizer.getpalette() or []
    clear = min(len(colours) // 3, colors - 1)  # the transparent index, after the colours
    palette = [*colours[: 3 * clear], 0, 0, 0]
    shown = None
    out = []
    for im in images:
        index = np.asarray(im.quantize(palette=quantizer, dither=Image.Dither.NONE))
        delta = index.copy()
        if shown is not None:
            delta[index == shown] = clear
        shown = index
        frame = Image.fromarray(delta.astype(np.uint8), mode="P")
        frame.putpalette(palette)
        out.append(frame)
    out[0].save(
        path, save_all=True, append_images=out[1:], duration=round(1000 / fps), loop=0,
        optimize=False, disposal=1, transparency=clear,
    )


def _write_cv2(frames: Sequence[np.ndarray], path: Path, fps: float) -> None:
    import cv2

    h, w = frames[0].shape[:2]
    fourcc = {".mp4": "mp4v", ".webm": "VP90"}[path.suffix]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), float(fps), (w, h))
    if not writer.isOpened():
        raise RuntimeError(f"OpenCV cannot write {path.suffix} ({fourcc}) here; use .gif")
    try:
        for f in frames:
            writer.write(np.ascontiguousarray(f[:, :, ::-1]))
    finally:
        writer.release()


def write_video(
    frames: Sequence[np.ndarray], path: str | Path, fps: float, *, colors: int = 128
) -> Path:
    """Writes ``frames`` (RGB uint8, one size) to ``path`` (.gif, .mp4 or .webm), atomically.

    GIF: one palette of ``colors`` colours, no dithering (Pillow); MP4 (MPEG-4 part 2) and
    WebM (VP9): OpenCV's FFmpeg.
    """
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise ValueError(f"path must end in one of {', '.join(FORMATS)}, got {str(path)!r}")
    if not frames:
        raise ValueError("frames must hold at least one frame")
    _check_range("fps", fps, 1, MAX_FPS)
    _check_range("colors", colors, 2, 256)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp{path.suffix.lower()}")
    try:
        if path.suffix.lower() == ".gif":
            _write_gif(frames, tmp, fps, int(colors))
        else:
            _write_cv2(frames, tmp.with_suffix(path.suffix.lower()), fps)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


@dataclass(frozen=True)
class VideoResult:
    path: Path
    frames: int
    seconds: float  # simulated
    wall_seconds: float
    bytes: int
    ended: float | None


def video(
    env_id: str,
    path: str | Path,
    *,
    policy: str = "reference",
    seconds: float = 4.0,
    fps: int = 20,
    width: int = 320,
    height: int = 240,
    seed: int = 0,
    profile: str = "nominal",
    colors: int = 128,
    env_kwargs: Mapping[str, Any] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> VideoResult:
    """Renders ``seconds`` of ``env_id`` under ``policy`` at ``fps`` to ``path``.

    The video stops early when the episode ends (its last frame is that moment). Every
    frame carries its simulated time and the policy's name. At the defaults (320 x 240,
    20 fps, 4 s) a GIF is about 0.1-1 MB.
    """
    check_env_id(env_id)
    if Path(path).suffix.lower() not in FORMATS:
        raise ValueError(f"path must end in one of {', '.join(FORMATS)}, got {str(path)!r}")
    _check_range("seconds", seconds, 1e-3, MAX_SECONDS)
    if not isinstance(fps, int | np.integer) or isinstance(fps, bool):
        raise ValueError(f"fps must be an int, got {fps!r}")
    _check_range("fps", fps, 1, MAX_FPS)
    started = time.perf_counter()
    n = int(np.floor(seconds * fps + 1e-9)) + 1
    rec = record(
        env_id, np.arange(n) / fps, policy=policy, seed=seed, width=width, height=height,
        profile=profile, env_kwargs=env_kwargs, progress=progress,
    )
    out = write_video(labelled_frames(rec), path, fps, colors=colors)
    return VideoResult(
        path=out, frames=len(rec.frames), seconds=float(rec.times[-1]),
        wall_seconds=time.perf_counter() - started, bytes=out.stat().st_size, ended=rec.ended,
    )


# -- the interactive viewer --------------------------------------------------------------


def display_available(environ: Mapping[str, str] | None = None) -> bool:
    """Whether a window can be opened: ``$DISPLAY`` (X11) or ``$WAYLAND_DISPLAY`` set."""
    env = os.environ if environ is None else environ
    return bool(env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"))


def _camera_id(base: Any) -> int:
    """The id of the camera the env renders with (-1: MuJoCo's free camera)."""
    import mujoco

    camera = getattr(base, "camera", -1)
    if isinstance(camera, str):
        return mujoco.mj_name2id(base.model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    return int(camera)


def view_interactive(
    env_id: str,
    *,
    policy: str = "reference",
    seconds: float | None = None,
    seed: int = 0,
    profile: str = "nominal",
    speed: float = 1.0,
    env_kwargs: Mapping[str, Any] | None = None,
) -> int:
    """Steps ``env_id`` under ``policy`` in MuJoCo's passive viewer at ``speed`` x real time
    until the window is closed (or ``seconds`` of simulated time); a new episode (next
    seed) starts whenever one ends. The window is updated every ``VIEWER_FRAME`` of
    simulated time, and paced to real time when the policy is fast enough (the quadruped
    NMPC is slower on a small machine). The viewer starts in the env's render camera (Esc
    frees it). Returns the number of episodes shown."""
    import gymnasium as gym
    import mujoco.viewer

    spec = policy_spec(env_id, policy)
    _check_range("speed", speed, 0.01, 100.0)
    if seconds is not None:
        _check_range("seconds", seconds, 1e-3, 1e9)
    env = gym.make(env_id, profile=profile, **{**spec.env_kwargs, **(env_kwargs or {})})
    episodes = 0
    try:
        actor = spec.build(env, env_id)
        base = env.unwrapped
        obs, _ = env.reset(seed=seed)
        actor.reset(seed)
        episodes, t = 1, 0.0
        with mujoco.viewer.launch_passive(base.model, base.data) as viewer:
            camera = _camera_id(base)
            if camera >= 0:  # the env's own camera (Esc in the viewer frees it)
                with viewer.lock():
                    viewer.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
                    viewer.cam.fixedcamid = camera
            wall, shown = time.perf_counter(), -1.0
            while viewer.is_running() and (seconds is None or t < seconds):
                with viewer.lock():
                    obs, _, terminated, truncated, _ = env.step(actor.act(obs))
                    if terminated or truncated:
                        obs, _ = env.reset(seed=seed + episodes)
                        actor.reset(seed + episodes)
                        episodes += 1
                t += base.dt
                if t - shown >= VIEWER_FRAME - 1e-9:  # the window at its rate, not the env's
                    viewer.sync()
                    shown = t
                    ahead = t / speed - (time.perf_counter() - wall)
                    if ahead > 0:
                        time.sleep(ahead)
    finally:
        env.close()
    return episodes


# -- the README's pictures ---------------------------------------------------------------


def write_capped(rec: Recording, path: Path, fps: int, max_bytes: int) -> tuple[int, int]:
    """Writes ``rec`` as a GIF of 64 colours at ``fps``, or at half the rate if that is
    larger than ``max_bytes``; returns (bytes, fps written)."""
    frames = labelled_frames(rec)
    write_video(frames, path, fps, colors=64)
    if path.stat().st_size > max_bytes and fps >= 2 and len(frames) > 2:
        fps //= 2
        write_video(frames[:: 2], path, fps, colors=64)
    return path.stat().st_size, fps


def _cached(cache: str | Path | None, key: str, times: np.ndarray,
            make: Callable[[], Recording]) -> Recording:
    """``make()``, or the recording kept under ``cache/key.npz`` if it has these times."""
    if cache is None:
        return make()
    path = Path(cache) / f"{key}.npz"
    if path.is_file():
        with np.load(path, allow_pickle=False) as z:
            if np.array_equal(z["requested"], times):
                ended = float(z["ended"]) if z["ended"].size else None
                return Recording(
                    env_id=str(z["env_id"]), policy=str(z["policy"]), times=z["times"],
                    frames=list(z["frames"]), activity=z["activity"], ended=ended,
                    wall_seconds=float(z["wall_seconds"]),
                    render_seconds=float(z["render_seconds"]),
                )
    rec = make()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp.npz")
    np.savez_compressed(
        tmp, requested=times, env_id=rec.env_id, policy=rec.policy, times=rec.times,
        frames=np.asarray(rec.frames), activity=rec.activity,
        ended=np.asarray([] if rec.ended is None else rec.ended, float),
        wall_seconds=rec.wall_seconds, render_seconds=rec.render_seconds,
    )
    tmp.replace(path)
    return rec


def docs_pictures(
    folder: str | Path = "docs/img",
    env_ids: Sequence[str] | None = None,
    *,
    seconds: float = 4.0,
    fps: int = 20,
    strip_seconds: float = 10.0,
    strip_candidates: int = 24,
    max_bytes: int = 800_000,
    cache: str | Path | None = None,
    log: Callable[[str], None] = print,
) -> list[dict[str, Any]]:
    """Writes the README's pictures of every env into ``folder``: ``ID-reference.gif``,
    where MPCPolicy has a model ``ID-mpc.gif``, and where PPO is shipped ``ID-ppo.gif``
    and ``ID-ppo-ideal.gif`` (``learned_policy_files``; the first ``seconds`` at ``fps``,
    320 x 240, at half the rate where a GIF would be larger than ``max_bytes``), and the
    frame strip ``ID.png`` of the MPC (else of the reference) over the first
    ``strip_seconds`` of the episode, from the same run as its GIF (its frames and
    ``strip_candidates`` more after them). With a ``cache`` folder the recordings are
    kept there (``.npz``) and reused, so that pictures can be redrawn without running
    the episodes again. Returns one row of sizes and timings per file."""
    from nocgym.frames import pick_frames, strip_figure

    folder = Path(folder)
    rows: list[dict[str, Any]] = []
    for env_id in env_ids or list(nocgym.ENVS):
        check_env_id(env_id)
        name = env_id.split("/")[-1]
        classic = ["reference"] + (["mpc"] if env_id in MPC_ENVS else [])
        files = {p: f for p, f in learned_policy_files(name).items() if Path(f).is_file()}
        for policy in classic + list(files):
            source = files.get(policy, policy)
            times = np.arange(int(np.floor(seconds * fps + 1e-9)) + 1) / fps
            strip = policy == classic[-1]
            span = min(episode_seconds(env_id), strip_seconds)
            if strip and span > seconds:  # sparser frames after the GIF's, for the strip
                more = np.linspace(seconds, span, strip_candidates + 1)[1:]
                times = np.concatenate([times, more])
            rec = _cached(cache, f"{name}-{policy}", times,
                          lambda e=env_id, t=times, p=source: record(e, t, policy=p))
            gif = folder / f"{name}-{policy}.gif"
            size, rate = write_capped(rec.subset(rec.times <= seconds + 1e-9), gif, fps,
                                      max_bytes)
            rows.append({"file": str(gif), "bytes": size, "fps": rate,
                         "seconds": float(min(seconds, rec.times[-1])),
                         "record_seconds": round(rec.wall_seconds, 1),
                         "render_seconds": round(rec.render_seconds, 1),
                         "frames_rendered": len(rec.frames)})
            log(f"{gif}: {size / 1e6:.2f} MB at {rate} fps; {len(rec.frames)} frames rendered "
                f"in {rec.render_seconds:.0f} s of {rec.wall_seconds:.0f} s")
            if strip:
                keep = pick_frames(rec.times, rec.activity, 6, keep_last=rec.ended is not None)
                png = strip_figure(rec.subset(keep), folder / f"{name}.png", columns=3)
                rows.append({"file": str(png), "bytes": png.stat().st_size,
                             "seconds": float(rec.times[-1])})
                log(f"{png}: {png.stat().st_size / 1e6:.2f} MB")
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    import argparse

    from nocgym.io import write_json_atomic

    parser = argparse.ArgumentParser(
        prog="python -m nocgym.video", description=docs_pictures.__doc__
    )
    parser.add_argument("folder", nargs="?", default="docs/img")
    parser.add_argument("env_ids", nargs="*", help="default: every env")
    parser.add_argument("--seconds", type=float, default=4.0)
    parser.add_argument("--timings", help="JSON file for the sizes and timings")
    parser.add_argument("--cache", help="folder that keeps the recordings for a redraw")
    args = parser.parse_args(argv)
    rows = docs_pictures(args.folder, args.env_ids or None, seconds=args.seconds,
                         cache=args.cache)
    if args.timings:
        write_json_atomic(args.timings, {"files": rows})
    total = sum(r["bytes"] for r in rows)
    print(f"{len(rows)} files, {total / 1e6:.1f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
