"""The ``nocgym frames``, ``nocgym video`` and ``nocgym view`` commands (parsers and
handlers; the work is in ``nocgym.frames`` and ``nocgym.video``, imported when run)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

POLICY_HELP = (
    "reference (the env's classic controller), mpc (MPCPolicy; quadrupeds in pd_ff mode), "
    "zero, or the path of an SB3 policy file (.zip with its .json sidecar)"
)

FRAMES_DOC = """Renders a grid of frames of an episode, each labelled with its time, to a PNG.

Without --times the frames are chosen where things happen: after the start, the moment
of fastest motion in each stretch of the episode, the stretches cut by a blend of elapsed
time and of how far the bodies have moved (a fall ends the strip on that moment).
"""

VIDEO_DOC = """Renders SECONDS of an episode headless (MUJOCO_GL=egl) to a GIF, MP4 or WebM.

Every frame carries its simulated time and the policy's name; the video ends early when
the episode does (a fall, a crash, the end of the task), on the frame of that moment.
At the defaults (320x240, 20 fps, 4 s) a GIF is about 0.1-1 MB.
"""

VIEW_DOC = """Shows an episode in MuJoCo's interactive viewer, stepping the env in real time.

With a display ($DISPLAY or $WAYLAND_DISPLAY set) it opens mujoco.viewer's window and
runs the policy until the window is closed (or --seconds of simulated time), a new
episode starting whenever one ends, at --speed x real time where the policy keeps up (the
quadruped NMPC does not on a small machine). It starts in the env's own camera: Esc frees it to
look around with the mouse; double-click a body and Ctrl+right-drag to push it. Without a
display it writes a video instead (as `nocgym video`, to --out) and says where.
"""


def _size(text: str) -> tuple[int, int]:
    w, sep, h = text.lower().partition("x")
    try:
        if not sep:
            raise ValueError
        return int(w), int(h)
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must be WIDTHxHEIGHT, got {text!r}") from None


def _default_out(env_id: str, policy: str, suffix: str = ".gif") -> Path:
    from nocgym.video import policy_label

    label = policy_label(policy).replace("/", "-")
    return Path("out/video") / f"{env_id.split('/')[-1]}-{label}{suffix}"


def frames(args: argparse.Namespace) -> int:
    """Writes a frame strip of one env."""
    from nocgym.frames import frame_strip

    w, h = args.size
    try:
        path = frame_strip(
            args.env_id, args.out, args.times, count=args.count, columns=args.columns,
            seconds=args.seconds, seed=args.seed, width=w, height=h, policy=args.policy,
            profile=args.profile,
        )
    except ValueError as e:
        print(f"nocgym frames: {e}", file=sys.stderr)
        return 2
    print(path)
    return 0


def _progress(quiet: bool):
    if quiet:
        return None

    def show(i: int, n: int) -> None:
        print(f"\rframe {i}/{n}", end="" if i < n else "\n", file=sys.stderr, flush=True)

    return show


def _write(args: argparse.Namespace, out: Path, command: str) -> int:
    from nocgym.video import video

    w, h = args.size
    try:
        r = video(
            args.env_id, out, policy=args.policy, seconds=args.seconds, fps=args.fps,
            width=w, height=h, seed=args.seed, profile=args.profile,
            progress=_progress(args.quiet),
        )
    except (ValueError, RuntimeError) as e:
        print(f"\nnocgym {command}: {e}", file=sys.stderr)
        return 2
    ended = f", episode ended at {r.ended:g} s" if r.ended is not None else ""
    print(f"{r.path}: {r.frames} frames, {r.seconds:g} s simulated{ended}, "
          f"{r.bytes / 1e6:.2f} MB, {r.wall_seconds:.1f} s")
    return 0


def video(args: argparse.Namespace) -> int:
    return _write(args, Path(args.out or _default_out(args.env_id, args.policy)), "video")


def view(args: argparse.Namespace) -> int:
    from nocgym.video import display_available, policy_spec, view_interactive

    if not display_available():
        out = Path(args.out or _default_out(args.env_id, args.policy))
        print(f"nocgym view: no display ($DISPLAY, $WAYLAND_DISPLAY unset): writing a video "
              f"to {out} instead", file=sys.stderr)
        if args.seconds is None:
            args.seconds = 4.0
        return _write(args, out, "view")
    try:
        policy_spec(args.env_id, args.policy)  # refuse a bad id or policy before the window
        episodes = view_interactive(
            args.env_id, policy=args.policy, seconds=args.seconds, seed=args.seed,
            profile=args.profile, speed=args.speed,
        )
    except ValueError as e:
        print(f"nocgym view: {e}", file=sys.stderr)
        return 2
    print(f"{args.env_id}: {episodes} episode(s) shown")
    return 0


def _common(p: argparse.ArgumentParser, size: str) -> None:
    p.add_argument("env_id", help="e.g. nocgym/Hexrotor-Window-v0")
    p.add_argument("--policy", default="reference", help=POLICY_HELP)
    p.add_argument("--seed", type=int, default=0, help="episode seed")
    p.add_argument("--profile", default="nominal", help="hardware profile")
    p.add_argument("--size", type=_size, default=_size(size), help=f"WIDTHxHEIGHT ({size})")


def add_commands(sub) -> None:
    """Adds ``frames``, ``video`` and ``view`` to the subparsers ``sub``."""
    p = sub.add_parser("frames", help="a grid of frames of an episode, labelled, to a PNG",
                       description=FRAMES_DOC)
    _common(p, "320x240")
    p.add_argument("--out", required=True, help="PNG file to write")
    p.add_argument("--times", type=float, nargs="+",
                   help="simulated times of the frames [s] (default: where things happen)")
    p.add_argument("--count", type=int, default=6, help="frames to choose (without --times)")
    p.add_argument("--columns", type=int, default=3, help="frames per row")
    p.add_argument("--seconds", type=float,
                   help="choose among the first SECONDS (default: the whole episode)")
    p.set_defaults(func=frames)

    helps = {"video": "render a few seconds of an episode headless to a GIF, MP4 or WebM",
             "view": "MuJoCo's interactive viewer where a display exists, else a video"}
    for name, doc, seconds in (("video", VIDEO_DOC, 4.0), ("view", VIEW_DOC, None)):
        p = sub.add_parser(name, help=helps[name],
                           description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
        _common(p, "320x240")
        p.add_argument("--seconds", type=float, default=seconds,
                       help="simulated seconds" + (" (4)" if seconds else
                                                   " (viewer: until closed; video: 4)"))
        p.add_argument("--fps", type=int, default=20, help="frames per second of the video")
        p.add_argument("--out", help="F.gif, F.mp4 or F.webm (default: out/video/ID-POLICY.gif)"
                       + ("; written only without a display" if name == "view" else ""))
        p.add_argument("--quiet", action="store_true", help="no progress")
        if name == "view":
            p.add_argument("--speed", type=float, default=1.0, help="x real time (viewer)")
        p.set_defaults(func=video if name == "video" else view)
