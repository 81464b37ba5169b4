"""Spec sheets: what an env publishes about its robot and hardware through
``nominal_model()``, and the observation heads of its families.

Controllers, estimators and learned-policy observers are built from these (and from an
env's ``obs_layout``) alone: this module imports no env and no controller, so both sides
import it at runtime and neither imports the other.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

# -- observation heads ---------------------------------------------------------------------
# The first blocks of every motion-capture hexrotor env: what its controllers read.
MOCAP_HEAD_BLOCKS: list[tuple] = [
    ("position", 3, "m", "world", "motion-capture position of the body frame"),
    ("quat", 4, "-", "world<-body", "motion-capture attitude (w, x, y, z), normalised"),
    ("gyro", 3, "rad/s", "body", "gyro angular velocity"),
    ("time", 1, "s", "", "time since the episode started"),
]

# What a motion-capture controller reads behind a state estimator (the fiducial EKF):
# the motion-capture head with the estimate's velocity. With that block the controllers'
# MocapEstimator takes the estimate as it is instead of filtering it again.
ESTIMATE_HEAD_BLOCKS: list[tuple] = [
    *MOCAP_HEAD_BLOCKS,
    ("velocity", 3, "m/s", "world", "estimated velocity of the body frame"),
]


# The first blocks of every camera-IMU env (the localization rig, the fiducial hexrotor).
IMU_HEAD_BLOCKS: list[tuple] = [
    ("accel", 3, "m/s^2", "imu", "accelerometer: specific force, 200 Hz"),
    ("gyro", 3, "rad/s", "imu", "gyro angular velocity, 200 Hz"),
    ("time", 1, "s", "", "time since the episode started"),
]


# -- spec sheets -----------------------------------------------------------------------------
@dataclass(frozen=True)
class JointNominalModel:
    """Spec sheet of the joint, for controllers."""

    mass: float  # kg
    force_limit: float  # N
    physics_dt: float  # s
    control_dt: float  # s
    action_mode: str
    actuator: dict[str, Any]  # the profile's nominal actuator: type, wn, zeta, delay
    pd_gains: tuple[float, float]  # embedded PD gains of the position modes (N/m, N s/m)


@dataclass(frozen=True)
class BallbotNominalModel:
    """Spec sheet of the ballbot: what a controller needs to build the model of eq. 3.6.

    Frames: world z up, the body frame at the ball centre with z along the body axis.
    ``torque_map`` (3x3, body frame) maps wheel torques [N m] to the torque on the body
    about the ball centre; the ball gets its opposite. Wheel speeds [rad/s] are
    ``torque_map.T @ (w_body - w_ball)``. ``mjcf`` is the nominal model (the one the env
    simulates, before randomization), for linearizing with MuJoCo.
    """

    ball_radius: float  # m
    ball_mass: float  # kg
    ball_inertia: float  # kg m^2, about any axis through the centre
    body_mass: float  # kg
    body_inertia: tuple[float, float, float]  # kg m^2, principal, about the body CoM
    body_com_height: float  # m, above the ball centre along the body axis
    wheel_radius: float  # m
    wheel_zenith: float  # rad, of the wheel contact points on the ball
    wheel_azimuths: tuple[float, float, float]  # rad, body frame
    wheel_axes: tuple[tuple[float, float, float], ...]  # unit vectors u_i, body frame
    torque_map: tuple[tuple[float, float, float], ...]  # rows of the 3x3 map
    torque_limit: float  # N m per wheel
    imu_position: tuple[float, float, float]  # m, body frame
    gravity: float  # m/s^2
    physics_dt: float  # s
    control_dt: float  # s
    action_mode: str
    actuator: dict[str, Any]  # the profile's wheel torque loop: type, tau, delay [s]
    tilt_filter_time: float  # s, accelerometer time constant of the onboard tilt filter
    fall_tilt: float  # rad, lean at which an episode ends
    task: str  # the env's task: balance, goto or joystick (its MPC cost is ballbot-TASK)
    mjcf: str = field(repr=False)


@dataclass(frozen=True)
class HexrotorNominalModel:
    """Spec sheet of the Firefly and of its configured hardware, for controllers.

    Frames: world z up (gravity -z); body x forward (between rotors 1 and 6), y left,
    z up along the rotor axes. ``allocation`` (4 x 6) maps rotor thrusts f_i = k_n w_i^2
    [N] to the collective thrust and body moments [T, Mx, My, Mz] (N, N m)::

        T  = sum f_i
        Mx = sum  l sin(a_i) f_i
        My = sum -l cos(a_i) f_i
        Mz = sum -s_i k_m f_i        (s_i = +1 for a counter-clockwise rotor)

    with arm length l and azimuth a_i; ``allocation_pinv`` (6 x 4) is its Moore-Penrose
    pseudo-inverse, so ``w = sqrt(pinv @ [T, M] / k_n)`` gives rotor speeds for a wrench.
    """

    mass: float  # kg, body and rotors
    inertia: tuple[float, float, float]  # kg m^2, about the CoM, body axes
    arm_length: float  # m
    rotor_azimuths: tuple[float, ...]  # rad, from body x towards body y
    rotor_spins: tuple[int, ...]  # +1 counter-clockwise seen from above
    k_n: float  # N s^2/rad^2
    k_m: float  # m
    tau_rise: float  # s, rotor speed time constant when speeding up (0: no lag)
    tau_fall: float  # s, when slowing down
    speed_limits: tuple[float, float]  # rad/s
    hover_speed: float  # rad/s, nominal mass
    gravity: float  # m/s^2
    physics_dt: float  # s
    control_dt: float  # s
    mocap_rate: float  # Hz
    gyro_rate: float  # Hz
    mocap_latency: float  # s, middle of the profile's latency range
    action_mode: str
    allocation: np.ndarray = field(compare=False, repr=False)
    allocation_pinv: np.ndarray = field(compare=False, repr=False)

    def rotor_speeds(self, wrench: np.ndarray) -> np.ndarray:
        """Rotor speeds [rad/s] for [T, Mx, My, Mz], thrusts clipped to what rotors give."""
        f = np.clip(self.allocation_pinv @ wrench, 0.0, self.k_n * self.speed_limits[1] ** 2)
        return np.sqrt(f / self.k_n)

    def wrench(self, speeds: np.ndarray) -> np.ndarray:
        """[T, Mx, My, Mz] (N, N m) of rotor speeds [rad/s]."""
        w = np.asarray(speeds)
        return self.allocation @ (self.k_n * w * np.abs(w))


@dataclass(frozen=True)
class QuadrupedNominalModel:
    """Spec sheet of a quadruped: what a controller needs to build its own model.

    ``urdf`` is the file the simulated robot was generated from: build the pinocchio
    model with ``pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer())`` (or
    ``nocgym.assets.quadrupeds.pinocchio_model(robot)``). Joints and ``foot_frames``
    follow pinocchio's order (LF, LH, RF, RH; HAA, HFE, KFE). The free-flyer state of
    the observation is pinocchio's: base position in the world, quaternion (w, x, y, z)
    base to world, linear and angular velocity in the base frame.
    """

    robot: str
    urdf: str
    joint_names: tuple[str, ...]
    foot_frames: tuple[str, ...]
    foot_radius: float  # m
    # m, centre of each foot's sphere in its foot frame (``foot_frames``' order)
    foot_centres: tuple[tuple[float, float, float], ...]
    total_mass: float  # kg
    standing_pose: tuple[float, ...]  # rad
    standing_height: float  # m, base height with the feet on flat ground
    torque_limit: float  # N m, command bound
    effort_limit: float  # N m, the profile's actuator saturation
    velocity_limit: float  # rad/s
    trot_frequency: float  # Hz, the robot's trotting gait (the Trot tasks' and the MPC's)
    task: str  # the env's task: stand, trot, walk_to or squat_jump
    position_lower: tuple[float, ...]  # rad
    position_upper: tuple[float, ...]  # rad
    kp: float  # N m/rad, the low-level PD of the position modes
    kd: float  # N m s/rad
    gravity: float  # m/s^2
    floor_friction: float
    physics_dt: float  # s
    control_dt: float  # s
    action_mode: str
    actuator: dict[str, Any]  # the profile's actuator model: type, wn, zeta, delay, stiffness
    mjcf: str = field(repr=False)


@dataclass(frozen=True)
class FiducialNominalModel:
    """Spec sheet of the rig: camera intrinsics, extrinsics, IMU noise, tags, timing.

    Frames: the IMU frame B (the rig's body frame), the camera frame V (x right, y down,
    z forward, OpenCV), a tag frame T per tag (see ``nocgym.envs.fiducial_tags``), the
    workspace frame (the reference tag's frame) and gravity along -z of an inertial
    frame. Noise densities are the profile's, in data-sheet units.
    """

    camera_matrix: np.ndarray = field(compare=False, repr=False)  # 3 x 3, px
    width: int
    height: int
    camera_rate: float  # Hz
    pixel_noise: float  # px, corner std the detector is specified with
    camera_position: tuple[float, float, float]  # m, r_BV: camera origin in B
    camera_rotation: np.ndarray = field(compare=False, repr=False)  # R_BV (B <- V)
    tag_size: float  # m, side of the black square
    tag_family: str
    reference_tag: int
    imu_rate: float  # Hz
    accel_noise_density: float  # m/s^2/sqrt(Hz)
    accel_bias_density: float  # m/s^3/sqrt(Hz)
    accel_bias_init: float  # m/s^2
    gyro_noise_density: float  # rad/s/sqrt(Hz)
    gyro_bias_density: float  # rad/s^2/sqrt(Hz)
    gyro_bias_init: float  # rad/s
    gravity: float  # m/s^2
    control_dt: float  # s
    max_tags: int
    # Surveyed tags, id -> (position, rotation workspace <- tag); None: the map is unknown.
    tag_map: dict[int, tuple[np.ndarray, np.ndarray]] | None = field(
        default=None, compare=False, repr=False
    )


@dataclass(frozen=True)
class HexrotorFiducialNominalModel(HexrotorNominalModel):
    """The Firefly's spec sheet and that of its camera-IMU rig (``rig``)."""

    rig: FiducialNominalModel | None = None
