"""Paper VI on a whole robot: how far HyQ's joint PD gains can be raised.

Paper VI raised the hardware-tuned joint PD gains of HyQ by 3 and found the stance
stable in a bare simulator and unstable once the actuator model and delays were on.
Here the experiment is repeated in the env, in ``pd_ff`` mode with the low-level PD
gains (kp, kd) of every joint multiplied by a factor, in two postures:

- ``stand``: HyQ stands on the reference controller (the standing pose as targets,
  gravity compensation as feedforward);
- ``air``: the same robot without gravity, 2 m above the floor, every leg free, holding
  the standing pose with the PD alone (what a swing leg's joints see).

A run starts from the standing pose with each joint off by up to ``JOINT_OFFSET`` and
lasts ``DURATION``; ``Run.stable`` reads stability off its last third at the physics
rate. ``critical_factor`` scans factors upward until a run fails and bisects between
the last stable and the first unstable one. ``free_shank_margin`` is Paper VI's
one-joint analysis for comparison: the gain margin of the same PD on a knee that moves
only its shank, sampled as the env samples it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from nocgym.analysis.gain_experiment import loop_margins
from nocgym.analysis.sampled_loop import SampledJointLoop
from nocgym.assets import quadrupeds
from nocgym.controllers.standing import StandingController
from nocgym.envs.quadruped import HyQEnv, QuadrupedEnv

DURATION = 3.0  # s
JOINT_OFFSET = 0.002  # rad: a small disturbance, so stable loops stay clear of saturation
# Thresholds on the last third of a run: a stable robot never saturates, its torques
# change by less than this between physics steps, and its joints move less than this
# and no more than in the middle third times GROWTH (a loop near its limit may ring
# on the sensor noise, but it does not grow).
BOUNDED_VELOCITY = 0.5  # rad/s, RMS over joints and samples
SMOOTH_TORQUE = 20.0  # N m per physics step, largest change
GROWTH = 1.5
GRID_RATIO = 1.25
POSTURES = ("stand", "air")
AIR_HEIGHT = 2.0  # m, base height of the ``air`` posture


@dataclass(frozen=True)
class Run:
    """What one run with scaled gains did in its last third."""

    factor: float
    fell: bool
    velocity_rms: float  # rad/s, true joint velocities, last third
    velocity_rms_middle: float  # rad/s, the same in the middle third
    torque_jump: float  # N m, largest change of an applied torque between physics steps
    saturated_steps: int  # actuator-steps at the torque limit

    @property
    def stable(self) -> bool:
        return (
            not self.fell
            and self.saturated_steps == 0
            and self.torque_jump < SMOOTH_TORQUE
            and self.velocity_rms < BOUNDED_VELOCITY
            and self.velocity_rms <= GROWTH * self.velocity_rms_middle + 1e-4
        )


def stand(
    profile: str,
    factor: float,
    *,
    posture: str = "stand",
    seed: int = 0,
    duration: float = DURATION,
    robot: type[QuadrupedEnv] = HyQEnv,
) -> Run:
    """Holds the standing pose for ``duration`` with the joint PD gains times ``factor``.

    ``robot`` is HyQ unless another quadruped env class is given.
    """
    if not (math.isfinite(factor) and factor > 0):
        raise ValueError(f"the gain factor must be > 0, got {factor!r}")
    if posture not in POSTURES:
        raise ValueError(f"unknown posture {posture!r}; use one of {POSTURES}")
    env = robot(
        task="stand",
        profile=profile,
        action_mode="pd_ff",
        action_units="physical",
        pushes=False,
        plank=False,
        duration=duration,
        joint_kp=factor * robot.facts.kp,
        joint_kd=factor * robot.facts.kd,
    )
    obs, _ = env.reset(seed=seed, options={"joint_offset": JOINT_OFFSET})
    if posture == "air":
        env.model.opt.gravity[:] = 0.0
        env.data.qpos[2] = AIR_HEIGHT
        mujoco.mj_forward(env.model, env.data)
        hold = np.r_[env.facts.standing_pose, np.zeros(12)]

        def act(_obs: np.ndarray) -> np.ndarray:
            return hold
    else:
        act = StandingController.from_env(env).act
    n = round(duration / env.dt)
    keep = n // 3
    middle, velocity, torque, saturated = [], [], [], 0
    fell = False
    for k in range(n):
        obs, _, terminated, truncated, info = env.step(act(obs))
        if n - 2 * keep <= k < n - keep:
            middle.append(info["true_state"]["joint_velocity"])
        if k >= n - keep:
            velocity.append(info["true_state"]["joint_velocity"])
            torque.append(env.applied.copy())
            saturated += info["saturated_steps"]
        if terminated:
            fell = True
            break
        if truncated:
            break
    env.close()
    if fell or not velocity:
        return Run(factor, True, math.inf, math.inf, math.inf, saturated)
    tau = np.concatenate(torque)
    return Run(
        factor,
        False,
        float(np.sqrt(np.mean(np.square(velocity)))),
        float(np.sqrt(np.mean(np.square(middle)))),
        float(np.abs(np.diff(tau, axis=0)).max()),
        saturated,
    )


@dataclass(frozen=True)
class CriticalFactor:
    """The gain factor at which the stance first fails, and the runs that found it."""

    profile: str
    posture: str
    factor: float  # geometric mean of the bracket below
    last_stable: float
    first_unstable: float
    scan: tuple[Run, ...]  # the upward scan, in order


def critical_factor(
    profile: str,
    *,
    posture: str = "stand",
    start: float = 1.0,
    max_factor: float = 80.0,
    bisections: int = 5,
    seed: int = 0,
    robot: type[QuadrupedEnv] = HyQEnv,
) -> CriticalFactor:
    """Scans factors ``start * 1.25^k`` until a run fails, then bisects the bracket."""
    scan: list[Run] = []
    factor = start
    while factor <= max_factor:
        run = stand(profile, factor, posture=posture, seed=seed, robot=robot)
        scan.append(run)
        if not run.stable:
            break
        factor *= GRID_RATIO
    if not scan[0].stable:
        raise ValueError(f"{profile}, {posture}: already unstable at the first factor {start:g}")
    if scan[-1].stable:
        raise ValueError(f"{profile}, {posture}: still stable at factor {scan[-1].factor:g}")
    low, high = scan[-2].factor, scan[-1].factor
    for _ in range(bisections):
        mid = math.sqrt(low * high)
        if stand(profile, mid, posture=posture, seed=seed, robot=robot).stable:
            low = mid
        else:
            high = mid
    return CriticalFactor(profile, posture, math.sqrt(low * high), low, high, tuple(scan))


def shank_inertia() -> float:
    """HyQ's lower leg about its knee axis [kg m^2] (pinocchio's model of the URDF)."""
    model = quadrupeds.pinocchio_model("hyq")
    knee = model.getJointId("lf_kfe_joint")
    inertia = model.inertias[knee]  # the knee's axis is its joint frame's z
    c = inertia.lever
    return float(inertia.inertia[2, 2] + inertia.mass * (c[0] ** 2 + c[1] ** 2))


def free_shank_margin(profile: str) -> float:
    """Gain margin of the knee PD on a free shank under ``profile``'s hardware.

    The PD runs every physics step on the encoder (a backward difference for the
    velocity when the profile differences it) through the actuator's delay and loop;
    the worst drawn delay is taken.
    """
    env = HyQEnv(profile=profile)
    act = env.profile.actuator("lf_kfe_joint")
    if act.type not in ("ideal", "second_order"):
        raise ValueError(f"the one-joint analysis models second-order actuators, not {act.type}")
    velocity = env.profile.sensor("lf_kfe_joint_vel")
    loop = SampledJointLoop(
        mass=shank_inertia(),
        kp=env.kp,
        kd=env.kd,
        physics_dt=env.physics_dt,
        decimation=1,
        wn=act.wn if act.type == "second_order" else None,
        zeta=act.zeta,
        input_delay=act.delay.step_range(env.physics_dt, "actuator delay")[1],
        finite_difference=velocity.finite_difference is not None,
    )
    env.close()
    return loop_margins(loop).gain_margin
