"""Command line: print the margins of the Paper VI actuator presets and write the figures."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from nocgym.analysis.joint_loop import paper6_presets
from nocgym.analysis.margins import format_margin_table


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the process exit code."""
    parser = argparse.ArgumentParser(
        prog="nocgym margins",
        description=(
            "Stability analysis of the one-DoF joint loop of Paper VI: prints gain margin, "
            "phase/delay margin and sensitivity peak for the HyQ-like, StarlETH-like and "
            "ideal actuators, and optionally writes Figs. 4.8-4.10 as PNG files."
        ),
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        metavar="DIR",
        help="directory for the PNG figures (created if missing); "
        "without it only the table is printed",
    )
    parser.add_argument("--mass", type=float, default=0.7, help="moved mass in kg (default 0.7)")
    parser.add_argument(
        "--kp", type=float, default=400.0, help="position-loop stiffness in N/m (default 400)"
    )
    parser.add_argument(
        "--kd", type=float, default=20.0, help="position-loop damping in N s/m (default 20)"
    )
    args = parser.parse_args(argv)

    try:
        presets = paper6_presets(mass=args.mass, kp=args.kp, kd=args.kd)
    except ValueError as exc:
        parser.error(str(exc))
    print(f"Joint loop: m = {args.mass:g} kg, kp = {args.kp:g} N/m, kd = {args.kd:g} N s/m")
    print(format_margin_table(presets))
    if args.out is not None:
        from nocgym.analysis.figures import paper6_figures

        try:
            paths = paper6_figures(args.out, mass=args.mass, kp=args.kp, kd=args.kd)
        except ValueError as exc:
            parser.error(str(exc))
        for path in paths:
            print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
