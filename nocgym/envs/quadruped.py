"""The quadrupeds HyQ and ANYmal of thesis Papers II-IV: stand, trot, squat-jump, walk to a goal.

Both robots are the example-robot-data URDFs turned into MJCF by
``nocgym.assets.quadrupeds`` (kinematic tree and inertias from pinocchio's model of the
URDF, so a controller's pinocchio model matches the simulated robot). Each has twelve
torque-controlled joints (HAA, HFE, KFE per leg, legs in the order LF, LH, RF, RH), a
low-level joint PD at the physics rate, an actuator model from the profile (HyQ: the
hydraulic torque loop of Paper VI; ANYmal: series-elastic actuators) and the sensing of
the real robots: encoders, joint torque, an IMU, a base state estimate and contact
flags. The task envs share all of it and differ in task blocks, rewards and episode end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, ClassVar

import mujoco
import numpy as np
import pinocchio as pin

from nocgym.assets import quadrupeds as assets
from nocgym.envs.registration import Registration
from nocgym.geometry import quat_tilt, quat_yaw
from nocgym.geometry import wrap_angle as _wrap
from nocgym.sim import Actuation, HardwareProfile, ObsLayout, RobotEnv, load_presets
from nocgym.specs import QuadrupedNominalModel

TASKS = ("stand", "trot", "squat_jump", "walk_to")
LEGS = assets.LEGS
DOFS = ("HAA", "HFE", "KFE")


@dataclass(frozen=True)
class RobotFacts:
    """Spec-sheet numbers of one quadruped (reference/robot-facts.md section 3)."""

    robot: str  # presets file and model name
    title: str
    standing_pose: tuple[float, ...]  # rad, 12 joints
    torque_limit: float  # N m, command limit (the torque action bounds)
    velocity_limit: float  # rad/s, URDF
    kp: float  # N m/rad, low-level joint PD
    kd: float  # N m s/rad
    physics_hz: int
    control_hz: int
    push_force: tuple[float, float]  # N, Stand pushes on the trunk
    plank_height: float  # m, how far the Stand plank lifts one foot
    trot_command: tuple[float, float, float]  # largest vx, vy [m/s], yaw rate [rad/s]
    trot_frequency: float  # Hz, of the gait clock in the Trot observation
    jump_velocity: float  # m/s, commanded take-off velocity of SquatJump


HYQ = RobotFacts(
    robot="hyq",
    title="HyQ",
    standing_pose=assets.ROBOTS["hyq"].standing_pose,
    torque_limit=150.0,
    velocity_limit=12.0,
    kp=300.0,
    kd=6.0,
    physics_hz=1000,  # HyQ's low-level torque and joint PD loop
    control_hz=250,  # its tracking controller (thesis Papers II, IV)
    push_force=(100.0, 250.0),
    plank_height=0.05,
    trot_command=(0.3, 0.15, 0.3),
    trot_frequency=1.4,
    jump_velocity=1.0,
)
ANYMAL = RobotFacts(
    robot="anymal",
    title="ANYmal C",
    standing_pose=assets.ROBOTS["anymal"].standing_pose,
    torque_limit=40.0,  # thesis: admissible torque; the drives saturate at 80 N m
    velocity_limit=7.5,
    kp=80.0,
    # Low damping: with harsh's slow drive loop and 5 ms delay, kd 2 makes a leg in the
    # air oscillate; kd 1 holds it in every profile.
    kd=1.0,
    # The robot's low-level loop runs at 2.5 kHz; 2 kHz is the nearest physics rate with
    # a whole number of steps per 400 Hz control period and per millisecond of delay.
    physics_hz=2000,
    control_hz=400,  # its tracking controller (thesis Paper IV)
    push_force=(50.0, 120.0),
    plank_height=0.04,
    trot_command=(0.4, 0.2, 0.5),
    trot_frequency=2.0,
    jump_velocity=1.0,  # Paper IV: 1 m/s every 2 s from t = 1 s
)
FACTS = {"hyq": HYQ, "anymal": ANYMAL}

FALL_TILT = math.radians(50.0)  # beyond this roll/pitch the robot has fallen
FALL_HEIGHT = 0.5  # of the standing height: a base below it sits on its folded legs
CONTACT_THRESHOLD = 0.1  # of the robot's weight per foot: a foot is in contact above it
DURATION = {"stand": 10.0, "trot": 20.0, "squat_jump": 10.0, "walk_to": 10.0}  # s
QUIET_END = 2.0  # s without pushes at the end of Stand
JUMP_START, JUMP_PERIOD = 1.0, 2.0  # s: take-offs at 1, 3, 5, ... s (Paper IV)
JUMP_WINDOW = 0.15  # s, half-width of the take-off window the jump reward looks at
GOAL_AHEAD = 2.0  # m, WalkTo goal in front of the start (Paper II)
TROT_SHARE = 0.3  # Trot success: share of steps on exactly one diagonal pair of feet
INITIAL_OFFSET = 0.01  # rad, largest initial offset of each joint from the standing pose


class QuadrupedEnv(RobotEnv):
    """Stand, trot, squat-jump or walk to a goal with HyQ or ANYmal (thesis Papers II-IV).

    ## Description
    A 12-joint quadruped on flat ground (sliding friction 1.0). ``task`` selects:

    | task | what the robot must do | duration | success at the end |
    |---|---|---|---|
    | ``stand`` | keep the standing pose under pushes and a plank under one foot | 10 s | A |
    | ``trot`` | trot, follow the joystick command in the observation | 20 s | B |
    | ``squat_jump`` | jump with the commanded take-off velocity at 1, 3, 5... s | 10 s | C |
    | ``walk_to`` | reach the base pose 2 m ahead of the start (HyQ, Paper II) | 10 s | D |

    A: no fall, within 0.1 m of the start and tilt < 0.1 rad; B: no fall, on exactly
    one diagonal pair of feet in at least 30 % of the steps, velocity tracking RMSE <=
    ``tracking_tolerance`` (0.1 m/s) and yaw-rate RMSE <= twice it in rad/s; C: no
    fall, and every jump leaves the ground with all four feet, takes off at least at
    half the commanded velocity and rises at least half the ballistic apex of the
    command, ``v^2 / 2g`` (Paper IV: 1 m/s gave ANYmal about 3 cm); D: no fall, within
    0.1 m and 0.1 rad.

    Stand: pushes come from the profile (``nominal`` HyQ 100-250 N, ANYmal 50-120 N
    for 0.1 s every 3-6 s from 2 s, none in the last 2 s); with ``plank=True`` a
    plank (0.3 x 0.2 m) rises by ``plank_height`` (HyQ 5 cm, ANYmal 4 cm) in 0.2 s
    under a random foot at a random time in 2-6 s and stays there (the Paper IV
    experiment). Trot: the command holds 0 for 2 s, then changes every 2-4 s to a random
    (vx, vy, yaw rate) within ``trot_command`` or back to 0; ``gait_clock`` is a trot
    clock at ``trot_frequency`` (the diagonal pair LF-RH should be in stance while its
    sine is positive).

    ## Action space
    By default (``action_units="normalized"``) each element is in [-1, 1], linear on each
    side of the standing pose and its gravity-compensating torques (``a = 0``) up to the
    bounds below (``a = -1``, ``a = +1``); ``action_units="physical"`` takes the units and
    bounds below directly.

    | mode | shape | meaning | unit | bounds |
    |---|---|---|---|---|
    | ``position`` (default) | (12,) | joint targets of the low-level PD | rad | joint ranges |
    | ``pd_ff`` | (24,) | joint targets, then feedforward torques | rad, N m | ranges, +-limit |
    | ``torque`` | (12,) | joint torque commands | N m | +-``torque_limit`` |

    The PD runs at the physics rate on the encoder readings:
    ``tau = kp (q* - q) - kd dq + tau_ff`` (HyQ kp 300, kd 6; ANYmal kp 80, kd 1), before
    the actuator model. Torque limits: HyQ 150 N m; ANYmal 40 N m commands (the
    admissible torque of Paper IV), the drives saturate at 80 N m and follow a
    torque-speed line (profile).

    ## Observation space
    Every block is a measurement or the robot's own estimate, never the true state:

    | block | size | unit | frame | description |
    |---|---|---|---|---|
    | ``joint_position`` | 12 | rad | joint | encoders (quantized) |
    | ``joint_velocity`` | 12 | rad/s | joint | finite differences of the encoders |
    | ``joint_torque`` | 12 | N m | joint | HyQ load cells, ANYmal spring deflection |
    | ``imu_gyro`` | 3 | rad/s | base | IMU angular rate |
    | ``imu_accel`` | 3 | m/s^2 | base | IMU specific force (+9.81 along z at rest) |
    | ``base_position`` | 3 | m | world | estimate; the world frame is the start frame |
    | ``base_quat`` | 4 | - | base to world | estimate (w, x, y, z), w >= 0 |
    | ``base_linear_velocity`` | 3 | m/s | base | estimate |
    | ``base_angular_velocity`` | 3 | rad/s | base | estimate |
    | ``contact`` | 4 | 0/1 | - | foot contact flags: force above 10 % of the weight per foot |
    | task blocks | | | | see below |

    Task blocks: Trot ``command`` (vx, vy [m/s] in the heading frame, yaw rate [rad/s])
    and ``gait_clock`` (sin, cos); SquatJump ``jump_command`` (take-off velocity [m/s],
    time to the next take-off [s]); WalkTo ``goal`` (x, y [m], yaw [rad], world frame).

    The base state estimate has the error characteristics of an IMU + leg-kinematics
    estimator (Bloesch et al. 2012, which both robots run): white noise, a slowly
    drifting position and attitude (bias random walks) and a delay, all set per profile
    on the sensors ``base_pos``, ``base_quat``, ``base_linvel`` and ``base_angvel``.

    ## Rewards
    The reward is the sum of the ``reward_*`` terms in ``info``, each a rate per second
    of simulated time (times ``dt``), from the true state:

    - ``reward_alive = alive_weight`` while not fallen;
    - ``reward_orientation = -orientation_weight * tilt^2`` (roll/pitch from level, rad);
    - ``reward_height = -height_weight * (z - z_stand)^2`` (not during a jump's flight);
    - ``reward_effort = -effort_weight * mean((tau / torque_limit)^2)``;
    - Stand: ``reward_position = -position_weight * |p_xy - p0_xy|^2`` and
      ``reward_pose = -pose_weight * mean((q - q_stand)^2)``;
    - Trot: ``reward_tracking = tracking_weight * (exp(-|v_xy - c_xy|^2 / 0.1) +
      exp(-(w_z - c_yaw)^2 / 0.1)) / 2`` and ``reward_gait = gait_weight`` times the share
      of feet whose contact matches the clock;
    - SquatJump: ``reward_jump = -jump_weight * k(t) * (v_z - v_cmd)^2`` with
      ``k(t) = exp(-((t - t_jump) / 0.15 s)^2)`` and ``reward_pose`` between jumps;
    - WalkTo: ``reward_goal = -goal_weight * |p_xy - g_xy|`` and
      ``reward_yaw = -yaw_weight * wrap(yaw - g_yaw)^2``.

    ## Metrics (``info``)
    Every step: ``orientation_error`` (tilt [rad]), ``position_error`` [m] from the
    start (Stand, SquatJump) or the goal (WalkTo), ``tracking_error`` [m/s] (Trot). On
    the last step: ``is_success``, ``failure`` (``""``, ``"fell"``, ``"far_from_goal"``,
    ``"tracking"``, ``"no_trot"``, ``"no_jump"``, ``"diverged"``), and ``outcome``:
    those two plus
    ``falls``, ``fall_cause`` (``"trunk_contact"``, ``"tilt"``, ``"collapsed"``),
    ``max_orientation_error`` [rad], ``rms_position_error`` [m],
    ``final_position_error`` [m], ``tracking_rmse`` [m/s], ``yaw_rate_rmse`` [rad/s]
    and ``trot_share`` (Trot), ``apex_heights`` [m above the standing height] and
    ``takeoff_velocities`` [m/s] and ``flight_times`` [s] per jump (SquatJump),
    ``torque_peak`` [N m] (largest
    applied |torque| of any joint), ``torque_peaks`` per joint, ``energy`` [J]
    (``int sum |tau dq| dt``) and ``episode_time`` [s].

    ## Starting state
    Standing pose with each joint offset by up to 0.01 rad (``reset`` option
    ``joint_offset``), feet on the ground, at rest; the actuators already deliver the
    gravity-compensating torques. Option ``goal``: a WalkTo goal (x, y, yaw).

    ## Episode end
    Terminates on a fall (trunk contact with the ground or the plank, tilt > 50 deg, or
    the base below half the standing height) or when the simulation diverges;
    truncates at the task's duration.

    ## Timing
    HyQ: physics, actuator models and the joint PD at 1 kHz, policy at 250 Hz (its
    tracking controller). ANYmal: physics and PD at 2 kHz (the robot's 2.5 kHz loop
    rounded to a rate that divides the 400 Hz control period and 1 ms delays), policy
    at 400 Hz. ``physics_hz``/``control_hz`` change them.

    ## Profiles
    ``ideal`` (torque = command up to the URDF limit, exact sensors and estimate, no
    pushes), ``nominal`` and ``harsh``; see ``nocgym/envs/profiles/hyq.toml`` and
    ``anymal.toml`` for the parameters and their sources.

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | ``task`` | ``"stand"`` | ``stand``, ``trot``, ``squat_jump`` or ``walk_to`` |
    | ``profile`` | ``"nominal"`` | hardware preset name, table or ``HardwareProfile`` |
    | ``action_mode`` | ``"position"`` | ``position``, ``pd_ff`` or ``torque`` |
    | ``action_units`` | ``"normalized"`` | or ``"physical"`` (see the action space) |
    | ``duration`` | per task | episode length [s] |
    | ``pushes`` | ``True`` | keep the profile's pushes (Stand) |
    | ``plank`` | ``True`` for Stand | raise the plank under one foot |
    | ``plank_height`` | per robot | plank lift [m] |
    | ``joint_kp``, ``joint_kd`` | per robot | low-level PD gains |
    | ``physics_hz``, ``control_hz`` | per robot | rates [Hz] |
    | ``jump_velocity`` | 1.0 | SquatJump take-off command [m/s] |
    | ``trot_command`` | per robot | largest joystick vx, vy [m/s], yaw rate [rad/s] |
    | ``tracking_tolerance`` | 0.1 | Trot success velocity RMSE [m/s] (yaw rate: twice it, rad/s) |
    | ``*_weight`` | see the rewards | reward weights |
    | ``render_mode``, ``width``, ``height``, ``camera`` | | ``"rgb_array"`` frames of ``track`` |

    ## Version history
    - v0: initial release.
    """

    facts: ClassVar[RobotFacts]

    def __init__(
        self,
        task: str = "stand",
        profile: str | dict[str, Any] | HardwareProfile = "nominal",
        action_mode: str = "position",
        action_units: str = "normalized",
        duration: float | None = None,
        pushes: bool = True,
        plank: bool | None = None,
        plank_height: float | None = None,
        joint_kp: float | None = None,
        joint_kd: float | None = None,
        physics_hz: int | None = None,
        control_hz: int | None = None,
        jump_velocity: float | None = None,
        trot_command: tuple[float, float, float] | None = None,
        tracking_tolerance: float = 0.1,
        alive_weight: float = 1.0,
        orientation_weight: float = 5.0,
        height_weight: float = 10.0,
        effort_weight: float = 0.1,
        position_weight: float = 2.0,
        pose_weight: float = 0.5,
        tracking_weight: float = 2.0,
        gait_weight: float = 0.5,
        jump_weight: float = 2.0,
        goal_weight: float = 1.0,
        yaw_weight: float = 0.5,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera: str = "track",
    ) -> None:
        f = self.facts
        if task not in TASKS:
            raise ValueError(f"unknown task {task!r}; use one of {TASKS}")
        duration = DURATION[task] if duration is None else float(duration)
        if not (math.isfinite(duration) and duration > 0):
            raise ValueError(f"duration must be > 0 s, got {duration!r}")
        physics_hz = f.physics_hz if physics_hz is None else int(physics_hz)
        control_hz = f.control_hz if control_hz is None else int(control_hz)
        if not (physics_hz > 0 and control_hz > 0 and physics_hz % control_hz == 0):
            raise ValueError(
                f"physics_hz ({physics_hz}) must be a positive multiple of control_hz "
                f"({control_hz})"
            )
        kp = f.kp if joint_kp is None else float(joint_kp)
        kd = f.kd if joint_kd is None else float(joint_kd)
        if not (math.isfinite(kp) and math.isfinite(kd) and kp >= 0 and kd >= 0):
            raise ValueError(f"joint_kp and joint_kd must be finite and >= 0, got {kp}, {kd}")
        self.task = task
        self.duration = duration
        self.plank = (task == "stand") if plank is None else bool(plank)
        self.plank_height = f.plank_height if plank_height is None else float(plank_height)
        if not 0 < self.plank_height <= 0.1:
            raise ValueError(f"plank_height must be in (0, 0.1] m, got {self.plank_height!r}")
        self.jump_velocity = f.jump_velocity if jump_velocity is None else float(jump_velocity)
        if not 0 < self.jump_velocity <= 3:
            raise ValueError(f"jump_velocity must be in (0, 3] m/s, got {self.jump_velocity!r}")
        self.trot_command = tuple(
            float(v) for v in (f.trot_command if trot_command is None else trot_command)
        )
        if len(self.trot_command) != 3 or not all(0 <= v < 5 for v in self.trot_command):
            raise ValueError(f"trot_command must be 3 values in [0, 5), got {trot_command!r}")
        self.tracking_tolerance = float(tracking_tolerance)
        self.weights = {
            "alive": alive_weight,
            "orientation": orientation_weight,
            "height": height_weight,
            "effort": effort_weight,
            "position": position_weight,
            "pose": pose_weight,
            "tracking": tracking_weight,
            "gait": gait_weight,
            "jump": jump_weight,
            "goal": goal_weight,
            "yaw": yaw_weight,
        }
        for name, w in self.weights.items():
            if not (math.isfinite(w) and w >= 0):
                raise ValueError(f"{name}_weight must be finite and >= 0, got {w!r}")
        self.episode_seconds = max(0.0, duration - QUIET_END)
        hardware = load_presets(f.robot).resolve(profile)
        if not pushes or task != "stand":
            hardware = replace(hardware, pushes=())
        self.obs_layout = self._layout()
        self.xml = assets.load_mjcf(f.robot)
        self.joint_names = assets.ROBOTS[f.robot].joint_names
        pin_model = assets.pinocchio_model(f.robot)
        lower, upper = pin_model.lowerPositionLimit[7:], pin_model.upperPositionLimit[7:]
        self._lower, self._upper = tuple(lower.tolist()), tuple(upper.tolist())
        tau = np.full(12, f.torque_limit)
        if action_mode == "torque":
            low, high = -tau, tau
        elif action_mode == "position":
            low, high = lower, upper
        else:
            low, high = np.r_[lower, -tau], np.r_[upper, tau]
        actuation = [
            Actuation(
                name,
                joint=name,
                kp=kp,
                kd=kd,
                position_sensor=f"{name}_pos",
                velocity_sensor=f"{name}_vel",
            )
            for name in self.joint_names
        ]
        self.kp, self.kd = kp, kd
        super().__init__(
            self.xml,
            physics_dt=1.0 / physics_hz,
            control_dt=1.0 / control_hz,
            actuation=actuation,
            action_mode=action_mode,
            action_units=action_units,
            action_low=low,
            action_high=high,
            profile=hardware,
            render_mode=render_mode,
            width=width,
            height=height,
            camera=camera,
        )
        L = self.obs_layout
        self._obs = np.zeros(L.size)
        self.observe_channels(
            self._obs,
            {
                "joint_position": [f"{n}_pos" for n in self.joint_names],
                "joint_velocity": [f"{n}_vel" for n in self.joint_names],
                "joint_torque": [f"{n}_torque" for n in self.joint_names],
                "imu_gyro": [f"imu_gyro[{i}]" for i in range(3)],
                "imu_accel": [f"imu_accel[{i}]" for i in range(3)],
                "base_position": [f"base_pos[{i}]" for i in range(3)],
                "base_linear_velocity": [f"base_linvel[{i}]" for i in range(3)],
                "base_angular_velocity": [f"base_angvel[{i}]" for i in range(3)],
            },
        )
        self._quat_channels = [self.channel(f"base_quat[{i}]") for i in range(4)]
        self._touch_channels = [self.channel(f"{leg.lower()}_touch") for leg in LEGS]
        self._quat_slot = L["base_quat"].slice
        self._contact_slot = L["contact"].slice
        self._task_slot = slice(L["contact"].start + 4, L.size)
        m, d = self.model, self.data
        self._trunk = m.body("trunk").id
        self._trunk_touch = int(m.sensor_adr[m.sensor("trunk_touch").id])
        self._foot_touch = [int(m.sensor_adr[m.sensor(f"{g.lower()}_touch").id]) for g in LEGS]
        self._foot_geoms = [m.geom(f"{g.lower()}_foot").id for g in LEGS]
        self._plank_mocap = int(m.body_mocapid[m.body("plank").id])
        self._goal_mocap = int(m.body_mocapid[m.body("goal").id])
        self._push_mocap = int(m.body_mocapid[m.body("push").id])
        self._plank_half = m.geom_size[m.geom("plank").id].copy()
        self._qpos, self._qvel = d.qpos, d.qvel
        self._xquat = d.xquat[self._trunk]
        self._mocap_pos, self._mocap_quat = d.mocap_pos, d.mocap_quat
        self._sensordata = d.sensordata
        self._foot_radius = assets.foot_radius(f.robot)
        self.total_mass = float(sum(m.body_mass))
        self._contact_force = CONTACT_THRESHOLD * self.total_mass * assets.GRAVITY / 4
        self.standing_height = self._standing_height(np.array(f.standing_pose))
        self._gravity_torque = self._standing_torques()
        # The operating point a zero normalized action commands: the standing pose held
        # by its gravity-compensating torques.
        pose = np.array(f.standing_pose)
        self._set_action_scaling(
            action_units,
            {
                "position": pose,
                "pd_ff": np.r_[pose, self._gravity_torque],
                "torque": self._gravity_torque,
            }[action_mode],
        )
        self._pose_array = np.array(f.standing_pose)
        self._joint_q = d.qpos[7:]
        self._effort_scale = 1.0 / (12 * f.torque_limit**2)
        self._task_values: list[float] = []
        self._last: dict[str, float] = {}

    # -- layout and model --------------------------------------------------------------
    def _layout(self) -> ObsLayout:
        blocks = [
            ("joint_position", 12, "rad", "joint", "encoders"),
            ("joint_velocity", 12, "rad/s", "joint", "finite-differenced encoders"),
            ("joint_torque", 12, "N m", "joint", "joint torque sensing"),
            ("imu_gyro", 3, "rad/s", "base", "IMU angular rate"),
            ("imu_accel", 3, "m/s^2", "base", "IMU specific force"),
            ("base_position", 3, "m", "world", "base state estimate: position"),
            ("base_quat", 4, "-", "base to world", "estimate: attitude (w, x, y, z)"),
            ("base_linear_velocity", 3, "m/s", "base", "estimate: linear velocity"),
            ("base_angular_velocity", 3, "rad/s", "base", "estimate: angular velocity"),
            ("contact", 4, "0/1", "-", "foot contact flags LF, LH, RF, RH"),
        ]
        if self.task == "trot":
            blocks += [
                ("command", 3, "m/s, m/s, rad/s", "heading", "joystick vx, vy, yaw rate"),
                ("gait_clock", 2, "-", "-", "sin, cos of the trot phase"),
            ]
        elif self.task == "squat_jump":
            blocks.append(
                ("jump_command", 2, "m/s, s", "world", "take-off velocity, time to take-off")
            )
        elif self.task == "walk_to":
            blocks.append(("goal", 3, "m, m, rad", "world", "goal x, y, yaw"))
        return ObsLayout(blocks)

    def _standing_height(self, pose: np.ndarray) -> float:
        """Base height at which the lowest foot of ``pose`` touches flat ground."""
        m = self.model
        d = mujoco.MjData(m)
        d.qpos[3:7] = (1.0, 0.0, 0.0, 0.0)
        d.qpos[7:] = pose
        mujoco.mj_kinematics(m, d)
        return float(-d.geom_xpos[self._foot_geoms, 2].min() + self._foot_radius)

    def _standing_torques(self) -> np.ndarray:
        """Joint torques that hold the standing pose on four feet (pinocchio, nominal)."""
        model = assets.pinocchio_model(self.facts.robot)
        q = np.r_[0.0, 0.0, self.standing_height, 0.0, 0.0, 0.0, 1.0, self.facts.standing_pose]
        return assets.gravity_compensation(model, model.createData(), q, self.foot_frames)

    @property
    def foot_frames(self) -> tuple[str, ...]:
        return assets.ROBOTS[self.facts.robot].foot_links

    def _initial_actuation(self) -> tuple[np.ndarray, np.ndarray]:
        command, _ = super()._initial_actuation()
        if self.action_mode != "position":  # the feedforward held the robot up
            command[:, 2] = self._gravity_torque
        return command, self._gravity_torque.copy()

    # -- task ---------------------------------------------------------------------------
    def _reset_task(self, rng: np.random.Generator, options: dict[str, Any]) -> None:
        q = self._qpos
        offset = float(options.get("joint_offset", INITIAL_OFFSET))
        if not 0 <= offset <= 0.5:
            raise ValueError(f"joint_offset must be in [0, 0.5] rad, got {offset!r}")
        pose = np.array(self.facts.standing_pose) + rng.uniform(-offset, offset, 12)
        pose = np.clip(pose, self._lower, self._upper)
        q[0:3] = (0.0, 0.0, self._standing_height(pose))
        q[3:7] = (1.0, 0.0, 0.0, 0.0)
        q[7:] = pose
        self._mocap_pos[self._plank_mocap] = (0.0, 0.0, -1.0)
        self._mocap_pos[self._push_mocap] = (0.0, 0.0, -1.0)
        self._plank_event: tuple[float, int, tuple[float, float]] | None = None
        if self.plank:
            start = float(rng.uniform(2.0, min(6.0, max(2.0, self.duration - 1.0))))
            foot = int(rng.integers(4))
            self._plank_event = (start, foot, (0.0, 0.0))
        self._plank_lift = -1.0  # current plank top height [m]; < 0: hidden
        self._goal = (GOAL_AHEAD, 0.0, 0.0)
        if "goal" in options:
            self._goal = tuple(float(v) for v in options["goal"])
        if self.task == "walk_to":
            self._mocap_pos[self._goal_mocap] = (self._goal[0], self._goal[1], 0.002)
            half = 0.5 * self._goal[2]
            self._mocap_quat[self._goal_mocap] = (math.cos(half), 0.0, 0.0, math.sin(half))
        else:
            self._mocap_pos[self._goal_mocap] = (0.0, 0.0, -1.0)
        self._schedule = _command_schedule(rng, self.duration, self.trot_command)
        self._segment = 0
        self._command = (0.0, 0.0, 0.0)
        self._jumps: list[dict[str, float]] = []
        self._metrics = {
            "sq_position": 0.0,
            "sq_tracking": 0.0,
            "sq_yaw_rate": 0.0,
            "trot_steps": 0,
            "max_tilt": 0.0,
            "steps": 0,
        }
        self._fall_cause = ""
        self._update_task_inputs(0.0)

    def _update_task_inputs(self, t: float) -> None:
        """Task inputs as they stand at time ``t`` (the time of the next observation)."""
        if self.task == "trot":
            starts, commands = self._schedule
            while self._segment + 1 < len(starts) and starts[self._segment + 1] <= t:
                self._segment += 1
            self._command = commands[self._segment]
            phase = 2 * math.pi * self.facts.trot_frequency * t
            self._task_values = [*self._command, math.sin(phase), math.cos(phase)]
        elif self.task == "squat_jump":
            k = max(0, math.ceil((t - JUMP_START) / JUMP_PERIOD - 1e-9))
            self._task_values = [self.jump_velocity, JUMP_START + k * JUMP_PERIOD - t]
        elif self.task == "walk_to":
            self._task_values = list(self._goal)

    def _before_physics(self) -> None:
        t_next = (self._steps + self.decimation) * self.physics_dt
        self._update_task_inputs(t_next)
        if self._plank_event is not None:
            self._move_plank(self._steps * self.physics_dt)

    def _move_plank(self, t: float) -> None:
        start, foot, _ = self._plank_event
        if t < start:
            return
        if self._plank_lift < 0:  # place it under the foot, just below the floor
            x, y = self.data.geom_xpos[self._foot_geoms[foot], :2].tolist()
            self._plank_event = (start, foot, (x, y))
        _, _, (x, y) = self._plank_event
        # Rises through the floor in 0.2 s, lifting the foot on it.
        lift = self.plank_height * min(1.0, (t + self.dt - start) / 0.2)
        self._plank_lift = lift
        self._mocap_pos[self._plank_mocap] = (x, y, lift - self._plank_half[2])

    def _before_render(self) -> None:
        pos = self._mocap_pos[self._push_mocap]
        pos[:] = (0.0, 0.0, -1.0)
        t = self.time
        for start, end, _, wrench in self.pushes:
            if start <= t < end:
                pos[:] = self.data.xipos[self._trunk]
                half = 0.5 * math.atan2(wrench[1], wrench[0])
                self._mocap_quat[self._push_mocap] = (math.cos(half), 0.0, 0.0, math.sin(half))
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)

    # -- observation ----------------------------------------------------------------------
    def _observation(self) -> np.ndarray:
        obs, meas = self._obs, self.measurement
        w, x, y, z = (meas[i] for i in self._quat_channels)
        n = math.sqrt(w * w + x * x + y * y + z * z)
        n = (1.0 / n if w >= 0 else -1.0 / n) if n > 0 else 0.0
        if n == 0.0:
            obs[self._quat_slot] = (1.0, 0.0, 0.0, 0.0)
        else:
            obs[self._quat_slot] = (w * n, x * n, y * n, z * n)
        limit = self._contact_force
        obs[self._contact_slot] = [float(meas[i] > limit) for i in self._touch_channels]
        if self._task_values:
            obs[self._task_slot] = self._task_values
        return obs.copy()

    # -- rewards, metrics, episode end ----------------------------------------------------
    def _state(self) -> dict[str, float]:
        """True tilt, yaw, position and velocity errors of this step (plain floats)."""
        q = self._xquat.tolist()
        tilt, yaw = quat_tilt(q), quat_yaw(q)
        px, py, pz = self._qpos[0:3].tolist()
        vx, vy, vz = self._qvel[0:3].tolist()
        wz = self._qvel[5]  # body frame; close to the world yaw rate while level
        return {
            "tilt": tilt,
            "yaw": yaw,
            "x": px,
            "y": py,
            "z": pz,
            "vx": vx,
            "vy": vy,
            "vz": vz,
            "wz": float(wz),
        }

    def _reward_terms(self, action: np.ndarray) -> dict[str, float]:
        s = self._state()
        w, dt = self.weights, self.dt
        t = self._steps * self.physics_dt
        tau = self.applied[-1]
        effort = float(tau @ tau) * self._effort_scale
        fallen = self._fell(s)
        terms = {
            "reward_alive": 0.0 if fallen else w["alive"] * dt,
            "reward_orientation": -w["orientation"] * s["tilt"] ** 2 * dt,
            "reward_effort": -w["effort"] * effort * dt,
        }
        in_flight = False
        m = self._metrics
        m["steps"] += 1
        m["max_tilt"] = max(m["max_tilt"], s["tilt"])
        pose_error = 0.0
        if self.task in ("stand", "squat_jump"):
            dq = self._joint_q - self._pose_array
            pose_error = float(dq @ dq) / 12
        if self.task == "stand":
            pos_err = math.hypot(s["x"], s["y"])
            terms["reward_position"] = -w["position"] * pos_err**2 * dt
            terms["reward_pose"] = -w["pose"] * pose_error * dt
            self._last = {"position_error": pos_err}
        elif self.task == "trot":
            cvx, cvy, cyaw = self._command
            c, sn = math.cos(s["yaw"]), math.sin(s["yaw"])
            hvx, hvy = c * s["vx"] + sn * s["vy"], -sn * s["vx"] + c * s["vy"]
            err2 = (hvx - cvx) ** 2 + (hvy - cvy) ** 2
            yaw_err2 = (s["wz"] - cyaw) ** 2
            terms["reward_tracking"] = (
                w["tracking"] * 0.5 * (math.exp(-err2 / 0.1) + math.exp(-yaw_err2 / 0.1)) * dt
            )
            stance_a = self._task_values[3] > 0  # LF and RH in stance
            want = (stance_a, not stance_a, not stance_a, stance_a)
            touch = [self._sensordata[i] > self._contact_force for i in self._foot_touch]
            match = sum(a == b for a, b in zip(want, touch, strict=True)) / 4
            terms["reward_gait"] = w["gait"] * match * dt
            m["sq_tracking"] += err2
            m["sq_yaw_rate"] += yaw_err2
            lf, lh, rf, rh = touch
            m["trot_steps"] += (lf and rh and not lh and not rf) or (
                lh and rf and not lf and not rh
            )
            self._last = {"tracking_error": math.sqrt(err2), "position_error": 0.0}
        elif self.task == "squat_jump":
            k = max(0, round((t - JUMP_START) / JUMP_PERIOD))
            t_jump = JUMP_START + k * JUMP_PERIOD
            kernel = math.exp(-(((t - t_jump) / JUMP_WINDOW) ** 2))
            terms["reward_jump"] = -w["jump"] * kernel * (s["vz"] - self.jump_velocity) ** 2 * dt
            in_flight = t >= t_jump - JUMP_WINDOW and t < t_jump + 0.6
            terms["reward_pose"] = 0.0 if in_flight else -w["pose"] * pose_error * dt
            self._track_jump(t, s)
            pos_err = math.hypot(s["x"], s["y"])
            self._last = {"position_error": pos_err}
        else:
            gx, gy, gyaw = self._goal
            pos_err = math.hypot(s["x"] - gx, s["y"] - gy)
            yaw_err = _wrap(s["yaw"] - gyaw)
            terms["reward_goal"] = -w["goal"] * pos_err * dt
            terms["reward_yaw"] = -w["yaw"] * yaw_err**2 * dt
            self._last = {"position_error": pos_err, "yaw_error": yaw_err}
        height_err = s["z"] - self.standing_height - max(0.0, self._plank_lift) / 4
        terms["reward_height"] = 0.0 if in_flight else -w["height"] * height_err**2 * dt
        m["sq_position"] += self._last["position_error"] ** 2
        self._last["tilt"] = s["tilt"]
        self._last["fallen"] = float(fallen)
        return terms

    def _track_jump(self, t: float, s: dict[str, float]) -> None:
        """Take-off velocity and apex of each jump, window by window."""
        k = math.floor((t - JUMP_START + 0.5) / JUMP_PERIOD)
        if k < 0 or JUMP_START + k * JUMP_PERIOD > self.duration:
            return
        while len(self._jumps) <= k:
            self._jumps.append({"apex": 0.0, "takeoff": 0.0, "flight": 0.0})
        j = self._jumps[k]
        j["apex"] = max(j["apex"], s["z"] - self.standing_height)
        j["takeoff"] = max(j["takeoff"], s["vz"])
        if not any(self._sensordata[i] > 0 for i in self._foot_touch):
            j["flight"] += self.dt  # all four feet off the ground

    def _fell(self, s: dict[str, float]) -> bool:
        if self._sensordata[self._trunk_touch] > 0:
            self._fall_cause = self._fall_cause or "trunk_contact"
            return True
        if s["tilt"] > FALL_TILT:
            self._fall_cause = self._fall_cause or "tilt"
            return True
        if s["z"] < FALL_HEIGHT * self.standing_height:
            self._fall_cause = self._fall_cause or "collapsed"
            return True
        return False

    def _terminated(self) -> bool:
        return bool(self._last.get("fallen", 0.0))

    def _step_info(self, info: dict[str, Any], terminated: bool, truncated: bool) -> None:
        info["orientation_error"] = self._last["tilt"]
        info["position_error"] = self._last["position_error"]
        if "tracking_error" in self._last:
            info["tracking_error"] = self._last["tracking_error"]
        if terminated or truncated:
            outcome = self._summary(terminated, info.get("diverged", False))
            info["outcome"] = outcome
            info["is_success"], info["failure"] = outcome["is_success"], outcome["failure"]

    def _summary(self, terminated: bool, diverged: bool) -> dict[str, Any]:
        """The episode's metrics and verdict, for its last step."""
        m = self._metrics
        n = max(1, m["steps"])
        fell = terminated and not diverged
        final = self._last["position_error"]
        out: dict[str, Any] = {
            "falls": int(fell),
            "fall_cause": self._fall_cause if fell else "",
            "max_orientation_error": m["max_tilt"],
            "rms_position_error": math.sqrt(m["sq_position"] / n),
            "final_position_error": final,
        }
        if diverged:
            reason = "diverged"
        elif fell:
            reason = "fell"
        elif self.task == "stand":
            reason = "" if final <= 0.1 and self._last["tilt"] < 0.1 else "far_from_goal"
        elif self.task == "trot":
            rmse = math.sqrt(m["sq_tracking"] / n)
            yaw_rmse = math.sqrt(m["sq_yaw_rate"] / n)
            trotting = m["trot_steps"] / n
            out.update(tracking_rmse=rmse, yaw_rate_rmse=yaw_rmse, trot_share=trotting)
            if trotting < TROT_SHARE:
                reason = "no_trot"
            elif rmse > self.tracking_tolerance or yaw_rmse > 2 * self.tracking_tolerance:
                reason = "tracking"
            else:
                reason = ""
        elif self.task == "squat_jump":
            out["apex_heights"] = [j["apex"] for j in self._jumps]
            out["takeoff_velocities"] = [j["takeoff"] for j in self._jumps]
            out["flight_times"] = [j["flight"] for j in self._jumps]
            apex = 0.5 * self.jump_velocity**2 / (2 * assets.GRAVITY)
            jumped = bool(self._jumps) and all(
                j["flight"] > 0 and j["apex"] >= apex and j["takeoff"] >= 0.5 * self.jump_velocity
                for j in self._jumps
            )
            reason = "" if jumped else "no_jump"
        else:
            yaw_err = self._last["yaw_error"]
            out["final_yaw_error"] = yaw_err
            reason = "" if final <= 0.1 and abs(yaw_err) <= 0.1 else "far_from_goal"
        peaks = self.actuator_peak
        out.update(
            {
                "is_success": reason == "",
                "failure": reason,
                "torque_peak": float(peaks.max()),
                "torque_peaks": dict(zip(self.joint_names, peaks.tolist(), strict=True)),
                "energy": float(self.actuator_work.sum()),
                "episode_time": self._steps * self.physics_dt,
            }
        )
        return out

    def _true_state(self) -> dict[str, Any]:
        q, v, s = self._qpos.tolist(), self._qvel.tolist(), self._sensordata
        return {
            "base_position": tuple(q[0:3]),
            "base_quat": tuple(q[3:7]),
            "base_linear_velocity_world": tuple(v[0:3]),
            "base_angular_velocity": tuple(v[3:6]),
            "joint_position": tuple(q[7:]),
            "joint_velocity": tuple(v[6:]),
            "foot_force": tuple(s[i] for i in self._foot_touch),
            "plank_height": max(0.0, self._plank_lift),
        }

    def nominal_model(self) -> QuadrupedNominalModel:
        act = self.profile.actuator(self.joint_names[0])
        return QuadrupedNominalModel(
            robot=self.facts.robot,
            urdf=str(assets.urdf_path(self.facts.robot)),
            joint_names=self.joint_names,
            foot_frames=self.foot_frames,
            foot_radius=self._foot_radius,
            total_mass=float(pin.computeTotalMass(assets.pinocchio_model(self.facts.robot))),
            standing_pose=self.facts.standing_pose,
            standing_height=self.standing_height,
            torque_limit=self.facts.torque_limit,
            effort_limit=min(act.bounds[1], -act.bounds[0]),
            velocity_limit=self.facts.velocity_limit,
            trot_frequency=self.facts.trot_frequency,
            task=self.task,
            position_lower=self._lower,
            position_upper=self._upper,
            kp=self.kp,
            kd=self.kd,
            gravity=assets.GRAVITY,
            floor_friction=assets.FLOOR_FRICTION[0],
            physics_dt=self.physics_dt,
            control_dt=self.dt,
            action_mode=self.action_mode,
            actuator={
                "type": act.type,
                "wn": act.wn,
                "zeta": act.zeta,
                "delay": act.delay.min,
                "stiffness": act.stiffness,
            },
            mjcf=self.xml,
        )


class HyQEnv(QuadrupedEnv):
    # HyQ (IIT), 87 kg, hydraulic: the shared documentation page, titled for it.
    __doc__ = (QuadrupedEnv.__doc__ or "").replace(
        "Stand, trot, squat-jump or walk to a goal with HyQ or ANYmal",
        "Stand, trot, squat-jump or walk to a goal with HyQ",
    )
    robot = "hyq"
    facts = HYQ


class ANYmalEnv(QuadrupedEnv):
    # ANYmal C (ANYbotics), 52 kg, series-elastic: the shared page, titled for it.
    __doc__ = (QuadrupedEnv.__doc__ or "").replace(
        "Stand, trot, squat-jump or walk to a goal with HyQ or ANYmal",
        "Stand, trot or squat-jump with ANYmal C",
    )
    robot = "anymal"
    facts = ANYMAL


def _command_schedule(
    rng: np.random.Generator, duration: float, limits: tuple[float, float, float]
) -> tuple[list[float], list[tuple[float, float, float]]]:
    """Segment start times [s] and joystick commands (vx, vy, yaw rate) of an operator.

    Zero for the first 2 s (trot in place), then segments of 2-4 s, each a random command
    within ``limits`` or, one time in four, zero again.
    """
    starts, commands = [0.0], [(0.0, 0.0, 0.0)]
    t = 2.0
    while t < duration:
        starts.append(t)
        if rng.uniform() < 0.25:
            commands.append((0.0, 0.0, 0.0))
        else:
            commands.append(tuple(float(rng.uniform(-v, v)) for v in limits))
        t += float(rng.uniform(2.0, 4.0))
    return starts, commands


def _registration(robot: str, task: str, tags: tuple[str, ...]) -> Registration:
    env = {"hyq": "HyQEnv", "anymal": "ANYmalEnv"}[robot]
    return Registration(
        f"nocgym.envs.quadruped:{env}",
        max_episode_steps=round(DURATION[task] * FACTS[robot].control_hz),
        kwargs={"task": task},
        tags=("leaderboard", "quadruped", robot, *tags),
        reference="nocgym.controllers.standing:StandingController",
    )


REGISTRATIONS = {
    "nocgym/HyQ-Stand-v0": _registration("hyq", "stand", ("paper4",)),
    "nocgym/HyQ-Trot-v0": _registration("hyq", "trot", ("paper4",)),
    "nocgym/HyQ-SquatJump-v0": _registration("hyq", "squat_jump", ("paper2",)),
    "nocgym/HyQ-WalkTo-v0": _registration("hyq", "walk_to", ("paper2",)),
    "nocgym/ANYmal-Stand-v0": _registration("anymal", "stand", ("paper4",)),
    "nocgym/ANYmal-Trot-v0": _registration("anymal", "trot", ("paper4",)),
    "nocgym/ANYmal-SquatJump-v0": _registration("anymal", "squat_jump", ("paper4",)),
}
