"""The quadrupeds HyQ and ANYmal of thesis Papers II-IV, the robots; their tasks (stand,
trot, squat-jump, walk to a goal) are one module each next to this one.

Both robots are the example-robot-data URDFs turned into MJCF by
``nocgym.assets.quadrupeds`` (kinematic tree and inertias from pinocchio's model of the
URDF, so a controller's pinocchio model matches the simulated robot). Each has twelve
torque-controlled joints (HAA, HFE, KFE per leg, legs in the order LF, LH, RF, RH), a
low-level joint PD at the physics rate, an actuator model from the profile (HyQ: the
hydraulic torque loop of Paper VI; ANYmal: series-elastic actuators) and the sensing of
the real robots: encoders, joint torque, an IMU, a base state estimate and contact
flags. The tasks share all of it and differ in task blocks, rewards and episode end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, ClassVar

import mujoco
import numpy as np
import pinocchio as pin

from nocgym.assets import quadrupeds as assets
from nocgym.geometry import euler_to_quat, quat_tilt, quat_yaw
from nocgym.sim import Actuation, HardwareProfile, ObsLayout, RobotEnv, load_presets
from nocgym.sim.task import Task, resolve_task
from nocgym.specs import QuadrupedNominalModel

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

CONTACT_THRESHOLD = 0.1  # of the robot's weight per foot: a foot is in contact above it
QUIET_END = 2.0  # s without pushes at the end of an episode (pushes are Stand's)
_HIDDEN = (0.0, 0.0, -1.0)  # where a marker waits below the floor


class QuadrupedEnv(RobotEnv):
    """HyQ or ANYmal (thesis Papers II-IV) and the task it runs.

    ## Description
    A 12-joint quadruped on flat ground (sliding friction 1.0). The task (``task``, a name
    of ``TASKS``) says what it should do; its own documentation follows this one:

    | task | what the robot must do | duration |
    |---|---|---|
    | ``stand`` | keep the standing pose under pushes and a plank under one foot | 10 s |
    | ``trot`` | trot, follow the joystick command in the observation | 20 s |
    | ``squat_jump`` | jump with the commanded take-off velocity at 1, 3, 5... s | 10 s |
    | ``walk_to`` | reach the base pose 2 m ahead of the start (HyQ, Paper II) | 10 s |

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
    Every block is a measurement or the robot's own estimate, never the true state; the
    task's blocks follow the robot's:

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
    | task blocks | | | | see the task |

    The base state estimate has the error characteristics of an IMU + leg-kinematics
    estimator (Bloesch et al. 2012, which both robots run): white noise, a slowly
    drifting position and attitude (bias random walks) and a delay, all set per profile
    on the sensors ``base_pos``, ``base_quat``, ``base_linvel`` and ``base_angvel``.

    ## Episode end
    Every task terminates on a fall (trunk contact with the ground or the plank, tilt >
    50 deg, or the base below half the standing height, ``failure="fell"``) or when the
    simulation diverges, and truncates at its duration.

    ## Timing
    HyQ: physics, actuator models and the joint PD at 1 kHz, policy at 250 Hz (its
    tracking controller). ANYmal: physics and PD at 2 kHz (the robot's 2.5 kHz loop
    rounded to a rate that divides the 400 Hz control period and 1 ms delays), policy
    at 400 Hz. ``physics_hz``/``control_hz`` change them.

    ## Profiles
    ``ideal`` (torque = command up to the URDF limit, exact sensors and estimate, no
    pushes), ``nominal`` and ``harsh``; see ``nocgym/envs/profiles/hyq.toml`` and
    ``anymal.toml`` for the parameters and their sources. Pushes (``nominal`` HyQ
    100-250 N, ANYmal 50-120 N for 0.1 s every 3-6 s from 2 s, none in the last 2 s)
    act only in tasks that keep them (Stand).

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | ``task`` | ``"stand"`` | a name of ``TASKS``, a ``"module:Class"`` or a ``Task`` |
    | ``profile`` | ``"nominal"`` | hardware preset name, table or ``HardwareProfile`` |
    | ``action_mode`` | ``"position"`` | ``position``, ``pd_ff`` or ``torque`` |
    | ``action_units`` | ``"normalized"`` | or ``"physical"`` (see the action space) |
    | ``joint_kp``, ``joint_kd`` | per robot | low-level PD gains |
    | ``physics_hz``, ``control_hz`` | per robot | rates [Hz] |
    | ``render_mode``, ``width``, ``height``, ``camera`` | | ``"rgb_array"`` frames of ``track`` |
    | other keywords | | the task's (see its documentation) |

    ## Version history
    - v0: initial release.
    """

    facts: ClassVar[RobotFacts]
    TASKS: ClassVar[dict[str, str]] = {
        "stand": "nocgym.envs.quadruped.stand:Stand",
        "trot": "nocgym.envs.quadruped.trot:Trot",
        "squat_jump": "nocgym.envs.quadruped.squat_jump:SquatJump",
        "walk_to": "nocgym.envs.quadruped.walk_to:WalkTo",
    }
    blocks = (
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
    )

    def __init__(
        self,
        task: str | Task = "stand",
        profile: str | dict[str, Any] | HardwareProfile = "nominal",
        action_mode: str = "position",
        action_units: str = "normalized",
        joint_kp: float | None = None,
        joint_kd: float | None = None,
        physics_hz: int | None = None,
        control_hz: int | None = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera: str = "track",
        **task_options: Any,
    ) -> None:
        f = self.facts
        task = resolve_task(task, self.TASKS, task_options)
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
        self.episode_seconds = max(0.0, task.duration - QUIET_END)
        hardware = load_presets(f.robot).resolve(profile)
        if not task.pushes:  # the profile's pushes are a task's choice
            hardware = replace(hardware, pushes=())
        self.obs_layout = ObsLayout([*self.blocks, *task.blocks])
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
            task=task,
            render_mode=render_mode,
            width=width,
            height=height,
            camera=camera,
        )
        L = self.obs_layout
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

    # -- model ----------------------------------------------------------------------------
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

    # -- named state (true, for tasks) -----------------------------------------------------
    def place_standing(self, rng: np.random.Generator, offset: float) -> None:
        """Puts the robot at rest in the standing pose, each joint off by up to ``offset``
        rad, its lowest foot on the ground, and hides the markers."""
        if not 0 <= offset <= 0.5:
            raise ValueError(f"joint_offset must be in [0, 0.5] rad, got {offset!r}")
        q = self._qpos
        pose = np.array(self.facts.standing_pose) + rng.uniform(-offset, offset, 12)
        pose = np.clip(pose, self._lower, self._upper)
        q[0:3] = (0.0, 0.0, self._standing_height(pose))
        q[3:7] = (1.0, 0.0, 0.0, 0.0)
        q[7:] = pose
        for marker in (self._plank_mocap, self._push_mocap, self._goal_mocap):
            self._mocap_pos[marker] = _HIDDEN

    def base_state(self) -> dict[str, float]:
        """True tilt, yaw [rad], base position [m] and velocity [m/s] in the world, and
        yaw rate [rad/s] in the base frame (plain floats)."""
        q = self._xquat.tolist()
        px, py, pz = self._qpos[0:3].tolist()
        vx, vy, vz = self._qvel[0:3].tolist()
        return {
            "tilt": quat_tilt(q),
            "yaw": quat_yaw(q),
            "x": px,
            "y": py,
            "z": pz,
            "vx": vx,
            "vy": vy,
            "vz": vz,
            # Base frame; close to the world yaw rate while level.
            "wz": float(self._qvel[5]),
        }

    def pose_error(self) -> float:
        """Mean squared offset of the joints from the standing pose [rad^2]."""
        dq = self._joint_q - self._pose_array
        return float(dq @ dq) / 12

    def effort(self) -> float:
        """Mean of (applied torque / torque limit)^2 over the joints, last physics step."""
        tau = self.applied[-1]
        return float(tau @ tau) * self._effort_scale

    def feet_loaded(self) -> list[bool]:
        """Which feet (LF, LH, RF, RH) carry more than the contact threshold."""
        return [self._sensordata[i] > self._contact_force for i in self._foot_touch]

    def airborne(self) -> bool:
        """True while no foot touches anything."""
        return not any(self._sensordata[i] > 0 for i in self._foot_touch)

    def trunk_touching(self) -> bool:
        """True while the trunk touches the ground or the plank."""
        return bool(self._sensordata[self._trunk_touch] > 0)

    @property
    def diverged(self) -> bool:
        """True once MuJoCo has reset a blown-up state in this episode."""
        return any(w.number for w in self._blow_ups)

    def foot_xy(self, foot: int) -> tuple[float, float]:
        """World x, y [m] of the centre of foot ``foot`` (LF, LH, RF, RH)."""
        x, y = self.data.geom_xpos[self._foot_geoms[foot], :2].tolist()
        return x, y

    def show_plank(self, x: float, y: float, top: float) -> None:
        """Puts the plank centred at (x, y) with its top at height ``top`` [m]."""
        self._mocap_pos[self._plank_mocap] = (x, y, top - self._plank_half[2])

    def show_goal(self, x: float, y: float, yaw: float) -> None:
        """Puts the goal marker at (x, y) [m] facing ``yaw`` [rad]."""
        self._mocap_pos[self._goal_mocap] = (x, y, 0.002)
        self._mocap_quat[self._goal_mocap] = euler_to_quat(0.0, 0.0, yaw)

    # -- env hooks ------------------------------------------------------------------------
    def _before_render(self) -> None:
        pos = self._mocap_pos[self._push_mocap]
        pos[:] = _HIDDEN
        t = self.time
        for start, end, _, wrench in self.pushes:
            if start <= t < end:
                pos[:] = self.data.xipos[self._trunk]
                yaw = math.atan2(wrench[1], wrench[0])
                self._mocap_quat[self._push_mocap] = euler_to_quat(0.0, 0.0, yaw)
        super()._before_render()
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)

    def _observe_robot(self, obs: np.ndarray) -> None:
        meas = self.measurement
        w, x, y, z = (meas[i] for i in self._quat_channels)
        n = math.sqrt(w * w + x * x + y * y + z * z)
        n = (1.0 / n if w >= 0 else -1.0 / n) if n > 0 else 0.0
        if n == 0.0:
            obs[self._quat_slot] = (1.0, 0.0, 0.0, 0.0)
        else:
            obs[self._quat_slot] = (w * n, x * n, y * n, z * n)
        limit = self._contact_force
        obs[self._contact_slot] = [float(meas[i] > limit) for i in self._touch_channels]

    def _robot_state(self) -> dict[str, Any]:
        q, v, s = self._qpos.tolist(), self._qvel.tolist(), self._sensordata
        return {
            "base_position": tuple(q[0:3]),
            "base_quat": tuple(q[3:7]),
            "base_linear_velocity_world": tuple(v[0:3]),
            "base_angular_velocity": tuple(v[3:6]),
            "joint_position": tuple(q[7:]),
            "joint_velocity": tuple(v[6:]),
            "foot_force": tuple(s[i] for i in self._foot_touch),
        }

    def nominal_model(self) -> QuadrupedNominalModel:
        act = self.profile.actuator(self.joint_names[0])
        robot = self.facts.robot
        return QuadrupedNominalModel(
            robot=robot,
            urdf=str(assets.urdf_path(robot)),
            joint_names=self.joint_names,
            foot_frames=self.foot_frames,
            foot_radius=self._foot_radius,
            foot_centres=tuple(
                tuple(assets.foot_centre(robot, foot).tolist()) for foot in self.foot_frames
            ),
            total_mass=float(pin.computeTotalMass(assets.pinocchio_model(robot))),
            standing_pose=self.facts.standing_pose,
            standing_height=self.standing_height,
            torque_limit=self.facts.torque_limit,
            effort_limit=min(act.bounds[1], -act.bounds[0]),
            velocity_limit=self.facts.velocity_limit,
            trot_frequency=self.facts.trot_frequency,
            task=self.task.name,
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
    __doc__ = (QuadrupedEnv.__doc__ or "").replace("HyQ or ANYmal", "HyQ", 1)
    robot = "hyq"
    facts = HYQ


class ANYmalEnv(QuadrupedEnv):
    # ANYmal C (ANYbotics), 52 kg, series-elastic: the shared page, titled for it.
    __doc__ = (QuadrupedEnv.__doc__ or "").replace("HyQ or ANYmal", "ANYmal C", 1)
    robot = "anymal"
    facts = ANYMAL
