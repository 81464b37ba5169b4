"""Runs every benchmark: ``python -m benchmarks [--quick]``."""

import argparse

from benchmarks import (
    ekf,
    ekf_accuracy,
    env_realtime,
    env_step,
    fuzz,
    gait_discovery,
    import_time,
    mpc_bad_observation,
    mpc_harsh,
    mpc_quadruped_tasks,
    mpc_tasks,
    nmpc_derivatives,
    nmpc_hexrotor,
    nmpc_peers,
    nmpc_quadruped,
    quadruped_gain_margin,
    quadruped_realtime,
    quadruped_reference,
    reference_controllers,
    rl_throughput,
    robustness,
    runner_overhead,
    runner_ray_scaling,
)


def main() -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer steps, for a smoke run")
    args = parser.parse_args()
    ok = [
        import_time.main(quick=args.quick),
        env_step.main(quick=args.quick),
        env_realtime.main(quick=args.quick),
        reference_controllers.main(quick=args.quick),
        nmpc_hexrotor.main(quick=args.quick),
        nmpc_peers.main(quick=args.quick),
        nmpc_derivatives.main(quick=args.quick),
        mpc_tasks.main(quick=args.quick),
        nmpc_quadruped.main(quick=args.quick),
        mpc_quadruped_tasks.main(quick=args.quick),
        gait_discovery.main(quick=args.quick),
        quadruped_realtime.main(quick=args.quick),
        quadruped_reference.main(quick=args.quick),
        quadruped_gain_margin.main(quick=args.quick),
        runner_overhead.main(quick=args.quick),
        runner_ray_scaling.main(quick=args.quick),
        ekf.main(quick=args.quick),
        ekf_accuracy.main(quick=args.quick),
        bool(rl_throughput.main(quick=args.quick)),
        fuzz.main(quick=args.quick),
        # Command-line benchmarks: 0 is success; a quick run keeps the published figures.
        mpc_harsh.main(
            ["--seeds", "2", "--out", "out/bench/mpc_harsh_quick.json"] if args.quick else []
        ) == 0,
        mpc_bad_observation.main(
            ["--seeds", "1", "--out", "out/bench/mpc_bad_observation_quick.json"]
            if args.quick
            else []
        ) == 0,
        mpc_bad_observation.main(["--worst"]) == 0,
        robustness.main(
            ["--seeds", "1", "--out", "out/bench/robustness_quick.json",
             "--figure", "out/bench/robustness_quick.png"]
            if args.quick
            else []
        ) == 0,
    ]
    return 0 if all(ok) else 1


if __name__ == "__main__":
    raise SystemExit(main())
