"""The AscTec Firefly hexrotor of thesis Paper I: the robot its flight tasks run on.

Six rotors on a 0.215 m arm push along the body z axis with thrust ``k_n w^2`` and drag
moment ``k_m * thrust`` (eq. 3.7 with the rotor allocation); the rotor speeds follow
their commands through a first-order lag. A motion-capture system measures the pose over
a wireless link (latency, noise, lost frames) and an onboard gyro the body rates. The
tasks (``hover``, ``goto``, ``window``, ``two_window``) bring their observation blocks,
rewards and episode ends; a task that flies through windows has the wall built.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, ClassVar

import mujoco
import numpy as np
from dm_control import mjcf

from nocgym.envs.hexrotor.room import (
    ARENA,
    CONTACT_NAMES,
    FAILURE_OF_CONTACT,
    FLOOR,
    FRAME,
    WALL,
    Window,
    wall_boxes,
)
from nocgym.geometry import euler_to_quat
from nocgym.sim import Actuation, HardwareProfile, ObsLayout, RobotEnv
from nocgym.sim.scene import add_scene
from nocgym.sim.task import Task, resolve_task
from nocgym.specs import MOCAP_HEAD_BLOCKS, HexrotorNominalModel

# Spec sheet of the Firefly: ethz-asl/rotors_simulator firefly.xacro (robot-facts.md §2).
BODY_MASS = 1.5  # kg, without rotors
ROTOR_MASS = 0.005  # kg, each
# firefly.xacro gives izz = 0.0977 kg m^2, more than ixx + iyy, which no rigid body can
# have (MuJoCo refuses it); the model takes the flat-plate limit izz = ixx + iyy.
BODY_INERTIA = (0.0347563, 0.0458929, 0.0347563 + 0.0458929)  # kg m^2, body axes at origin
ARM_LENGTH = 0.215  # m
ROTOR_HEIGHT = 0.037  # m above the body origin
ROTOR_RADIUS = 0.1  # m
ROTOR_THICKNESS = 0.01  # m, for the rotor inertia (a disc, as RotorS models it)
BOUND_RADIUS, BOUND_HEIGHT = 0.32, 0.2  # m, bounding box with markers (thesis Paper I)
ROTOR_AZIMUTHS = tuple(math.radians(a) for a in (30.0, 90.0, 150.0, 210.0, 270.0, 330.0))
ROTOR_SPINS = (1, -1, 1, -1, 1, -1)  # +1: counter-clockwise seen from above
K_N = 8.54858e-06  # N s^2/rad^2: thrust = K_N w^2
K_M = 0.016  # m: drag moment = K_M * thrust, against the spin
MAX_SPEED = 838.0  # rad/s
GRAVITY = 9.81  # m/s^2

PHYSICS_HZ = 1000  # physics, rotor lag and sensors; 1 ms resolution for the mocap latency
CONTROL_HZ = 100  # policy rate: a motion-capture frame per step, as the thesis MPC loop


# -- vehicle model --------------------------------------------------------------------------
def rotor_positions() -> np.ndarray:
    """(6, 3) rotor hub positions in the body frame [m]."""
    return np.array(
        [[ARM_LENGTH * math.cos(a), ARM_LENGTH * math.sin(a), ROTOR_HEIGHT] for a in ROTOR_AZIMUTHS]
    )


def rotor_inertia() -> tuple[float, float, float]:
    """Inertia of one rotor disc about its centre [kg m^2]."""
    ixx = ROTOR_MASS * (3 * ROTOR_RADIUS**2 + ROTOR_THICKNESS**2) / 12
    return ixx, ixx, ROTOR_MASS * ROTOR_RADIUS**2 / 2


def mass_properties() -> tuple[float, np.ndarray, float]:
    """Total mass [kg], diagonal inertia about the CoM in body axes [kg m^2], CoM height [m]."""
    rotors = rotor_positions()
    mass = BODY_MASS + 6 * ROTOR_MASS
    zc = 6 * ROTOR_MASS * ROTOR_HEIGHT / mass
    inertia = np.array(BODY_INERTIA) + BODY_MASS * zc**2 * np.array([1.0, 1.0, 0.0])
    ir = np.array(rotor_inertia())
    for x, y, z in rotors:
        inertia += ir + ROTOR_MASS * np.array(
            [y**2 + (z - zc) ** 2, x**2 + (z - zc) ** 2, x**2 + y**2]
        )
    return mass, inertia, zc


def allocation_matrix() -> np.ndarray:
    """(4, 6) map from rotor thrusts [N] to [T, Mx, My, Mz] (N, N m) in the body frame."""
    a = np.array(ROTOR_AZIMUTHS)
    s = np.array(ROTOR_SPINS, dtype=float)
    return np.vstack([np.ones(6), ARM_LENGTH * np.sin(a), -ARM_LENGTH * np.cos(a), -s * K_M])


MASS, INERTIA, COM_HEIGHT = mass_properties()
HOVER_SPEED = math.sqrt(MASS * GRAVITY / (6 * K_N))  # rad/s


# -- MJCF -----------------------------------------------------------------------------------
def _look_at(pos: Sequence[float], target: Sequence[float]) -> list[float]:
    """Camera ``xyaxes`` looking from ``pos`` at ``target`` with world z up."""
    f = np.asarray(target, dtype=float) - pos
    f /= np.linalg.norm(f)
    x = np.cross(f, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    return [*x, *np.cross(x, f)]


def build_root(windows: Sequence[Window] = ()) -> mjcf.RootElement:
    """The Firefly in the flight room, with a wall when ``windows`` are given.

    Vehicle geoms collide with the floor, the wall and the frames (and nothing else);
    markers (hover target, waypoint) are mocap bodies without collisions. A variant with
    other sensors adds them to this element tree (``HexrotorEnv._build_xml``).
    """
    root = mjcf.RootElement(model="firefly")
    root.option.timestep = 1.0 / PHYSICS_HZ
    root.option.gravity = [0, 0, -GRAVITY]
    root.option.integrator = "Euler"
    getattr(root.visual, "global").offwidth = 1280
    getattr(root.visual, "global").offheight = 960
    add_scene(
        root,
        floor_size=5,
        checker=([0.32, 0.36, 0.4], [0.24, 0.27, 0.3]),
        sky=([0.55, 0.65, 0.8], [0.15, 0.18, 0.25]),
        sky_pixels=64,
        light={"name": "sun", "pos": [0, 0, 4], "dir": [0.2, 0.1, -1], "diffuse": [0.6] * 3},
        ambient=[0.45, 0.45, 0.45],
        diffuse=[0.5, 0.5, 0.5],
        contype=0,
        conaffinity=1,
    )
    world = root.worldbody
    cameras = {  # name: (position, looking at)
        "hover": ([-1.7, -1.4, 1.6], [0.0, 0.0, 1.15]),
        "arena": ([-3.4, -3.4, 2.6], [0.0, 0.0, 1.0]),
        "window": ([-4.2, -0.5, 1.7], [-0.8, -1.8, 0.85]),
    }
    for name, (pos, target) in cameras.items():
        world.add("camera", name=name, pos=pos, xyaxes=_look_at(pos, target), fovy=45)

    body = world.add("body", name="firefly", pos=[0, 0, 1])
    body.add("freejoint", name="root")
    body.add("inertial", pos=[0, 0, 0], mass=BODY_MASS, diaginertia=list(BODY_INERTIA))
    body.add("site", name="mocap", size=[0.01], rgba=[1, 1, 1, 0])
    body.add("site", name="imu", size=[0.01], rgba=[1, 1, 1, 0])
    # One collision shape, the thesis's bounding box of the vehicle with its markers:
    # 0.64 m across and 0.2 m from skids to markers (hidden, geom group 3).
    body.add(
        "geom", name="bounds", type="cylinder", size=[BOUND_RADIUS, BOUND_HEIGHT / 2],
        pos=[0, 0, -0.005], group=3, rgba=[1, 1, 1, 0.2], contype=1, conaffinity=0, mass=0,
    )  # fmt: skip

    def visual(parent: Any, name: str, kind: str, size: list, rgba: list, **kw: Any) -> None:
        parent.add(
            "geom", name=name, type=kind, size=size, rgba=rgba, contype=0, conaffinity=0,
            mass=0, **kw,
        )  # fmt: skip

    dark, grey = [0.15, 0.15, 0.17, 1], [0.3, 0.3, 0.3, 1]
    visual(body, "hull", "box", [0.06, 0.06, 0.03], dark)
    for k, y in enumerate((0.09, -0.09)):
        visual(body, f"skid_{k}", "capsule", [0.008], grey, fromto=[-0.1, y, -0.1, 0.1, y, -0.1])
        for j, x in enumerate((-0.05, 0.05)):
            strut = [x, y / 2, -0.03, x, y, -0.1]
            visual(body, f"strut_{k}{j}", "capsule", [0.005], grey, fromto=strut)
    for k, (x, y) in enumerate(((0.07, 0.0), (-0.04, 0.06), (-0.04, -0.06))):
        visual(body, f"marker_{k}", "sphere", [0.012], [0.9, 0.9, 0.9, 1], pos=[x, y, 0.088])
        rod = [x, y, 0.03, x, y, 0.076]
        visual(body, f"marker_rod_{k}", "capsule", [0.003], dark, fromto=rod)
    ir = rotor_inertia()
    rotors = zip(rotor_positions(), ROTOR_AZIMUTHS, ROTOR_SPINS, strict=True)
    for i, (p, a, spin) in enumerate(rotors):
        n = i + 1
        arm = [0.05 * math.cos(a), 0.05 * math.sin(a), 0, p[0], p[1], p[2] - 0.01]
        visual(body, f"arm_{n}", "capsule", [0.009], dark, fromto=arm)
        rotor = body.add("body", name=f"rotor_{n}", pos=list(p))
        rotor.add("inertial", pos=[0, 0, 0], mass=ROTOR_MASS, diaginertia=list(ir))
        front = i in (0, 5)  # orange rotors mark the nose, as on the Firefly
        rgba = [0.95, 0.5, 0.1, 0.6] if front else [0.6, 0.65, 0.7, 0.5]
        visual(rotor, f"rotor_{n}", "cylinder", [ROTOR_RADIUS, 0.004], rgba)
        rotor.add("site", name=f"rotor_{n}", size=[0.005])
        root.actuator.add(
            "motor", name=f"rotor_{n}", site=f"rotor_{n}", gear=[0, 0, 1, 0, 0, -spin * K_M]
        )

    target = world.add("body", name="target", mocap=True, pos=[0, 0, -1])
    green = [0.1, 0.85, 0.3, 0.5]
    visual(target, "target", "sphere", [0.06], green)
    visual(target, "target_heading", "capsule", [0.012], green, fromto=[0, 0, 0, 0.3, 0, 0])

    for name, pos, size, quat, kind in wall_boxes(windows):
        rgba = [0.95, 0.55, 0.1, 1] if kind == FRAME else [0.8, 0.8, 0.76, 1]
        world.add(
            "geom", name=name, type="box", pos=pos, size=size, quat=quat, rgba=rgba,
            contype=0, conaffinity=1,
        )  # fmt: skip

    root.sensor.add("framepos", name="mocap_position", objtype="site", objname="mocap")
    root.sensor.add("framequat", name="mocap_quat", objtype="site", objname="mocap")
    root.sensor.add("gyro", name="gyro", site="imu")
    return root


def build_mjcf(windows: Sequence[Window] = ()) -> str:
    """The MJCF text of ``build_root``."""
    return build_root(windows).to_xml_string()


# -- the robot ------------------------------------------------------------------------------
class HexrotorEnv(RobotEnv):
    """The AscTec Firefly hexrotor (thesis Paper I) and the flight task it runs.

    ## Description
    The Firefly in a flight room; the task (``task``, by default ``"hover"``: one of
    ``TASKS``, modules ``nocgym.envs.hexrotor.<task>``) says what it should do: hold a
    pose, reach a waypoint, or fly through one of the windows of a wall. Its own
    documentation follows this one.

    ## Vehicle
    A 1.5 kg body with six 5 g rotors (total 1.53 kg, inertia about the CoM diag(0.03557,
    0.04670, 0.08219) kg m^2) from ethz-asl/rotors_simulator ``firefly.xacro`` (its body
    izz, 0.0977, exceeds ixx + iyy and is taken at that limit). Rotor i
    sits at azimuth 30 + 60 (i - 1) deg on a 0.215 m arm, 0.037 m above the body origin,
    and spins counter-clockwise (seen from above) for odd i, clockwise for even i. Its
    thrust ``f_i = k_n w_i^2`` (k_n = 8.54858e-6 N s^2/rad^2) acts along body z; its drag
    moment ``-s_i k_m f_i`` (k_m = 0.016 m) about body z opposes its spin ``s_i``. There
    is no aerodynamic drag: the dynamics are eq. 3.7. ``nominal_model().allocation`` is
    the map from rotor thrusts to [T, Mx, My, Mz]. The vehicle collides as one cylinder
    0.64 m across and 0.2 m high, the thesis's bounding box with the markers.

    ## Action space (``action_mode="rotor_speed"``)
    By default (``action_units="normalized"``) each element is in [-1, 1], linear on each
    side of the nominal hover speed (``a = 0``) up to the bounds below (``a = -1``, ``a =
    +1``); ``action_units="physical"`` takes the units and bounds below directly.

    | shape | meaning | unit | bounds |
    |---|---|---|---|
    | (6,) | speed commands of rotors 1-6 | rad/s | [0, 838] |

    The speeds follow their commands through a first-order lag (profile ``actuator``).
    For a collective thrust T [N] and body moments M [N m], the commands are
    ``sqrt(allocation_pinv @ [T, M] / k_n)`` (``nominal_model().rotor_speeds``); hover is
    541.0 rad/s on every rotor.

    ## Observation space
    The robot's blocks, then the task's:

    | block | unit | frame | description |
    |---|---|---|---|
    | ``position`` | m | world | motion-capture position of the body origin |
    | ``quat`` | - | world<-body | motion-capture attitude (w, x, y, z), normalised |
    | ``gyro`` | rad/s | body | onboard gyro |
    | ``time`` | s | | time since the episode started |

    The motion-capture frame (position and attitude together) arrives at 100 Hz over the
    wireless link: it is delayed by a latency drawn per episode, noisy, and now and then
    lost (the last frame is then repeated). The gyro samples at 200 Hz with white noise
    and a random-walk bias. ``obs_layout`` names all blocks.

    ## Starting state
    At rest, level, at the task's start pose, with the rotors already at the nominal hover
    speed (the hardware starts as if it had been hovering before ``t = 0``).
    ``reset(options=...)`` accepts ``start_position`` and ``start_yaw`` in every task.

    ## Episode end and ``info``
    Touching the floor, the wall or a window frame (MuJoCo contacts of the vehicle,
    checked after every control step), or leaving the flight room (x, y in +-4 m, z below
    3.5 m) terminates the episode whatever the task (``failure`` ``"crash:floor"``,
    ``"collision:wall"``, ``"collision:frame"``, ``"out_of_bounds"``); it is truncated at
    the task's ``duration`` (also the registered step limit). Every step's ``info`` has
    the task's ``reward_*`` terms, ``position_error`` [m] (to the task's reference point),
    ``energy`` [J] (rotor shaft work since reset, ``k_m k_n sum w^3`` integrated at
    physics rate), ``contact`` (``""``, ``"floor"``, ``"wall"`` or ``"frame"``) and
    ``true_state`` (position, quat, velocity (world), angular_velocity (body),
    rotor_speed, wind_force). The last step (terminated or truncated) adds
    ``is_success``, ``failure`` and ``outcome``: ``is_success``, ``failure``,
    ``task_error`` (the task's ``position_rms``), ``duration`` [s], ``position_rms`` [m],
    ``energy`` [J], ``collisions`` and the task's metrics.

    ## Timing
    Physics, rotor lag and sensors at 1 kHz (1 ms resolution for latencies); the policy
    at 100 Hz (``dt = 0.01``), one motion-capture frame per step.

    ## Profiles
    | profile | rotors | motion capture | gyro | disturbances |
    |---|---|---|---|---|
    | ``ideal`` | no lag | exact, no latency | exact | none |
    | ``nominal`` | 25 ms lag | 1 mm, 0.5 deg, 10-20 ms, 1 % lost | ADIS16448 | 0.3 N gusts |
    | ``harsh`` | 35/60 ms lag | 3 mm, 1.5 deg, 15-40 ms, 5 % lost | 2x noise | see below |

    ``harsh`` also has a 0.5 N mean wind with 1 N gusts, body mass -10/+15 % and inertia
    +-15 %, and a 0-5 ms command delay.

    Numbers and sources are in ``nocgym/envs/profiles/hexrotor.toml``.

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | ``task`` | ``"hover"`` | a name of ``TASKS``, a ``"module:Class"`` or a ``Task`` |
    | ``profile`` | ``"nominal"`` | hardware preset name, table or ``HardwareProfile`` |
    | ``action_mode`` | ``"rotor_speed"`` | the only mode |
    | ``action_units`` | ``"normalized"`` | or ``"physical"`` (see the action space) |
    | ``render_mode`` | ``None`` | ``"rgb_array"``: the task's camera |
    | other keywords | | the task's (see its documentation) |
    """

    robot = "hexrotor"
    action_modes: ClassVar[tuple[str, ...]] = ("rotor_speed",)
    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": CONTROL_HZ}
    TASKS: ClassVar[dict[str, str]] = {
        "hover": "nocgym.envs.hexrotor.hover:Hover",
        "goto": "nocgym.envs.hexrotor.goto:GoTo",
        "window": "nocgym.envs.hexrotor.window:WindowPass",
        "two_window": "nocgym.envs.hexrotor.window:TwoWindowPass",
    }
    # What a variant with other sensors changes: the robot's blocks before the task's
    # (``head_blocks``) and after them (``tail_blocks``), the policy rate, the model
    # (``_build_xml``) and the sensor channels (``_sensor_blocks``).
    head_blocks: ClassVar[list[tuple]] = MOCAP_HEAD_BLOCKS
    tail_blocks: ClassVar[list[tuple]] = []
    control_hz: ClassVar[int] = CONTROL_HZ

    def __init__(
        self,
        task: str | Task = "hover",
        profile: str | dict[str, Any] | HardwareProfile = "nominal",
        action_mode: str = "rotor_speed",
        action_units: str = "normalized",
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        **task_options: Any,
    ) -> None:
        task = resolve_task(task, self.TASKS, task_options)
        self.episode_seconds = task.duration
        # The wall and its windows, if the task flies through them; built with the robot.
        self.windows: tuple[Window, ...] = tuple(getattr(task, "windows", ()))
        self.obs_layout = ObsLayout([*self.head_blocks, *task.blocks, *self.tail_blocks])
        super().__init__(
            self._build_xml(),
            physics_dt=1.0 / PHYSICS_HZ,
            control_dt=1.0 / self.control_hz,
            actuation=[
                Actuation(f"rotor_{i}", square_output=True, output_gain=K_N) for i in range(1, 7)
            ],
            action_mode=action_mode,
            action_units=action_units,
            action_low=np.zeros(6),
            action_high=np.full(6, MAX_SPEED),
            action_nominal=np.full(6, HOVER_SPEED),
            profile=profile,
            task=task,
            render_mode=render_mode,
            width=width,
            height=height,
            camera=getattr(task, "camera", "arena"),
        )
        self.observe_channels(self._obs, self._sensor_blocks())
        m, d = self.model, self.data
        self._body = self._body_id("firefly")
        # Views into mjData, taken once: attribute access builds a new view each time.
        self._xpos, self._xquat, self._xmat = (
            d.xpos[self._body],
            d.xquat[self._body],
            d.xmat[self._body],
        )
        self._qpos, self._qvel = d.qpos, d.qvel
        self._mocap_pos, self._mocap_quat = d.mocap_pos, d.mocap_quat
        self._marker = int(m.body_mocapid[self._body_id("target")])
        names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or "" for g in range(m.ngeom)]
        kinds = {"floor": FLOOR, "wall": WALL, "frame": FRAME}
        self._geom_kind = np.array([kinds.get(n.split("_")[0], 0) for n in names])
        self._energy_gain = K_M * K_N * self.physics_dt
        layout = self.obs_layout
        self._quat_obs = self._obs[layout["quat"].slice] if "quat" in layout.names() else None
        self._time_obs = layout["time"].start
        self.previous_position, self.previous_z = np.zeros(3), np.zeros(3)
        self.energy, self.contact, self.crash, self.collisions = 0.0, "", "", 0

    # -- hardware -----------------------------------------------------------------------
    def _build_xml(self) -> str:
        """The MJCF of the vehicle in its room."""
        return build_mjcf(self.windows)

    def _sensor_blocks(self) -> dict[str, list[str]]:
        """Observation blocks and the sensor channels that fill them."""
        return {
            "position": [f"mocap_position[{i}]" for i in range(3)],
            "quat": [f"mocap_quat[{i}]" for i in range(4)],
            "gyro": [f"gyro[{i}]" for i in range(3)],
        }

    def _initial_actuation(self) -> tuple[np.ndarray, np.ndarray]:
        command = np.zeros((6, 3))
        command[:, 2] = HOVER_SPEED
        return command, np.full(6, HOVER_SPEED)

    def _action_map(self) -> list[int]:
        return [3 * i + 2 for i in range(6)]  # rotor speed commands are the actuator inputs

    # -- named state --------------------------------------------------------------------
    @property
    def position(self) -> np.ndarray:
        """True position of the body origin, world [m] (a view: copy to keep it)."""
        return self._xpos

    @property
    def quat(self) -> np.ndarray:
        """True attitude (w, x, y, z), world <- body (a view)."""
        return self._xquat

    @property
    def body_z(self) -> np.ndarray:
        """The body z axis (the rotor axis) in the world frame (a view)."""
        return self._xmat[2::3]

    @property
    def velocity(self) -> np.ndarray:
        """True linear velocity, world [m/s] (a view)."""
        return self._qvel[0:3]

    @property
    def angular_velocity(self) -> np.ndarray:
        """True angular velocity, body [rad/s] (a view)."""
        return self._qvel[3:6]

    def place(self, position: np.ndarray, yaw: float) -> None:
        """Puts the vehicle at rest, level, at ``position`` [m] with heading ``yaw`` [rad]."""
        self._qpos[0:3], self._qpos[3:7], self._qvel[:] = (
            position,
            euler_to_quat(0.0, 0.0, yaw),
            0.0,
        )

    def show_marker(self, position: np.ndarray, quat: np.ndarray) -> None:
        """Moves the target marker (a green sphere with a heading bar)."""
        self._mocap_pos[self._marker], self._mocap_quat[self._marker] = position, quat

    # -- the loop -----------------------------------------------------------------------
    def _reset_task(self, rng: np.random.Generator, options: dict[str, Any]) -> None:
        self.energy, self.contact, self.crash, self.collisions = 0.0, "", "", 0
        super()._reset_task(rng, options)

    def _before_physics(self) -> None:
        # The state the last step ended in (the start after a reset): where a crossing
        # of the wall plane during this step is interpolated from.
        self.previous_position[:] = self._xpos
        self.previous_z[:] = self._xmat[2::3]
        super()._before_physics()

    def _observe_robot(self, obs: np.ndarray) -> None:
        q = self._quat_obs
        if q is not None:
            q /= math.sqrt(float(q @ q))  # the noisy quaternion, back on the unit sphere
        obs[self._time_obs] = self._steps * self.physics_dt

    def _reward_terms(self, action: np.ndarray) -> dict[str, float]:
        # The vehicle's own checks come first: the task's crash term reads them.
        self._check_flight()
        return super()._reward_terms(action)

    def _check_flight(self) -> None:
        """Rotor energy, contacts and the room's bounds after a step's physics."""
        w = self.applied
        self.energy += self._energy_gain * float((w * w * w).sum())
        self.contact = ""
        if self.data.ncon:
            kind = int(self._geom_kind[self.data.contact.geom].max())
            if kind:
                self.contact = CONTACT_NAMES[kind]
                self.collisions += not self._failure
                self._record_crash(FAILURE_OF_CONTACT[kind])
        x, y, z = self._xpos.tolist()
        (x0, x1), (y0, y1), (_, z1) = ARENA
        if not (x0 < x < x1 and y0 < y < y1 and z < z1):
            self._record_crash("out_of_bounds")

    def _record_crash(self, reason: str) -> None:
        """Records the first failure of the vehicle, unless the episode failed before."""
        if not (self._failure or self.crash):
            self.crash = reason

    def _terminated(self) -> bool:
        if self.crash:
            self._failure = self.crash
            return True
        return super()._terminated()

    def _step_info(self, info: dict[str, Any], terminated: bool, truncated: bool) -> None:
        info["energy"] = self.energy
        info["contact"] = self.contact
        super()._step_info(info, terminated, truncated)

    def _episode_outcome(self, terminated: bool, info: dict[str, Any]) -> dict[str, Any]:
        out = super()._episode_outcome(terminated, info)
        out.update(self._robot_metrics())
        return out

    def _robot_metrics(self) -> dict[str, Any]:
        """The vehicle's part of the outcome, whatever the task."""
        return {"duration": self.time, "energy": self.energy, "collisions": self.collisions}

    def _robot_state(self) -> dict[str, Any]:
        return {
            "position": self._xpos.copy(),
            "quat": self._xquat.copy(),
            "velocity": self._qvel[0:3].copy(),
            "angular_velocity": self._qvel[3:6].copy(),
            "rotor_speed": self.applied[-1].copy(),
            "wind_force": self._base_wrench[self._body, :3].copy(),
        }

    def nominal_model(self) -> HexrotorNominalModel:
        act = self.profile.actuator("rotor_1")
        lag = act.type == "first_order"
        mocap, gyro = self.profile.sensor("mocap_position"), self.profile.sensor("gyro")
        delay = mocap.delay
        allocation = allocation_matrix()
        allocation.setflags(write=False)
        pinv = np.linalg.pinv(allocation)
        pinv.setflags(write=False)
        return HexrotorNominalModel(
            mass=MASS,
            inertia=tuple(float(i) for i in INERTIA),
            arm_length=ARM_LENGTH,
            rotor_azimuths=ROTOR_AZIMUTHS,
            rotor_spins=ROTOR_SPINS,
            k_n=K_N,
            k_m=K_M,
            tau_rise=float(act.tau_rise) if lag else 0.0,
            tau_fall=float(act.tau_fall) if lag else 0.0,
            speed_limits=(0.0, MAX_SPEED),
            hover_speed=HOVER_SPEED,
            gravity=GRAVITY,
            physics_dt=self.physics_dt,
            control_dt=self.dt,
            mocap_rate=mocap.rate or float(PHYSICS_HZ),
            gyro_rate=gyro.rate or float(PHYSICS_HZ),
            mocap_latency=delay.min if delay.max is None else (delay.min + delay.max) / 2,
            action_mode=self.action_mode,
            allocation=allocation,
            allocation_pinv=pinv,
        )
