"""The ``nocgym`` command."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path


def demo(args: argparse.Namespace) -> int:
    """Paper VI end to end: margins, the PD gains x3 experiment in the joint env, figures."""
    from nocgym.analysis import JointLoop, margins, paper6_figures
    from nocgym.analysis.gain_experiment import env_loop, loop_margins, plot_x3, run_experiment
    from nocgym.envs.joint import JointEnv
    from nocgym.io import write_json_atomic

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    print("nocgym/Joint-v0: 0.7 kg on a linear joint, PD kp=400 N/m, kd=20 N s/m at 1 kHz\n")
    print("Gain margin of the PD loop under each hardware profile:")
    print("  continuous: Paper VI's analysis; sampled: the loop exactly as the env closes it")
    print(f"  {'profile':<10} {'actuator':<34} {'continuous':>10} {'sampled':>8} {'phase m.':>9}")
    for profile in args.profiles:
        env = JointEnv(profile=profile)
        loop, act = env_loop(env), env.profile.actuator("force")
        continuous = margins(
            JointLoop(mass=loop.mass, wn=loop.wn, zeta=loop.zeta, delay=act.delay.min)
        )
        m = loop_margins(loop)
        desc = (
            "none"
            if act.type == "ideal"
            else (f"wn={act.wn:g} rad/s zeta={act.zeta:g} td={act.delay.min * 1e3:g} ms")
        )
        print(
            f"  {profile:<10} {desc:<34} {continuous.gain_margin:>10.3f} "
            f"{m.gain_margin:>8.3f} {m.phase_margin_deg:>5.1f} deg"
        )
        env.close()

    print("\nSimulating the scaled PD in the env (error decays = stable):")
    results = run_experiment(tuple(args.profiles), progress=not args.quiet)
    print(
        f"  {'profile':<10} {'predicted':>9} {'simulated':>9} {'0.9x':>9} {'1.1x':>9} "
        f"{'gains x3':>9}"
    )
    word = {True: "settles", False: "unstable"}
    for r in results:
        print(
            f"  {r.profile:<10} {r.predicted_margin:>9.3f} {r.simulated_margin:>9.3f} "
            f"{word[r.below_settles]:>9} {word[r.above_settles]:>9} {word[r.x3_settles]:>9}"
        )
    print("  (ideal: no actuator model, so only the 1 kHz sampling limits the gains)")
    figures = [*paper6_figures(out), Path(plot_x3(str(out / "pd_gains_x3.png")))]
    write_json_atomic(out / "paper6.json", {"profiles": [asdict(r) for r in results]})
    print("\nFigures: " + ", ".join(str(p) for p in figures))
    print(f"Results: {out / 'paper6.json'}  ({time.perf_counter() - started:.1f} s)")
    agree = all(r.agrees for r in results)
    print(
        "Analysis and simulation agree on every profile."
        if agree
        else "!! Analysis and simulation disagree; see the table above."
    )
    return 0 if agree else 1


def frames(args: argparse.Namespace) -> int:
    """Writes a frame strip of one env."""
    import nocgym
    from nocgym.frames import frame_strip

    if args.env_id not in nocgym.ENVS:
        print(f"unknown env {args.env_id!r}; known: {sorted(nocgym.ENVS)}", file=sys.stderr)
        return 2
    print(frame_strip(args.env_id, args.out, args.times, seed=args.seed, policy=args.policy))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["margins"]:  # its own parser, options and --help included
        from nocgym.analysis.__main__ import main as margins_main

        return margins_main(argv[1:])
    parser = argparse.ArgumentParser(
        prog="nocgym",
        description="Robots with realistic actuators, delays and sensors, where MPC meets RL.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser(
        "demo",
        help="Paper VI: gain margins and the PD gains x3 experiment",
        description=demo.__doc__,
    )
    p.add_argument("--out", default="out/paper6", help="folder for figures and results")
    p.add_argument(
        "--profiles",
        nargs="+",
        default=["ideal", "nominal", "starleth"],
        help="joint profiles to analyse and simulate",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=demo)
    sub.add_parser("margins", help="margin table and Figs. 4.8-4.10 (nocgym margins --help)")
    p = sub.add_parser("frames", help="render a strip of frames of an env to a PNG")
    p.add_argument("env_id", help="e.g. nocgym/Joint-v0")
    p.add_argument("--out", required=True, help="PNG file to write")
    p.add_argument(
        "--times",
        type=float,
        nargs="+",
        default=[0.0, 0.5, 1.0, 2.0],
        help="simulated times of the frames [s]",
    )
    p.add_argument("--policy", choices=["reference", "zero"], default="reference")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=frames)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
