"""The ballbot Rezero of thesis Paper I: an upper body balancing on a ball on three omniwheels.

The model is the two rigid bodies of the thesis model (eq. 3.6): the ball rolls on the
floor (a MuJoCo free body whose contact has high sliding and torsional friction, so it
does not slip in the nominal case, and a little rolling friction), the upper body sits
on it on a ``ball`` joint at the ball centre. Each omniwheel is a ``motor`` on that
joint: a wheel torque acts between body and ball along a fixed body-frame direction
(see ``wheel_geometry``). The robot measures what Rezero measured: an IMU on the body
and encoders on the wheels; an onboard estimator at the control rate turns them into
tilt, heading and ball odometry. The tasks it runs are the other modules of this
package.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any, ClassVar

import mujoco
import numpy as np
from dm_control import mjcf

from nocgym.geometry import quat_tilt, quat_to_euler, quat_yaw
from nocgym.sim import Actuation, HardwareProfile, ObsLayout, RobotEnv, load_presets
from nocgym.sim.scene import BRIGHT_ROOM, add_scene
from nocgym.sim.task import Task, resolve_task
from nocgym.specs import BallbotNominalModel

# -- the robot (reference/robot-facts.md section 1; ocs2_ballbot URDF) -----------------
BALL_RADIUS = 0.125  # m
BALL_MASS = 2.65  # kg
BALL_INERTIA = 0.4 * BALL_MASS * BALL_RADIUS**2  # kg m^2, solid sphere (0.0166)
BODY_MASS = 18.66  # kg
BODY_INERTIA = (1.80, 1.8037, 0.166703)  # kg m^2 about the body CoM
# The ocs2 CoM also sits 3 mm off the axis; it is put on the axis so that upright is the
# equilibrium of the nominal model.
BODY_COM_HEIGHT = 0.1956  # m above the ball centre
WHEEL_RADIUS = 0.064  # m, omniwheel
WHEEL_ZENITH = math.radians(45.0)  # contact points 45 deg from the top of the ball
WHEEL_AZIMUTHS = tuple(math.radians(a) for a in (0.0, 120.0, 240.0))  # body frame
IMU_POSITION = (0.0, 0.0, 0.2)  # m, body frame (near the body CoM; Rezero's is unknown)
GRAVITY = 9.81  # m/s^2

# Motor torque limit at the wheel. No Rezero figure is published; this is the assumption
# used everywhere (action bounds, profiles, nominal model): a maxon EC-4pole 30 at about
# 0.25 N m peak (the EPOS 70/10 peak current) through a GP42C 26:1 two-stage planetary
# gearhead with 81 % efficiency gives 0.25 * 26 * 0.81 = 5.3 N m, inside the gearhead's
# intermittent rating (~9 N m). Three wheels at 5 N m give the ball torque for about
# 3.7 m/s^2, in line with the published 3 m/s^2.
WHEEL_TORQUE_LIMIT = 5.0  # N m

# -- the simulation and the onboard software ----------------------------------------------
PHYSICS_HZ = 1_000
CONTROL_HZ = 200  # the rate of Rezero's trajectory controller (thesis Paper I)
FALL_TILT = math.radians(30.0)  # beyond this lean the wheels cannot right the body
TILT_FILTER_TIME = 1.0  # s, accelerometer correction time constant of the tilt filter
FLOOR_FRICTION = (1.0, 0.05, 0.0005)  # sliding, torsional [m], rolling [m]
CONTACT_SOLREF = (0.005, 1.0)  # s, stiff rubber-on-floor contact (0.03 mm sag)

QUIET_END = 5.0  # s without pushes at the end of an episode, to get back to the goal


def wheel_geometry() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Contact normals, wheel axes and the wheel-torque map, all in the body frame.

    Wheel i touches the ball at ``n_i = (sin z cos a_i, sin z sin a_i, cos z)`` (zenith z,
    azimuth a_i) and rolls along the horizontal ``t_i = (-sin a_i, cos a_i, 0)``; its
    axis is ``u_i = n_i x t_i``. A massless wheel driven with torque ``tau_i`` pushes the
    ball at the contact with ``tau_i / r_w``, so the motor puts the torque
    ``(r_b / r_w) tau_i u_i`` on the body and its opposite on the ball, both about the ball
    centre. Columns of ``torque_map`` are ``(r_b / r_w) u_i``: body torque =
    ``torque_map @ tau``. Rolling without slip between wheel and ball gives the wheel
    speeds ``torque_map.T @ (w_body - w_ball)`` (body frame), so torque times wheel
    speed is the motor power.
    """
    z, a = WHEEL_ZENITH, np.array(WHEEL_AZIMUTHS)
    normals = np.stack([np.sin(z) * np.cos(a), np.sin(z) * np.sin(a), np.full(3, np.cos(z))], 1)
    tangents = np.stack([-np.sin(a), np.cos(a), np.zeros(3)], 1)
    axes = np.cross(normals, tangents)
    return normals, axes, (BALL_RADIUS / WHEEL_RADIUS) * axes.T


