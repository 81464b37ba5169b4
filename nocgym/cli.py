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


def bench(args: argparse.Namespace) -> int:
    """Runs a benchmark suite into a records file, then writes a leaderboard from it.

    SUITE is a suite file or the name of a shipped suite (quick, leaderboard). A run that
    is stopped (Ctrl-C, SIGTERM: exit code 130, 143) continues where it stopped when the
    same command is given again. Policy files are loaded only from the paths the suite
    names; SB3 zips without their JSON sidecar are refused unless the suite sets
    trust_pickle or --trust-pickle is given (they are unpickled, which runs code: trust
    the file first).
    """
    from nocgym.bench import Interrupted, load_suite, run_suite
    from nocgym.bench.leaderboard import write_leaderboard

    records = None
    try:
        suite = load_suite(args.suite)
        if args.trust_pickle:
            suite = suite.trusting_pickles()
        records = Path(args.records or Path(args.out) / "records" / f"{suite.name}.jsonl")
        summary = run_suite(
            suite, records, backend=args.backend, workers=args.workers, address=args.address,
            progress=not args.quiet,
        )
        if not args.no_leaderboard:
            files = write_leaderboard(records.parent, args.out, curves=args.curves)
    except (ValueError, RuntimeError, OSError) as e:  # OSError: an output path it cannot write
        print(f"nocgym bench: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as e:  # SIGINT, or SIGTERM during the run (Interrupted)
        s = getattr(e, "summary", None)
        done = f"; {s.skipped + s.ran} of {s.total} episodes recorded in {records}" if s else ""
        again = "; the same command resumes" if records else ""
        name = str(e) if isinstance(e, Interrupted) else "SIGINT"
        print(f"nocgym bench: stopped by {name}{done}{again}", file=sys.stderr)
        return e.exit_code if isinstance(e, Interrupted) else 130
    print(
        f"{suite.name}: {summary.total} episodes, {summary.skipped} already recorded, "
        f"{summary.ran} run now ({summary.failed} unsuccessful, {summary.errors} raised); "
        f"records in {records}"
    )
    if not args.no_leaderboard:
        print(f"leaderboard: {next(f for f in files if f.name == 'README.md')}, "
              f"{next(f for f in files if f.name == 'index.html')}")
    return 0


def leaderboard(args: argparse.Namespace) -> int:
    """Writes README.md, index.html and figures/ of a leaderboard from records files.

    Every *.jsonl in RECORDS counts; the published leaderboard is `nocgym leaderboard`
    with the defaults, from the records committed in leaderboards/records.
    """
    from nocgym.bench.leaderboard import write_leaderboard

    try:
        files = write_leaderboard(args.records, args.out, curves=args.curves)
    except (ValueError, OSError) as e:
        print(f"nocgym leaderboard: {e}", file=sys.stderr)
        return 2
    for f in files:
        if f.suffix in (".md", ".html"):
            print(f)
    print(f"{sum(f.suffix == '.png' for f in files)} figures in {Path(args.out) / 'figures'}")
    return 0


def _overrides(pairs: Sequence[str]) -> dict:
    """``key=value`` pairs, the values read as TOML (``3``, ``3.5``, ``[64, 64]``, ``true``)."""
    import tomllib

    out = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise ValueError(f"--set takes key=value, got {pair!r}")
        try:
            out[key] = tomllib.loads(f"v = {value}")["v"]
        except tomllib.TOMLDecodeError:
            out[key] = value
    return out


def train(args: argparse.Namespace) -> int:
    """Trains SB3 baselines: every ALGO x ENV x --profiles x --seeds, each to its budget.

    ALGO is ppo, sac or ppo,sac; ENV an env id or a tag. Budgets are env steps (the
    hyperparameter file's timesteps, or --timesteps); --max-minutes caps one sitting.
    Runs checkpoint as they go: the same command again continues interrupted runs and
    skips finished ones, and a larger --timesteps continues finished ones. Files go to
    OUT/policies/ALGO/PROFILE/seedS/ENV.zip (with ENV.json and ENV.vecnormalize.pkl) and
    OUT/training/ALGO/PROFILE/seedS/ENV.json; --publish copies them into the same layout
    under leaderboards/ once every run is finished (at least 3 seeds).
    """
    from nocgym.bench.suite import expand_env_ids
    from nocgym.rl.sweep import run_sweep, sweep_runs

    try:
        ids = expand_env_ids(args.env_ids)
        overrides = _overrides(args.set)
        if args.max_minutes is not None:
            overrides["max_minutes"] = args.max_minutes
        if args.timesteps is not None:
            overrides["timesteps"] = args.timesteps
        runs = sweep_runs(args.algo.split(","), ids, args.profiles, args.seeds, overrides)
    except ValueError as e:
        print(f"nocgym train: {e}", file=sys.stderr)
        return 2

    def report(meta: dict) -> None:
        b, ev = meta["budget"], meta["final_eval"]
        what = "already finished" if meta.get("skipped") else f"stopped by {b['stopped_by']}"
        print(
            f"{meta['algo']} {meta['env_id']} {meta['profile']} seed {meta['seed']}: "
            f"{b['timesteps_done']} steps in {b['wall_seconds']} s ({what}); last "
            f"evaluation: return {ev['return_mean']}, success rate {ev['success_rate']}"
        )

    try:
        summary = run_sweep(
            runs, args.out, backend=args.backend, workers=args.workers, address=args.address,
            publish_to=args.leaderboards if args.publish else None, progress=not args.quiet,
            on_result=report,
        )
    except ValueError as e:
        print(f"nocgym train: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(
            f"nocgym train: interrupted; the checkpoints are in {Path(args.out) / 'runs'}, "
            f"give the same command to continue",
            file=sys.stderr,
        )
        return 130
    print(
        f"{summary.total} runs: {summary.skipped} already finished, {summary.trained} trained "
        f"now; files in {args.out}" + (f", published to {args.leaderboards}" if args.publish
                                       else "")
    )
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["margins"]:  # its own parser, options and --help included
        from nocgym.analysis.__main__ import main as margins_main

        return margins_main(argv[1:])
    if argv[:1] == ["run"]:
        from nocgym.controllers.mpc.run import main as run_main

        return run_main(argv[1:])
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
    sub.add_parser("run", help="NMPC episodes with metrics and plots (nocgym run --help)")
    from nocgym.video_cli import add_commands

    add_commands(sub)  # frames, video, view
    p = sub.add_parser(
        "bench", help="run a benchmark suite and write a leaderboard", description=bench.__doc__
    )
    p.add_argument("suite", nargs="?", default="quick", help="suite file or shipped suite name")
    p.add_argument("--out", default="out/bench", help="folder for records and the leaderboard")
    p.add_argument("--records", help="records file (default: OUT/records/SUITE.jsonl)")
    p.add_argument("--backend", choices=["local", "ray"], default="local")
    p.add_argument("--workers", type=int, help="worker processes (default: the CPU count)")
    p.add_argument("--address", help="Ray cluster address (default: start a local one)")
    p.add_argument("--curves", default="leaderboards/training", help="training curves folder")
    p.add_argument("--no-leaderboard", action="store_true", help="only run the episodes")
    p.add_argument(
        "--trust-pickle", action="store_true",
        help="load SB3 zips without sidecar by unpickling them (runs code: trusted files only)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=bench)
    p = sub.add_parser(
        "leaderboard", help="tables and figures from records", description=leaderboard.__doc__
    )
    p.add_argument("--records", default="leaderboards/records", help="folder of *.jsonl")
    p.add_argument("--out", default="leaderboards", help="folder for README.md, index.html")
    p.add_argument("--curves", default="leaderboards/training", help="training curves folder")
    p.set_defaults(func=leaderboard)
    p = sub.add_parser(
        "train",
        help="train a PPO or SAC baseline with Stable-Baselines3",
        description=train.__doc__,
    )
    p.add_argument("algo", help="ppo, sac or ppo,sac")
    p.add_argument("env_ids", nargs="+", help="env ids, or a tag such as 'leaderboard'")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="training seeds")
    p.add_argument(
        "--profiles", nargs="+", default=["nominal"], help="training profiles (ideal nominal)"
    )
    p.add_argument("--timesteps", type=int, help="env-step budget per run (default: file)")
    p.add_argument("--max-minutes", type=float, help="wall-clock cap of one sitting per run")
    p.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE",
        help="override a hyperparameter of nocgym/rl/hyperparams/ALGO.toml",
    )
    p.add_argument("--out", default="out/train", help="folder for runs, policies and curves")
    p.add_argument("--backend", choices=["local", "ray"], default="local")
    p.add_argument(
        "--workers", type=int,
        help="local: env worker processes per run; ray: CPUs of a local cluster (default: cores)",
    )
    p.add_argument("--address", help="Ray cluster address (default: start a local one)")
    p.add_argument(
        "--publish", action="store_true",
        help="copy the finished runs into LEADERBOARDS/policies and LEADERBOARDS/training",
    )
    p.add_argument("--leaderboards", default="leaderboards", help="folder --publish writes to")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=train)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