def build_mjcf() -> str:
    """The MJCF of the ballbot: floor, ball, upper body, three wheel motors, IMU, goal."""
    root = mjcf.RootElement(model="ballbot")
    root.option.timestep = 1.0 / PHYSICS_HZ
    root.option.gravity = [0, 0, -GRAVITY]
    root.option.integrator = "implicitfast"
    root.option.cone = "elliptic"
    root.option.impratio = 10  # stiff friction: no creep of the resting ball
    root.visual.map.znear = 0.01
    add_scene(
        root,
        **BRIGHT_ROOM,
        floor_size=4,
        light={
            "name": "top",
            "pos": [0, 0, 5],
            "dir": [0, 0, -1],
            "cutoff": 60,
            "diffuse": [0.6] * 3,
        },
        friction=list(FLOOR_FRICTION),
        solref=list(CONTACT_SOLREF),
        condim=6,
    )
    root.asset.add(
        "texture",
        name="ball",
        type="cube",
        builtin="checker",
        width=128,
        height=128,
        rgb1=[0.9, 0.15, 0.1],
        rgb2=[0.95, 0.95, 0.95],
    )
    root.asset.add("material", name="ball", texture="ball")
    world = root.worldbody
    # Sees the robot and every GoTo goal (within 1.5 m of the start).
    # Looks down 30 deg from the -y side; the env moves it to frame the robot and the goal.
    world.add(
        "camera", name="overview", pos=[0, -2.4, 1.6], xyaxes=[1, 0, 0, 0, 0.5, 0.866], fovy=45
    )
    world.add(
        "geom",
        name="start",
        type="cylinder",
        size=[0.05, 0.001],
        pos=[0, 0, 0.001],
        rgba=[0.2, 0.2, 0.2, 0.6],
        contype=0,
        conaffinity=0,
    )

    ball = world.add("body", name="ball", pos=[0, 0, BALL_RADIUS])
    ball.add("freejoint", name="ball")
    ball.add(
        "geom",
        name="ball",
        type="sphere",
        size=[BALL_RADIUS],
        mass=BALL_MASS,
        material="ball",
        friction=list(FLOOR_FRICTION),
        solref=list(CONTACT_SOLREF),
        condim=6,
    )
    body = ball.add("body", name="body")
    body.add("joint", name="tilt", type="ball")
    body.add(
        "inertial", pos=[0, 0, BODY_COM_HEIGHT], mass=BODY_MASS, diaginertia=list(BODY_INERTIA)
    )
    visual = {"contype": 0, "conaffinity": 0, "mass": 0, "group": 1}
    grey, dark = [0.55, 0.57, 0.6, 1], [0.15, 0.15, 0.18, 1]
    normals, axes, _ = wheel_geometry()
    for i, (n, u, a) in enumerate(zip(normals, axes, WHEEL_AZIMUTHS, strict=True)):
        centre = (BALL_RADIUS + WHEEL_RADIUS) * n
        body.add(
            "geom",
            name=f"wheel{i + 1}",
            type="cylinder",
            size=[WHEEL_RADIUS, 0.012],
            fromto=[*(centre - 0.012 * u), *(centre + 0.012 * u)],
            rgba=dark,
            **visual,
        )
        body.add(
            "geom",
            name=f"strut{i + 1}",
            type="capsule",
            size=[0.012],
            fromto=[*centre, 0.15 * math.cos(a), 0.15 * math.sin(a), 0.24],
            rgba=grey,
            **visual,
        )
    blue, white, orange = [0.25, 0.35, 0.6, 1], [0.9, 0.9, 0.92, 1], [0.95, 0.6, 0.1, 1]
    for name, kind, size, pos, rgba in (
        ("deck", "cylinder", [0.18, 0.015], [0, 0, 0.24], grey),
        ("tower", "cylinder", [0.07, 0.22], [0, 0, 0.47], blue),
        ("head", "sphere", [0.1], [0, 0, 0.72], white),
        ("nose", "box", [0.04, 0.02, 0.02], [0.1, 0, 0.72], orange),  # shows the heading
    ):
        body.add("geom", name=name, type=kind, size=size, pos=pos, rgba=rgba, **visual)
    body.add("site", name="imu", pos=list(IMU_POSITION), size=[0.01])
    body.add(
        "camera", name="follow", mode="trackcom", pos=[0, -2.2, 1.2], xyaxes=[1, 0, 0, 0, 0.5, 0.87]
    )

    goal = world.add("body", name="goal", mocap=True, pos=[0, 0, 0])
    marker = {"contype": 0, "conaffinity": 0, "group": 2}
    green, dark_green = [0.1, 0.75, 0.25, 0.45], [0.05, 0.45, 0.15, 0.9]
    # The success disc (resized to goal_radius by the env), a heading arrow and a flag.
    for name, kind, size, fromto, rgba in (
        ("goal", "cylinder", [0.2], [0, 0, 0, 0, 0, 0.004], green),
        ("goal_heading", "capsule", [0.02], [0, 0, 0.02, 0.4, 0, 0.02], dark_green),
        ("goal_flag", "capsule", [0.01], [0, 0, 0, 0, 0, 0.6], dark_green),
    ):
        goal.add("geom", name=name, type=kind, size=size, fromto=fromto, rgba=rgba, **marker)

    # Drawn at the body CoM while a push acts, pointing where it pushes.
    push = world.add("body", name="push", mocap=True, pos=[0, 0, -1])
    red = [0.9, 0.1, 0.1, 0.9]
    push.add(
        "geom",
        name="push",
        type="capsule",
        size=[0.02],
        fromto=[-0.5, 0, 0, -0.15, 0, 0],
        rgba=red,
        **marker,
    )
    push.add(
        "geom", name="push_head", type="sphere", size=[0.05], pos=[-0.15, 0, 0], rgba=red, **marker
    )

    _, _, torque_map = wheel_geometry()
    for i in range(3):
        root.actuator.add("motor", name=f"wheel{i + 1}", joint="tilt", gear=list(torque_map[:, i]))
    root.sensor.add("gyro", name="gyro", site="imu")
    root.sensor.add("accelerometer", name="accel", site="imu")
    # Encoder angles are the integrals of the wheel speeds (integrated_sensors): MuJoCo
    # has no angle for a wheel acting on a ball joint. The speeds come after them so that
    # a profile can finite-difference the counted angles, as the robot does.
    for i in range(3):
        root.sensor.add("actuatorvel", name=f"wheel{i + 1}_angle", actuator=f"wheel{i + 1}")
    for i in range(3):
        root.sensor.add("actuatorvel", name=f"wheel{i + 1}_speed", actuator=f"wheel{i + 1}")
    return root.to_xml_string()


class OnboardEstimator:
    """The robot's estimator at the control rate: tilt filter and wheel odometry.

    Tilt filter: the attitude quaternion integrates the gyro; the accelerometer's
    vertical pulls the estimated one toward it with time constant ``filter_time``
    (a complementary filter: ``(f / |f|) x up_est / filter_time`` is added to the rate,
    with ``f`` the specific force less the odometry's acceleration). Odometry:
    ``w_ball = gyro - torque_map.T^-1 @ wheel_speed`` (body frame), turned into the world
    by the estimated attitude; no slip gives the ball velocity ``r_b (w_y, -w_x)``,
    integrated by the trapezoid rule. Scalar code: a few dozen operations per step.
    """

    def __init__(self, dt: float, filter_time: float, torque_map: np.ndarray) -> None:
        self.dt, self.gain = dt, 1.0 / filter_time
        self._rel = np.linalg.inv(np.asarray(torque_map).T).ravel().tolist()
        self.quat = (1.0, 0.0, 0.0, 0.0)  # (w, x, y, z), body to world
        self.position = [0.0, 0.0]  # m, world (start) frame
        self.velocity = [0.0, 0.0]  # m/s

    def start(self, gyro: list[float], accel: list[float], wheel: list[float]) -> None:
        """Initial attitude from the accelerometer (yaw 0), position at the origin."""
        ax, ay, az = accel
        roll, pitch = math.atan2(ay, az), math.atan2(-ax, math.hypot(ay, az))
        cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
        cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
        self.quat = (cr * cp, sr * cp, cr * sp, -sr * sp)
        self.position = [0.0, 0.0]
        self.velocity = list(self._ball_velocity(gyro, wheel))

    def update(self, gyro: list[float], accel: list[float], wheel: list[float]) -> None:
        """One control period with the newest gyro, accelerometer and wheel speeds."""
        gx, gy, gz = gyro
        ax, ay, az = accel
        w, x, y, z = self.quat
        vx, vy = self._ball_velocity(gyro, wheel)
        # The accelerometer also feels the robot's acceleration: take the odometry's out
        # (turned into the body frame) so that driving does not tilt the estimate.
        dvx, dvy = (vx - self.velocity[0]) / self.dt, (vy - self.velocity[1]) / self.dt
        ax -= (1 - 2 * (y * y + z * z)) * dvx + 2 * (x * y + w * z) * dvy
        ay -= 2 * (x * y - w * z) * dvx + (1 - 2 * (x * x + z * z)) * dvy
        az -= 2 * (x * z + w * y) * dvx + 2 * (y * z - w * x) * dvy
        norm = math.sqrt(ax * ax + ay * ay + az * az)
        if norm > 0:
            # The estimated "up" in the body frame is the third row of R(q).
            ux, uy, uz = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
            k = self.gain / norm
            gx += k * (ay * uz - az * uy)
            gy += k * (az * ux - ax * uz)
            gz += k * (ax * uy - ay * ux)
        rate = math.sqrt(gx * gx + gy * gy + gz * gz)
        if rate > 0:
            half = 0.5 * rate * self.dt
            s = math.sin(half) / rate
            c, bx, by, bz = math.cos(half), s * gx, s * gy, s * gz
            w, x, y, z = (
                w * c - x * bx - y * by - z * bz,
                w * bx + x * c + y * bz - z * by,
                w * by - x * bz + y * c + z * bx,
                w * bz + x * by - y * bx + z * c,
            )
            n = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
            self.quat = (w * n, x * n, y * n, z * n)
        h = 0.5 * self.dt
        self.position[0] += h * (vx + self.velocity[0])
        self.position[1] += h * (vy + self.velocity[1])
        self.velocity = [vx, vy]

    def _ball_velocity(self, gyro: list[float], wheel: list[float]) -> tuple[float, float]:
        m = self._rel
        w1, w2, w3 = wheel
        bx = gyro[0] - (m[0] * w1 + m[1] * w2 + m[2] * w3)
        by = gyro[1] - (m[3] * w1 + m[4] * w2 + m[5] * w3)
        bz = gyro[2] - (m[6] * w1 + m[7] * w2 + m[8] * w3)
        # The world x and y components of R(q) @ w_ball.
        w, x, y, z = self.quat
        wx = (1 - 2 * (y * y + z * z)) * bx + 2 * (x * y - w * z) * by + 2 * (x * z + w * y) * bz
        wy = 2 * (x * y + w * z) * bx + (1 - 2 * (x * x + z * z)) * by + 2 * (y * z - w * x) * bz
        return BALL_RADIUS * wy, -BALL_RADIUS * wx

    def attitude(self) -> tuple[float, float, float]:
        """Estimated roll, pitch, yaw [rad] (Z-Y-X Euler angles)."""
        return quat_to_euler(self.quat)


class BallbotEnv(RobotEnv):
    """The ballbot Rezero (thesis Paper I) and the task it runs.

    ## Description
    Rezero balances its 18.7 kg upper body on a 0.25 m ball, which it turns with three
    omniwheels (zenith 45 deg, azimuths 0/120/240 deg, radius 0.064 m). The model is the
    two rigid bodies of eq. 3.6: body on a ball joint at the ball centre, ball rolling on
    the floor without slip (sliding friction 1, torsional 0.05 m, rolling 0.0005 m, so
    the resting ball needs about 0.1 N m to start rolling). The task (``task``, by
    default ``"balance"``) says what it should do; its own documentation follows this
    one:

    | task | goal | duration | success at the end |
    |---|---|---|---|
    | ``balance`` | stay at the start under pushes | 20 s | no fall, within 0.2 m |
    | ``goto`` | a pose 0.5-1.5 m away, any yaw | 10 s | no fall, within 0.1 m, 0.15 rad |
    | ``joystick`` | follow a moving goal under pushes | 30 s | no fall, RMSE <= 0.4 m |

    The tasks are ``balance.Balance``, ``goto.GoTo`` and ``joystick.Joystick`` of this
    package (what they share: ``goal.GoalTask``).

    ``Ballbot-Balance-v0`` is the thesis's fixed go-to task under disturbance (the robot
    holds its start against pushes), ``Ballbot-Joystick-v0`` its varying go-to task (an
    operator moves the goal with ramps and steps while the robot is pushed),
    ``Ballbot-GoTo-v0`` the undisturbed go-to. Pushes come from the profile (``nominal``:
    20-60 N horizontal at the body CoM for 0.1 s, every 3-6 s from t = 2 s); none are
    scheduled in the last 5 s of an episode, and ``pushes=False`` removes them (GoTo).

    ## Action space
    By default (``action_units="normalized"``) each element is in [-1, 1], linear on each
    side of zero torque (``a = 0``) up to the bounds below (``a = -1``, ``a = +1``);
    ``action_units="physical"`` takes the units and bounds below directly.

    | mode | shape | meaning | unit | bounds |
    |---|---|---|---|---|
    | ``torque`` | (3,) | wheel torque commands to the motor controllers | N m | +-5 |

    Wheel torques act between body and ball (``wheel_geometry``): the body gets
    ``torque_map @ tau`` about the ball centre, the ball its opposite. Equal positive
    torques on all wheels turn the body counter-clockwise (about +z); the ball torque
    ``T`` about +y (rolling toward +x) takes ``tau = -torque_map^-1 @ (0, T, 0)``.

    ## Observation space
    The robot's blocks, then the task's (every ballbot task adds ``goal`` and
    ``goal_velocity``: goal x, y [m], yaw [rad] and their rates, world frame):

    | block | size | unit | frame | description |
    |---|---|---|---|---|
    | ``attitude`` | 3 | rad | world | estimated roll, pitch, yaw (Z-Y-X Euler angles) |
    | ``gyro`` | 3 | rad/s | body | IMU angular rate |
    | ``accel`` | 3 | m/s^2 | body | IMU specific force (+9.81 along z at rest) |
    | ``wheel_speed`` | 3 | rad/s | wheel | encoder speeds: counts per control period |
    | ``ball_position`` | 2 | m | world | wheel odometry: ball centre x, y |
    | ``ball_velocity`` | 2 | m/s | world | wheel odometry: ball centre velocity |

    The world frame is the start frame: the ball starts at the origin, the body heading
    along +x. The thesis state (eq. 3.6) follows: body angles and rates from
    ``attitude`` and ``gyro``, ball angles ``phi_x = -y / r_b`` and ``phi_y = x / r_b``.
    ``attitude``, ``ball_position`` and ``ball_velocity`` are computed by the robot's
    software at 200 Hz (``OnboardEstimator``):

    - tilt filter: the attitude quaternion integrates the gyro; the accelerometer's
      vertical, with the odometry's acceleration taken out, pulls it with time constant
      ``tilt_filter_time`` (1 s). It starts from the first accelerometer sample with yaw
      0; yaw is the integrated gyro and drifts with its bias; accelerometer bias tilts
      the estimate (and so the robot's rest position), as on the real robot;
    - odometry: the wheel speeds give the ball's rotation relative to the body, the gyro
      adds the body's, the attitude turns it into the world and rolling without slip
      gives the ball velocity ``r_b (w_y, -w_x)``, integrated into the position.

    ## Starting state
    Ball at rest at the origin, body upright (the task tilts it a little), heading +x.

    ## Episode end
    Terminates when the true tilt exceeds 30 deg (``failure="fell"``) or the simulation
    diverges, whatever the task; truncates at the task's duration (also its
    ``max_episode_steps``).

    ## Timing
    Physics and hardware models at 1 kHz, policy and onboard estimator at 200 Hz
    (``dt = 0.005``), the rate of Rezero's trajectory controller.

    ## Profiles
    ``ideal`` (no motor dynamics, exact sensors, no pushes), ``nominal`` (wheel torque
    loop first order 2 ms plus 1 ms CAN delay, 5 N m; ADIS16448-class IMU at 200 Hz with
    bias random walk and a residual turn-on bias; 53,248-count wheel encoders; pushes
    20-60 N), ``harsh`` (5 ms torque loop, 2-5 ms delays, 3x IMU noise and bias, 4x
    coarser encoders, measurement delays, +-10 % mass and +-15 % inertia, 0.6-1x
    friction, pushes 30-80 N).

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | ``task`` | ``"balance"`` | a name of ``TASKS``, a ``"module:Class"`` or a ``Task`` |
    | ``profile`` | ``"nominal"`` | hardware preset name, table or ``HardwareProfile`` |
    | ``action_mode`` | ``"torque"`` | the only mode: wheel torques |
    | ``action_units`` | ``"normalized"`` | or ``"physical"`` (see the action space) |
    | ``pushes`` | ``True`` | keep the profile's pushes (GoTo registers ``False``) |
    | ``tilt_filter_time`` | 1.0 | tilt filter time constant [s] |
    | ``render_mode`` | ``None`` | ``"rgb_array"`` for frames of ``camera`` |
    | ``camera`` | ``"overview"`` | ``overview`` (frames robot and goal) or ``follow`` |
    | other keywords | | the task's (see its documentation) |

    ## Version history
    - v0: initial release.
    """

    robot = "ballbot"
    integrated_sensors = frozenset({"wheel1_angle", "wheel2_angle", "wheel3_angle"})
    action_modes = ("torque",)
    TASKS: ClassVar[dict[str, str]] = {
        "balance": "nocgym.envs.ballbot.balance:Balance",
        "goto": "nocgym.envs.ballbot.goto:GoTo",
        "joystick": "nocgym.envs.ballbot.joystick:Joystick",
        "figure_eight": "nocgym.envs.ballbot.figure_eight:FigureEight",
    }
    blocks = (
        ("attitude", 3, "rad", "world", "estimated roll, pitch, yaw (Z-Y-X)"),
        ("gyro", 3, "rad/s", "body", "IMU angular rate"),
        ("accel", 3, "m/s^2", "body", "IMU specific force"),
        ("wheel_speed", 3, "rad/s", "wheel", "encoder wheel speeds"),
        ("ball_position", 2, "m", "world", "odometry: ball centre x, y"),
        ("ball_velocity", 2, "m/s", "world", "odometry: ball centre velocity"),
    )

    def __init__(
        self,
        task: str | Task = "balance",
        profile: str | dict[str, Any] | HardwareProfile = "nominal",
        action_mode: str = "torque",
        action_units: str = "normalized",
        pushes: bool = True,
        tilt_filter_time: float = TILT_FILTER_TIME,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera: str = "overview",
        **task_options: Any,
    ) -> None:
        task = resolve_task(task, self.TASKS, task_options)
        if not tilt_filter_time > 0:
            raise ValueError(f"tilt_filter_time must be > 0 s, got {tilt_filter_time!r}")
        self.tilt_filter_time = float(tilt_filter_time)
        # Pushes stop QUIET_END s before the end so the robot can return to its goal.
        self.episode_seconds = max(0.0, task.duration - QUIET_END)
        hardware = load_presets(self.robot).resolve(profile)
        if not pushes:
            hardware = replace(hardware, pushes=())
        self.obs_layout = ObsLayout([*self.blocks, *task.blocks])
        self.xml = build_mjcf()
        limit = np.full(3, WHEEL_TORQUE_LIMIT)
        super().__init__(
            self.xml,
            physics_dt=1.0 / PHYSICS_HZ,
            control_dt=1.0 / CONTROL_HZ,
            actuation=[Actuation(f"wheel{i + 1}", joint="tilt") for i in range(3)],
            action_mode=action_mode,
            action_units=action_units,
            action_low=-limit,
            action_high=limit,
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
                "gyro": [f"gyro[{i}]" for i in range(3)],
                "accel": [f"accel[{i}]" for i in range(3)],
                "wheel_speed": [f"wheel{i + 1}_speed" for i in range(3)],
            },
        )
        self._gyro, self._accel = self._obs[L["gyro"].slice], self._obs[L["accel"].slice]
        self._wheel = self._obs[L["wheel_speed"].slice]
        # The estimates fill attitude and the odometry blocks.
        self._att = L["attitude"].slice
        self._odometry = slice(L["ball_position"].start, L["ball_velocity"].slice.stop)
        _, _, torque_map = wheel_geometry()
        self.estimator = OnboardEstimator(self.dt, tilt_filter_time, torque_map)
        # Views into mjData, taken once: attribute access builds a new view each time.
        self._qpos, self._qvel = self.data.qpos, self.data.qvel
        self._body = self.model.body("body").id
        self._camera = self.model.camera("overview").id
        self._body_quat = self.data.xquat[self._body]
        self._mocap = self.data.mocap_pos
        self._mocap_quat = self.data.mocap_quat
        self._wheel_true = self.data.actuator_velocity
        self._rest_height = self._settled_height()
        self._fresh = True

    # -- named state ----------------------------------------------------------------------
    @property
    def ball_position(self) -> list[float]:
        """True ball centre x, y [m], world (start) frame."""
        return self._qpos[:2].tolist()

    def yaw_and_tilt(self) -> tuple[float, float]:
        """True heading [rad] and tilt [rad] of the upper body."""
        q = self._body_quat.tolist()
        return quat_yaw(q), quat_tilt(q)

    @property
    def tilt(self) -> float:
        """True tilt of the upper body from the vertical [rad]."""
        return quat_tilt(self._body_quat.tolist())

    @property
    def wheel_torques(self) -> list[float]:
        """Torques the wheel motors delivered over the last physics step [N m]."""
        return self.applied[-1].tolist()

    @property
    def wheel_speeds(self) -> list[float]:
        """True wheel speeds [rad/s]."""
        return self._wheel_true.tolist()

    def tilt_body(self, tilt: np.ndarray) -> None:
        """Tilts the upper body at rest by ``tilt`` [rad] about x and y (before t = 0)."""
        half = 0.5 * np.linalg.norm(tilt)
        axis = tilt / (2 * half) if half > 0 else np.zeros(2)
        self._qpos[7:11] = [math.cos(half), math.sin(half) * axis[0], math.sin(half) * axis[1], 0]

    def show_goal(self, x: float, y: float, yaw: float) -> None:
        """Places the goal marker at (x, y) [m] with heading ``yaw`` [rad]."""
        self._mocap[0, :2] = (x, y)
        self._mocap_quat[0] = (math.cos(0.5 * yaw), 0.0, 0.0, math.sin(0.5 * yaw))

    def show_goal_radius(self, radius: float) -> None:
        """Sizes the goal marker's disc to the success radius [m]."""
        self.model.geom_size[self.model.geom("goal").id, 0] = radius

    # -- hooks ----------------------------------------------------------------------------
    def _settled_height(self) -> float:
        """Ball centre height at rest on the soft floor contact (upright is an equilibrium)."""
        m = mujoco.MjModel.from_xml_string(self.xml)
        d = mujoco.MjData(m)
        mujoco.mj_step(m, d, nstep=300)
        return float(d.qpos[2])

    def _reset_task(self, rng: np.random.Generator, options: dict[str, Any]) -> None:
        self._qpos[2] = self._rest_height
        self._fresh = True  # the estimator starts again from the first samples
        super()._reset_task(rng, options)

    def _observe_robot(self, obs: np.ndarray) -> None:
        gyro, accel, wheel = self._gyro.tolist(), self._accel.tolist(), self._wheel.tolist()
        est = self.estimator
        if self._fresh:
            est.start(gyro, accel, wheel)
            self._fresh = False
        else:
            est.update(gyro, accel, wheel)
        obs[self._att] = est.attitude()
        obs[self._odometry] = (*est.position, *est.velocity)

    def _terminated(self) -> bool:
        if self.tilt > FALL_TILT:
            self._failure = "fell"
            return True
        return super()._terminated()

    def _before_render(self) -> None:
        super()._before_render()  # the task's goal marker
        # The camera and the push arrow are placed for the frame only, so stepping pays
        # nothing for them.
        x, y = self._qpos[:2].tolist()
        gx, gy = self._mocap[0, :2].tolist()
        spread = math.hypot(x - gx, y - gy)
        dist = 2.6 + 1.1 * spread
        cam = self.model.cam_pos[self._camera]
        cam[:] = (0.5 * (x + gx), 0.5 * (y + gy) - 0.866 * dist, 0.3 + 0.5 * dist)
        pos, quat = self._mocap[1], self._mocap_quat[1]
        pos[:] = (0.0, 0.0, -1.0)
        t = self.time
        for start, end, _, wrench in self.pushes:
            if start <= t < end:
                pos[:] = self.data.xipos[self._body]
                half = 0.5 * math.atan2(wrench[1], wrench[0])
                quat[:] = (math.cos(half), 0.0, 0.0, math.sin(half))
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)

    def _robot_state(self) -> dict[str, Any]:
        x, y = self._qpos[:2].tolist()
        vx, vy = self._qvel[:2].tolist()
        return {
            "ball_position": (x, y),
            "ball_velocity": (vx, vy),
            "body_quat": tuple(self._body_quat.tolist()),
            "wheel_speed": tuple(self._wheel_true.tolist()),
        }

    def nominal_model(self) -> BallbotNominalModel:
        _, axes, torque_map = wheel_geometry()
        act = self.profile.actuator("wheel1")
        return BallbotNominalModel(
            ball_radius=BALL_RADIUS,
            ball_mass=BALL_MASS,
            ball_inertia=BALL_INERTIA,
            body_mass=BODY_MASS,
            body_inertia=BODY_INERTIA,
            body_com_height=BODY_COM_HEIGHT,
            wheel_radius=WHEEL_RADIUS,
            wheel_zenith=WHEEL_ZENITH,
            wheel_azimuths=WHEEL_AZIMUTHS,
            wheel_axes=tuple(tuple(r) for r in axes.tolist()),
            torque_map=tuple(tuple(r) for r in torque_map.tolist()),
            torque_limit=min(WHEEL_TORQUE_LIMIT, act.effort_limit),
            imu_position=IMU_POSITION,
            gravity=GRAVITY,
            physics_dt=self.physics_dt,
            control_dt=self.dt,
            action_mode=self.action_mode,
            actuator={"type": act.type, "tau": act.tau_rise, "delay": act.delay.min},
            tilt_filter_time=self.tilt_filter_time,
            fall_tilt=FALL_TILT,
            task=self.task.name,
            mjcf=self.xml,
        )
