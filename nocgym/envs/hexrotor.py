"""The AscTec Firefly hexrotor of thesis Paper I: hover, go-to, window and two-window flights.

Six rotors on a 0.215 m arm push along the body z axis with thrust ``k_n w^2`` and drag
moment ``k_m * thrust`` (eq. 3.7 with the rotor allocation); the rotor speeds follow
their commands through a first-order lag. A motion-capture system measures the pose over
a wireless link (latency, noise, lost frames) and an onboard gyro the body rates. The
task envs share the vehicle, its hardware and the observation head; they differ in the
task blocks of the observation, the rewards and the episode end.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import mujoco
import numpy as np
from dm_control import mjcf

from nocgym.envs.registration import Registration
from nocgym.geometry import euler_to_quat, quat_angle
from nocgym.sim import Actuation, HardwareProfile, ObsLayout, RobotEnv
from nocgym.sim.rewards import tolerance
from nocgym.sim.scene import add_scene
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
# Episode lengths [s]: the registered step limits follow from them.
HOVER_SECONDS, GOTO_SECONDS, WINDOW_SECONDS, TWO_WINDOW_SECONDS = 10.0, 4.0, 3.5, 4.0
POSITION_MARGIN = 1.0  # [m] distance at which Hover's coarse position reward is 0.1

# Flight room. The wall is the plane x = 0; vehicles start at x < 0 and fly towards +x.
ARENA = ((-4.0, 4.0), (-4.0, 4.0), (0.0, 3.5))  # m, leaving it ends the episode
WALL_Y = (-3.4, 1.0)  # m, extent of the wall along y
WALL_HEIGHT = 2.0  # m
WALL_THICKNESS = 0.04  # m
FRAME_WIDTH = 0.04  # m, window frame bars around each opening
FRAME_DEPTH = 0.06  # m, along x


@dataclass(frozen=True)
class Window:
    """A rectangular opening in the wall plane ``x = centre[0]``.

    ``roll`` [rad] turns the long side about the world x axis, from the world y axis
    towards z; ``size`` is (long side, short side) [m].
    """

    name: str
    centre: tuple[float, float, float]
    roll: float
    size: tuple[float, float]

    @property
    def axes(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit vectors of the long (u) and short (v) sides in the world frame."""
        c, s = math.cos(self.roll), math.sin(self.roll)
        return np.array([0.0, c, s]), np.array([0.0, -s, c])

    @property
    def quat(self) -> np.ndarray:
        """Orientation (w, x, y, z): the rotation about x by ``roll``."""
        return np.array([math.cos(self.roll / 2), math.sin(self.roll / 2), 0.0, 0.0])

    def offset(self, point: np.ndarray) -> tuple[float, float]:
        """(u, v) [m] of a point of the wall plane from the centre, along the window sides."""
        u, v = self.axes
        d = np.asarray(point) - self.centre
        return float(d @ u), float(d @ v)

    def contains(self, point: np.ndarray) -> bool:
        u, v = self.offset(point)
        return abs(u) <= self.size[0] / 2 and abs(v) <= self.size[1] / 2


# Thesis Paper I, "Results of Hexacopter Experiments": the tilted window (centre and roll
# as measured there) and the horizontal one beside it, to its left seen from the start.
TILTED_WINDOW = Window("right", (0.0, -1.87, 0.83), math.radians(-30.0), (0.85, 0.4))
HORIZONTAL_WINDOW = Window("left", (0.0, -0.47, 0.83), 0.0, (1.0, 0.6))
WINDOWS = {w.name: w for w in (TILTED_WINDOW, HORIZONTAL_WINDOW)}

FAILURE_OF_CONTACT = {1: "crash:floor", 2: "collision:wall", 3: "collision:frame"}
_FLOOR, _WALL, _FRAME = 1, 2, 3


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


Box = tuple[str, list[float], list[float], list[float], int]  # name, centre, half sizes, quat, kind


def _wall_boxes(windows: Sequence[Window]) -> list[Box]:
    """The boxes that make the wall and the window frames.

    Axis-aligned wall boxes leave a hole around each window frame's bounding box; for a
    tilted window, boxes along the frame's outer edges fill the triangles between the
    frame and that hole; four bars make the frame.
    """
    if not windows:
        return []
    out: list[Box] = []
    hx, fw = WALL_THICKNESS / 2, FRAME_WIDTH
    holes = []
    for w in sorted(windows, key=lambda w: w.centre[1]):
        q = list(w.quat)
        (ls, ss), lo, so = w.size, w.size[0] + 2 * fw, w.size[1] + 2 * fw  # opening, outer frame

        def along(cu: float, cv: float, w: Window = w) -> list[float]:
            u, v = w.axes
            return list(np.array(w.centre) + cu * u + cv * v)

        corners = np.array([along(a * lo / 2, b * so / 2) for a in (-1, 1) for b in (-1, 1)])
        ys, zs = corners[:, 1], corners[:, 2]
        holes.append((float(ys.min()), float(ys.max()), float(zs.min()), float(zs.max())))
        bars = {
            "top": (0.0, (ss + fw) / 2, lo / 2, fw / 2),
            "bottom": (0.0, -(ss + fw) / 2, lo / 2, fw / 2),
            "left": (-(ls + fw) / 2, 0.0, fw / 2, ss / 2),
            "right": ((ls + fw) / 2, 0.0, fw / 2, ss / 2),
        }
        for side, (cu, cv, hu, hv) in bars.items():
            out.append(
                (f"frame_{w.name}_{side}", along(cu, cv), [FRAME_DEPTH / 2, hu, hv], q, _FRAME)
            )
        if w.roll % (math.pi / 2):
            sc = abs(math.sin(w.roll) * math.cos(w.roll))
            tl, ts = lo * sc + 0.02, so * sc + 0.02  # heights of the triangles, with overlap
            fills = {
                "top": (0.0, (so + tl) / 2, lo / 2, tl / 2),
                "bottom": (0.0, -(so + tl) / 2, lo / 2, tl / 2),
                "left": (-(lo + ts) / 2, 0.0, ts / 2, so / 2),
                "right": ((lo + ts) / 2, 0.0, ts / 2, so / 2),
            }
            for side, (cu, cv, hu, hv) in fills.items():
                out.append((f"wall_{w.name}_fill_{side}", along(cu, cv), [hx, hu, hv], q, _WALL))

    def wall(name: str, y: tuple[float, float], z: tuple[float, float]) -> Box:
        centre = [0.0, (y[0] + y[1]) / 2, (z[0] + z[1]) / 2]
        return name, centre, [hx, (y[1] - y[0]) / 2, (z[1] - z[0]) / 2], [1.0, 0, 0, 0], _WALL

    y = WALL_Y[0]
    for k, (y0, y1, z0, z1) in enumerate(holes):
        if y0 <= y or y1 >= WALL_Y[1] or z0 <= 0 or z1 >= WALL_HEIGHT:
            raise ValueError("windows must lie inside the wall and must not overlap along y")
        out.append(wall(f"wall_{k}_side", (y, y0), (0.0, WALL_HEIGHT)))
        out.append(wall(f"wall_{k}_below", (y0, y1), (0.0, z0)))
        out.append(wall(f"wall_{k}_above", (y0, y1), (z1, WALL_HEIGHT)))
        y = y1
    out.append(wall("wall_end", (y, WALL_Y[1]), (0.0, WALL_HEIGHT)))
    return out


def build_mjcf(windows: Sequence[Window] = ()) -> str:
    """The MJCF of the Firefly in the flight room, with a wall when ``windows`` are given.

    Vehicle geoms collide with the floor, the wall and the frames (and nothing else);
    markers (hover target, waypoint) are mocap bodies without collisions.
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

    for name, pos, size, quat, kind in _wall_boxes(windows):
        rgba = [0.95, 0.55, 0.1, 1] if kind == _FRAME else [0.8, 0.8, 0.76, 1]
        world.add(
            "geom", name=name, type="box", pos=pos, size=size, quat=quat, rgba=rgba,
            contype=0, conaffinity=1,
        )  # fmt: skip

    root.sensor.add("framepos", name="mocap_position", objtype="site", objname="mocap")
    root.sensor.add("framequat", name="mocap_quat", objtype="site", objname="mocap")
    root.sensor.add("gyro", name="gyro", site="imu")
    return root.to_xml_string()


# -- envs -----------------------------------------------------------------------------------
class HexrotorEnv(RobotEnv):
    """The AscTec Firefly hexrotor (thesis Paper I); base of the hexrotor task envs.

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

    ## Observation space (every task starts with these blocks)
    | block | unit | frame | description |
    |---|---|---|---|
    | ``position`` | m | world | motion-capture position of the body origin |
    | ``quat`` | - | world<-body | motion-capture attitude (w, x, y, z), normalised |
    | ``gyro`` | rad/s | body | onboard gyro |
    | ``time`` | s | | time since the episode started |

    The motion-capture frame (position and attitude together) arrives at 100 Hz over the
    wireless link: it is delayed by a latency drawn per episode, noisy, and now and then
    lost (the last frame is then repeated). The gyro samples at 200 Hz with white noise
    and a random-walk bias. Task blocks follow; ``obs_layout`` names them all.

    ## Starting state
    At rest, level, at the task's start pose, with the rotors already at the nominal hover
    speed (the hardware starts as if it had been hovering before ``t = 0``).

    ## Episode end and ``info``
    Touching the floor, the wall or a window frame (MuJoCo contacts of the vehicle,
    checked after every control step), or leaving the flight room (x, y in +-4 m, z below
    3.5 m) terminates the episode; it is truncated at the task's ``duration`` (also the
    registered step limit). Every step's ``info`` has the ``reward_*`` terms,
    ``position_error`` [m] (to the task's reference point), ``energy`` [J] (rotor shaft
    work since reset, ``k_m k_n sum w^3`` integrated at physics rate), ``contact``
    (``""``, ``"floor"``, ``"wall"`` or ``"frame"``) and ``true_state`` (position,
    quat, velocity (world), angular_velocity (body), rotor_speed, wind_force). The last
    step (terminated or truncated) adds ``is_success``, ``failure`` (``""``
    on success, else ``"collision:wall"``, ``"collision:frame"``, ``"crash:floor"``,
    ``"out_of_bounds"``, ``"diverged"`` or the task's own reason) and ``outcome``, a
    dict of episode metrics (``is_success`` and its older name ``success``, ``failure``,
    ``duration``, ``position_rms``, ``energy``, ``collisions`` and the task's metrics).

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
    """

    robot = "hexrotor"
    action_modes: ClassVar[tuple[str, ...]] = ("rotor_speed",)
    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": CONTROL_HZ}
    task_blocks: ClassVar[list[tuple]] = []
    # What a variant with other sensors changes: the head of the observation, the policy
    # rate, the model (``_build_xml``) and the sensor channels (``_sensor_blocks``).
    head_blocks: ClassVar[list[tuple]] = MOCAP_HEAD_BLOCKS
    control_hz: ClassVar[int] = CONTROL_HZ

    def __init__(
        self,
        *,
        profile: str | dict[str, Any] | HardwareProfile,
        action_mode: str,
        action_units: str = "normalized",
        duration: float,
        effort_weight: float,
        crash_penalty: float,
        windows: Sequence[Window] = (),
        camera: str = "arena",
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
    ) -> None:
        if not (duration > 0 and math.isfinite(duration)):
            raise ValueError(f"duration must be a finite time > 0 s, got {duration!r}")
        self.duration = self.episode_seconds = float(duration)
        self.effort_weight, self.crash_penalty = float(effort_weight), float(crash_penalty)
        self.windows = tuple(windows)
        self.obs_layout = ObsLayout(self.head_blocks + self.task_blocks)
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
            render_mode=render_mode,
            width=width,
            height=height,
            camera=camera,
        )
        self._obs = np.zeros(self.obs_layout.size)
        self.observe_channels(self._obs, self._sensor_blocks())
        m, d = self.model, self.data
        self._body = self._body_id("firefly")
        # Views into mjData, taken once: attribute access builds a new view each time.
        self._xpos, self._xquat, self._xmat = (
            d.xpos[self._body],
            d.xquat[self._body],
            d.xmat[self._body],
        )
        self._qpos, self._qvel, self._mocap_pos, self._mocap_quat = (
            d.qpos,
            d.qvel,
            d.mocap_pos,
            d.mocap_quat,
        )
        self._marker = int(m.body_mocapid[self._body_id("target")])
        names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or "" for g in range(m.ngeom)]
        kinds = {"floor": _FLOOR, "wall": _WALL, "frame": _FRAME}
        self._geom_kind = np.array([kinds.get(n.split("_")[0], 0) for n in names])
        self._energy_gain = K_M * K_N * self.physics_dt
        self._hover = np.full(6, HOVER_SPEED)
        names = self.obs_layout.names()
        self._quat_obs = self._obs[self.obs_layout["quat"].slice] if "quat" in names else None
        self._time_obs = self.obs_layout["time"].start
        self._prev = np.zeros(3)
        self._prev_z = np.zeros(3)
        self._reference = np.zeros(3)
        self._failure = ""
        self._failed_now = False

    # -- hardware -----------------------------------------------------------------------
    def _initial_actuation(self) -> tuple[np.ndarray, np.ndarray]:
        command = np.zeros((6, 3))
        command[:, 2] = HOVER_SPEED
        return command, self._hover.copy()

    def _action_map(self) -> list[int]:
        return [3 * i + 2 for i in range(6)]  # rotor speed commands are the actuator inputs

    # -- the loop -----------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed, options=options)
        self._prev[:] = self._xpos
        self._prev_z[:] = self._xmat[2::3]
        return self._observation().astype(np.float32), {
            "true_state": self._true_state(),
            "randomized": dict(self.randomized),
        }

    def _step_info(self, info: dict[str, Any], terminated: bool, truncated: bool) -> None:
        info["position_error"] = self._position_error
        info["energy"] = self._energy
        info["contact"] = self._contact
        self._task_info(info)
        if terminated or truncated:
            if info.get("diverged") and not self._failure:
                self._failure = "diverged"
            self._report_outcome(info, self._outcome())

    def _reset_task(self, rng: np.random.Generator, options: dict[str, Any]) -> None:
        self._failure, self._contact, self._position_error = "", "", 0.0
        self._energy, self._err_sq, self._err_n, self._collisions = 0.0, 0.0, 0, 0
        start, yaw = self._draw_task(rng, options)
        start = np.asarray(options.get("start_position", start), dtype=np.float64)
        q = euler_to_quat(0.0, 0.0, float(options.get("start_yaw", yaw)))
        self._qpos[0:3], self._qpos[3:7], self._qvel[:] = start, q, 0.0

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

    def _observation(self) -> np.ndarray:
        q = self._quat_obs
        if q is not None:
            q /= math.sqrt(float(q @ q))  # the noisy quaternion, back on the unit sphere
        self._obs[self._time_obs] = self._steps * self.physics_dt
        return self._obs.copy()

    def _reward_terms(self, action: np.ndarray) -> dict[str, float]:
        self._failed_now = False
        self._update()
        terms = self._task_rewards()
        effort = (action - HOVER_SPEED) / MAX_SPEED
        terms["reward_effort"] = -self.effort_weight * float(effort @ effort) / 6 * self.dt
        terms["reward_crash"] = -self.crash_penalty if self._failed_now else 0.0
        return terms

    def _update(self) -> None:
        """Reads the new state: energy, contacts, bounds, the task, the tracking error."""
        w = self.applied
        self._energy += self._energy_gain * float((w * w * w).sum())
        self._contact = ""
        if self.data.ncon:
            kind = int(self._geom_kind[self.data.contact.geom].max())
            if kind:
                self._contact = ("", "floor", "wall", "frame")[kind]
                self._collisions += not self._failure
                self._fail(FAILURE_OF_CONTACT[kind])
        p = self._xpos
        x, y, z = p.tolist()
        (x0, x1), (y0, y1), (_, z1) = ARENA
        if not (x0 < x < x1 and y0 < y < y1 and z < z1):
            self._fail("out_of_bounds")
        self._task_update()
        d = p - self._reference
        self._position_error = err = math.sqrt(float(d @ d))
        self._err_sq += err * err
        self._err_n += 1
        self._prev[:] = p
        self._prev_z[:] = self._xmat[2::3]

    def _fail(self, reason: str) -> None:
        if not self._failure:
            self._failure, self._failed_now = reason, True

    def _terminated(self) -> bool:
        return bool(self._failure)

    def _true_state(self) -> dict[str, Any]:
        return {
            "position": self._xpos.copy(),
            "quat": self._xquat.copy(),
            "velocity": self._qvel[0:3].copy(),
            "angular_velocity": self._qvel[3:6].copy(),
            "rotor_speed": self.applied[-1].copy(),
            "wind_force": self._base_wrench[self._body, :3].copy(),
        }

    def _outcome(self) -> dict[str, Any]:
        out = {
            "success": False,
            "failure": self._failure,
            "duration": self._steps * self.physics_dt,
            "position_rms": math.sqrt(self._err_sq / max(self._err_n, 1)),
            "energy": self._energy,
            "collisions": self._collisions,
        }
        out.update(self._task_metrics())
        if not out["failure"]:
            out["failure"] = self._task_failure(out)
        out["success"] = out["is_success"] = not out["failure"]  # "success": the older name
        return out

    # -- hooks of the tasks -------------------------------------------------------------
    def _draw_task(self, rng: np.random.Generator, options: dict[str, Any]) -> tuple[Any, float]:
        """Draws the task, writes its observation blocks; returns the start (position, yaw)."""
        raise NotImplementedError

    def _task_update(self) -> None:
        """Per-step task bookkeeping after physics (crossings, waypoint errors)."""

    def _task_rewards(self) -> dict[str, float]:
        raise NotImplementedError

    def _task_info(self, info: dict[str, Any]) -> None:
        """Adds the task's per-step entries to ``info``."""

    def _task_metrics(self) -> dict[str, Any]:
        return {}

    def _task_failure(self, outcome: dict[str, Any]) -> str:
        """Why an episode that neither crashed nor collided failed, ``""`` if it succeeded."""
        return ""

    def _write_block(self, name: str, value: Any) -> None:
        self._obs[self.obs_layout[name].slice] = value

    def _show_marker(self, position: np.ndarray, quat: np.ndarray) -> None:
        self._mocap_pos[self._marker], self._mocap_quat[self._marker] = position, quat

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


class HexrotorHoverEnv(HexrotorEnv):
    """Hold a pose with the Firefly hexrotor under wind gusts.

    ## Description
    A target position and heading are drawn per episode; the vehicle starts at rest
    near them and should hold them against the profile's gusts (``nominal``: 0.3 N,
    2 s correlation; ``harsh``: a 0.5 N mean wind and 1 N gusts). See ``HexrotorEnv``
    for the vehicle, actions, hardware and common observations.

    ## Task blocks of the observation
    | block | unit | frame | description |
    |---|---|---|---|
    | ``target_position`` | m | world | position to hold |
    | ``target_quat`` | - | world<-body | attitude to hold (level, target heading) |

    ## Rewards
    ``reward = reward_alive + reward_position + reward_attitude + reward_rate +
    reward_effort + reward_crash`` with ``reward_alive = alive_weight dt`` while flying,
    ``reward_position = position_weight (tolerance(d, 0, 1 m) +
    tolerance(d, 0, success_rms)) / 2 dt`` for the distance ``d = |p - p*|``
    (``nocgym.sim.rewards.tolerance``: 1 at ``d = 0``, a Gaussian that is 0.1 one margin
    out; the first term pulls from a metre away, the second pays for the success radius),
    ``reward_attitude = -attitude_weight angle(q, q*)^2 dt``, ``reward_rate =
    -rate_weight |omega|^2 dt``, ``reward_effort = -effort_weight mean(((w - w_hover) /
    838)^2) dt`` (commands w) and ``reward_crash = -crash_penalty`` on the step that ends
    the episode by a failure; p, q, omega are the true state. The alive and position
    terms are positive while the vehicle flies, so that a crash, which ends the episode,
    forfeits the rest of it on top of its penalty: failing never pays, and flying longer
    pays even far from the target (what a policy learns first).

    ## Starting state
    Target position uniform in x, y in [-0.5, 0.5] m, z in [0.8, 1.5] m, heading
    uniform; start at rest within ``start_offset`` m (per axis) and ``start_yaw_offset``
    rad of it. ``reset(options=...)`` accepts ``target_position``, ``target_yaw``,
    ``start_position`` and ``start_yaw``.

    ## Episode end
    See ``HexrotorEnv``; ``duration`` 10 s. Success: no failure and ``position_rms``
    (true position to target, over all steps) at most ``success_rms``; otherwise
    ``failure = "tracking_error"``.

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | ``profile`` | ``"nominal"`` | hardware preset name, table or ``HardwareProfile`` |
    | ``action_mode`` | ``"rotor_speed"`` | the only mode |
    | ``action_units`` | ``"normalized"`` | or ``"physical"`` (see the action space) |
    | ``duration`` | ``10.0`` | episode length [s] |
    | ``start_offset`` | ``0.1`` | largest start offset per axis [m] |
    | ``start_yaw_offset`` | ``0.2`` | largest start heading offset [rad] |
    | ``alive_weight`` | ``1.0`` | [1/s] |
    | ``position_weight`` | ``1.0`` | [1/s] |
    | ``attitude_weight`` | ``0.1`` | [1/rad^2 s] |
    | ``rate_weight`` | ``0.01`` | [s/rad^2] |
    | ``effort_weight`` | ``0.05`` | [1/s] |
    | ``crash_penalty`` | ``10.0`` | |
    | ``success_rms`` | ``0.1`` | [m] |
    | ``render_mode`` | ``None`` | ``"rgb_array"``: camera ``hover`` |
    """

    task_blocks: ClassVar[list[tuple]] = [
        ("target_position", 3, "m", "world", "position to hold"),
        ("target_quat", 4, "-", "world<-body", "attitude to hold (w, x, y, z)"),
    ]

    def __init__(
        self,
        profile: str | dict[str, Any] | HardwareProfile = "nominal",
        action_mode: str = "rotor_speed",
        action_units: str = "normalized",
        duration: float = HOVER_SECONDS,
        start_offset: float = 0.1,
        start_yaw_offset: float = 0.2,
        alive_weight: float = 1.0,
        position_weight: float = 1.0,
        attitude_weight: float = 0.1,
        rate_weight: float = 0.01,
        effort_weight: float = 0.05,
        crash_penalty: float = 10.0,
        success_rms: float = 0.1,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
    ) -> None:
        if start_offset < 0 or start_yaw_offset < 0:
            raise ValueError("start_offset and start_yaw_offset must be >= 0")
        self.start_offset, self.start_yaw_offset = start_offset, start_yaw_offset
        self.alive_weight = alive_weight
        self.position_weight, self.attitude_weight = position_weight, attitude_weight
        self.rate_weight, self.success_rms = rate_weight, success_rms
        self.target_position, self.target_quat = np.zeros(3), np.array([1.0, 0, 0, 0])
        super().__init__(
            profile=profile,
            action_mode=action_mode,
            action_units=action_units,
            duration=duration,
            effort_weight=effort_weight,
            crash_penalty=crash_penalty,
            camera="hover",
            render_mode=render_mode,
            width=width,
            height=height,
        )

    def _draw_task(self, rng: np.random.Generator, options: dict[str, Any]) -> tuple[Any, float]:
        p = rng.uniform([-0.5, -0.5, 0.8], [0.5, 0.5, 1.5])
        yaw = rng.uniform(-math.pi, math.pi)
        start = rng.uniform(-self.start_offset, self.start_offset, 3)
        dyaw = rng.uniform(-self.start_yaw_offset, self.start_yaw_offset)
        p = np.asarray(options.get("target_position", p), dtype=np.float64)
        yaw = float(options.get("target_yaw", yaw))
        self.target_position, self.target_quat = p.copy(), euler_to_quat(0.0, 0.0, yaw)
        self._reference = self.target_position
        self._write_block("target_position", p)
        self._write_block("target_quat", self.target_quat)
        self._show_marker(p, self.target_quat)
        return p + start, yaw + dyaw

    def _task_rewards(self) -> dict[str, float]:
        e = self._xpos - self.target_position
        w = self._qvel[3:6]
        angle = quat_angle(self._xquat, self.target_quat)
        dt = self.dt
        d = math.sqrt(float(e @ e))
        # Positive while flying, so that a crash forfeits the rest of the episode: a coarse
        # term that pulls from a metre away, a fine one for the success radius.
        near = tolerance(d, 0.0, POSITION_MARGIN) + tolerance(d, 0.0, self.success_rms)
        return {
            "reward_alive": self.alive_weight * dt,
            "reward_position": self.position_weight * 0.5 * near * dt,
            "reward_attitude": -self.attitude_weight * angle * angle * dt,
            "reward_rate": -self.rate_weight * float(w @ w) * dt,
        }

    def _task_failure(self, outcome: dict[str, Any]) -> str:
        return "" if outcome["position_rms"] <= self.success_rms else "tracking_error"


class HexrotorGoToEnv(HexrotorEnv):
    """Reach a full-state waypoint at a given time with the Firefly hexrotor.

    ## Description
    A 13-DoF waypoint (time, position, attitude, linear and angular velocity), the kind
    the thesis's planner sends (Paper I), is drawn per episode; the vehicle should pass
    through that state at that time, then keep flying safely until the episode ends.
    See ``HexrotorEnv`` for the vehicle, actions, hardware and common observations.

    ## Task blocks of the observation
    | block | unit | frame | description |
    |---|---|---|---|
    | ``waypoint_position`` | m | world | position at the waypoint |
    | ``waypoint_quat`` | - | world<-body | attitude at the waypoint (w, x, y, z) |
    | ``waypoint_velocity`` | m/s | world | linear velocity at the waypoint |
    | ``waypoint_angular_velocity`` | rad/s | body | angular velocity at the waypoint |
    | ``waypoint_time`` | s | | time of the waypoint (compare with ``time``) |

    ## Rewards
    ``reward = reward_waypoint + reward_effort + reward_crash``; the waypoint term is the
    thesis's Gaussian-in-time waypoint cost (eq. 3.5), ``reward_waypoint = -g(t)
    (position_weight |dp|^2 + attitude_weight angle^2 + velocity_weight |dv|^2 +
    rate_weight |domega|^2) dt`` with ``g(t) = N(t; waypoint_time, time_sigma^2)`` (unit
    area), errors of the true state to the waypoint. Effort and crash terms as in
    ``HexrotorHoverEnv``.

    ## Starting state
    At rest at x, y in [-0.5, 0.5] m, z in [0.8, 1.3] m, random heading. The waypoint
    lies ``waypoint_distance`` m away horizontally (random direction) and up to 0.4 m
    higher or lower (z kept in [0.5, 2]); its heading is random, its roll and pitch
    within ``max_tilt``, its velocity horizontal with speed up to ``max_speed``, its
    angular velocity zero; its time is drawn from ``waypoint_time`` on the control grid.

    ## Episode end
    See ``HexrotorEnv``; ``duration`` 4 s. At the waypoint time ``info["waypoint"]``
    holds the errors (``position_error`` m, ``attitude_error`` rad, ``velocity_error``
    m/s, ``angular_velocity_error`` rad/s), also in ``outcome``. Success: no failure and
    errors within ``tolerance`` (position m, attitude rad, velocity m/s); otherwise
    ``failure = "missed_waypoint"``.

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | ``profile`` | ``"nominal"`` | hardware preset name, table or ``HardwareProfile`` |
    | ``duration`` | ``4.0`` | episode length [s] |
    | ``waypoint_time`` | ``(2.0, 3.0)`` | range of the waypoint time [s] |
    | ``waypoint_distance`` | ``(0.5, 1.5)`` | range of the horizontal distance [m] |
    | ``max_speed`` | ``1.0`` | largest waypoint speed [m/s] |
    | ``max_tilt`` | ``0.0`` | largest waypoint roll and pitch [rad] |
    | ``time_sigma`` | ``0.1`` | width of the waypoint's time window [s] |
    | ``position_weight`` ... ``rate_weight`` | ``1.0, 0.3, 0.1, 0.01`` | waypoint weights |
    | ``tolerance`` | ``(0.1, 0.17, 0.3)`` | success limits |
    | ``effort_weight``, ``crash_penalty`` | ``0.05``, ``10.0`` | as in Hover |
    | ``render_mode`` | ``None`` | ``"rgb_array"``: camera ``arena`` |
    """

    task_blocks: ClassVar[list[tuple]] = [
        ("waypoint_position", 3, "m", "world", "position at the waypoint"),
        ("waypoint_quat", 4, "-", "world<-body", "attitude at the waypoint (w, x, y, z)"),
        ("waypoint_velocity", 3, "m/s", "world", "linear velocity at the waypoint"),
        ("waypoint_angular_velocity", 3, "rad/s", "body", "angular velocity at the waypoint"),
        ("waypoint_time", 1, "s", "", "time of the waypoint since the episode started"),
    ]

    def __init__(
        self,
        profile: str | dict[str, Any] | HardwareProfile = "nominal",
        action_mode: str = "rotor_speed",
        action_units: str = "normalized",
        duration: float = GOTO_SECONDS,
        waypoint_time: tuple[float, float] = (2.0, 3.0),
        waypoint_distance: tuple[float, float] = (0.5, 1.5),
        max_speed: float = 1.0,
        max_tilt: float = 0.0,
        time_sigma: float = 0.1,
        position_weight: float = 1.0,
        attitude_weight: float = 0.3,
        velocity_weight: float = 0.1,
        rate_weight: float = 0.01,
        tolerance: tuple[float, float, float] = (0.1, 0.17, 0.3),
        effort_weight: float = 0.05,
        crash_penalty: float = 10.0,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
    ) -> None:
        lo, hi = waypoint_time
        if not 0 < lo <= hi < duration:
            raise ValueError(
                f"waypoint_time {waypoint_time!r} must lie in (0, duration = {duration}) s"
            )
        if not 0 <= waypoint_distance[0] <= waypoint_distance[1]:
            raise ValueError(f"waypoint_distance {waypoint_distance!r} must be 0 <= min <= max")
        if not time_sigma > 0:
            raise ValueError(f"time_sigma must be > 0 s, got {time_sigma!r}")
        self.waypoint_time_range, self.waypoint_distance = (lo, hi), waypoint_distance
        self.max_speed, self.max_tilt, self.time_sigma = max_speed, max_tilt, time_sigma
        self.weights = (position_weight, attitude_weight, velocity_weight, rate_weight)
        self.tolerance = tolerance
        self.waypoint: dict[str, Any] = {}
        super().__init__(
            profile=profile,
            action_mode=action_mode,
            action_units=action_units,
            duration=duration,
            effort_weight=effort_weight,
            crash_penalty=crash_penalty,
            camera="arena",
            render_mode=render_mode,
            width=width,
            height=height,
        )

    def _draw_task(self, rng: np.random.Generator, options: dict[str, Any]) -> tuple[Any, float]:
        start = rng.uniform([-0.5, -0.5, 0.8], [0.5, 0.5, 1.3])
        yaw0 = rng.uniform(-math.pi, math.pi)
        heading = rng.uniform(-math.pi, math.pi)
        dist = rng.uniform(*self.waypoint_distance)
        dz = rng.uniform(-0.4, 0.4)
        p = start + np.array([dist * math.cos(heading), dist * math.sin(heading), dz])
        p = np.clip(p, [-2.0, -2.0, 0.5], [2.0, 2.0, 2.0])
        yaw = rng.uniform(-math.pi, math.pi)
        roll, pitch = rng.uniform(-self.max_tilt, self.max_tilt, 2)
        course = rng.uniform(-math.pi, math.pi)
        v = rng.uniform(0.0, self.max_speed) * np.array([math.cos(course), math.sin(course), 0.0])
        t = round(rng.uniform(*self.waypoint_time_range) / self.dt) * self.dt
        self.waypoint = {
            "position": p,
            "quat": euler_to_quat(roll, pitch, yaw),
            "velocity": v,
            "angular_velocity": np.zeros(3),
            "time": t,
        }
        self._waypoint_step = round(t / self.physics_dt)
        self._reached: dict[str, float] = {}
        self._reference = p
        for key, value in self.waypoint.items():
            self._write_block(f"waypoint_{key}", value)
        self._show_marker(p, self.waypoint["quat"])
        self._norm = 1.0 / (self.time_sigma * math.sqrt(2 * math.pi))
        return start, yaw0

    def _errors(self) -> tuple[float, float, float, float]:
        w = self.waypoint
        dp = self._xpos - w["position"]
        dv = self._qvel[0:3] - w["velocity"]
        dw = self._qvel[3:6] - w["angular_velocity"]
        return (
            math.sqrt(float(dp @ dp)),
            quat_angle(self._xquat, w["quat"]),
            math.sqrt(float(dv @ dv)),
            math.sqrt(float(dw @ dw)),
        )

    def _task_update(self) -> None:
        if self._steps == self._waypoint_step:
            keys = ("position_error", "attitude_error", "velocity_error", "angular_velocity_error")
            self._reached = dict(zip(keys, self._errors(), strict=True))

    def _task_rewards(self) -> dict[str, float]:
        s = (self._steps * self.physics_dt - self.waypoint["time"]) / self.time_sigma
        g = self._norm * math.exp(-0.5 * s * s)
        if g < 1e-9:  # outside the waypoint's time window
            return {"reward_waypoint": 0.0}
        e = self._errors()
        cost = sum(k * x * x for k, x in zip(self.weights, e, strict=True))
        return {"reward_waypoint": -g * cost * self.dt}

    def _task_info(self, info: dict[str, Any]) -> None:
        if self._steps == self._waypoint_step and self._reached:
            info["waypoint"] = dict(self._reached)

    def _task_metrics(self) -> dict[str, Any]:
        return {"waypoint": dict(self._reached)}

    def _task_failure(self, outcome: dict[str, Any]) -> str:
        r = self._reached
        if not r:
            return "timeout"
        tp, ta, tv = self.tolerance
        ok = r["position_error"] <= tp and r["attitude_error"] <= ta and r["velocity_error"] <= tv
        return "" if ok else "missed_waypoint"


class HexrotorWindowEnv(HexrotorEnv):
    """Fly the Firefly hexrotor through a window in a wall (thesis Paper I, Fig. 3.6).

    ## Description
    The wall is the plane x = 0 (0.04 m thick, y in [-3.4, 1.0] m, 2 m high). The
    default window is the thesis's tilted one: 0.85 x 0.4 m, long side rolled by -30 deg
    about x, centred at (0, -1.87, 0.83) m, inside a 0.04 m frame; the vehicle (0.64 x
    0.2 m with its markers) fits only when rolled with it. ``window="left"`` takes the
    horizontal 1.0 x 0.6 m window of the two-window task instead. The vehicle starts
    1.6-2 m in front of the wall and should pass through the window at ``pass_time``.
    See ``HexrotorEnv`` for the vehicle, actions, hardware and common observations.

    ## Task blocks of the observation
    | block | unit | frame | description |
    |---|---|---|---|
    | ``window_position`` | m | world | centre of the window |
    | ``window_quat`` | - | world<-window | orientation: long side along its y axis |
    | ``window_size`` | m | window | long and short side of the opening |
    | ``pass_time`` | s | | desired time of the pass (compare with ``time``) |

    ## Pass metrics
    When the vehicle's centre crosses the wall plane (interpolated between control
    steps), ``info["pass"]`` reports ``window`` (name, or ``None`` outside every
    opening), ``time``, ``time_error`` (to ``pass_time``) [s], ``position`` [m],
    ``offset`` (u, v) from the window centre along its long and short sides [m],
    ``offset_error`` (its norm) [m], ``roll`` (angle of the rotor plane in the wall
    plane, same convention as the window roll) and ``roll_error`` [rad], and ``speed``
    [m/s]; ``outcome["pass"]`` repeats it.

    ## Rewards
    ``reward = reward_progress + reward_pass + reward_precision + reward_effort +
    reward_crash``: ``reward_progress = progress_weight (d_prev - d)`` with d the
    distance to the window centre until the pass; ``reward_pass = pass_bonus`` and
    ``reward_precision = precision_bonus exp(-((offset_error / 0.1)^2 + (roll_error /
    0.17)^2 + (time_error / 0.25)^2) / 2)`` on the step of a clean pass through the
    target window; effort and crash terms as in ``HexrotorHoverEnv``.

    ## Starting state
    At rest, 1.6-2 m in front of the wall (x), within 0.3 m of the window centre in y,
    z in [0.6, 1.1] m, heading within 0.1 rad of +x. ``reset(options=...)`` accepts
    ``start_position`` and ``start_yaw``.

    ## Episode end
    See ``HexrotorEnv``; also ends with ``failure = "missed_window"`` when the vehicle
    crosses the wall plane outside the target window (through another window, or around
    the wall). ``duration`` 3.5 s. Success: a pass through the target window and no
    failure until the end; ``failure = "timeout"`` if the vehicle never crossed.

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | ``profile`` | ``"nominal"`` | hardware preset name, table or ``HardwareProfile`` |
    | ``window`` | ``"right"`` | ``"right"`` (tilted, thesis) or ``"left"`` (horizontal) |
    | ``windows`` | ``None`` | own ``Window`` tuple instead, the first one the target |
    | ``pass_time`` | ``2.0`` | desired time of the pass [s] |
    | ``duration`` | ``3.5`` | episode length [s] |
    | ``progress_weight`` | ``1.0`` | [1/m] |
    | ``pass_bonus``, ``precision_bonus`` | ``5.0``, ``5.0`` | |
    | ``effort_weight``, ``crash_penalty`` | ``0.05``, ``10.0`` | as in Hover |
    | ``render_mode`` | ``None`` | ``"rgb_array"``: camera ``window`` |
    """

    task_blocks: ClassVar[list[tuple]] = [
        ("window_position", 3, "m", "world", "centre of the target window"),
        ("window_quat", 4, "-", "world<-window", "orientation of the target window"),
        ("window_size", 2, "m", "window", "long and short side of the opening"),
        ("pass_time", 1, "s", "", "desired time of the pass since the episode started"),
    ]

    def __init__(
        self,
        profile: str | dict[str, Any] | HardwareProfile = "nominal",
        action_mode: str = "rotor_speed",
        action_units: str = "normalized",
        window: str = "right",
        pass_time: float = 2.0,
        duration: float = WINDOW_SECONDS,
        progress_weight: float = 1.0,
        pass_bonus: float = 5.0,
        precision_bonus: float = 5.0,
        effort_weight: float = 0.05,
        crash_penalty: float = 10.0,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        *,
        windows: Sequence[Window] | None = None,
    ) -> None:
        if windows is None:
            if window not in WINDOWS:
                raise ValueError(f"unknown window {window!r}; use one of {sorted(WINDOWS)}")
            windows = (WINDOWS[window],)
        if not 0 < pass_time < duration:
            raise ValueError(f"pass_time must lie in (0, duration = {duration}) s")
        self.pass_time = float(pass_time)
        self.progress_weight, self.pass_bonus = progress_weight, pass_bonus
        self.precision_bonus = precision_bonus
        self.target = windows[0]
        self.passed: dict[str, Any] = {}
        super().__init__(
            profile=profile,
            action_mode=action_mode,
            action_units=action_units,
            duration=duration,
            effort_weight=effort_weight,
            crash_penalty=crash_penalty,
            windows=windows,
            camera="window",
            render_mode=render_mode,
            width=width,
            height=height,
        )
        self._wall_x = self.windows[0].centre[0]

    def _start(self, rng: np.random.Generator, centre_y: float) -> tuple[np.ndarray, float]:
        x = self._wall_x - rng.uniform(1.6, 2.0)
        start = np.array([x, centre_y + rng.uniform(-0.3, 0.3), rng.uniform(0.6, 1.1)])
        return start, rng.uniform(-0.1, 0.1)

    def _draw_task(self, rng: np.random.Generator, options: dict[str, Any]) -> tuple[Any, float]:
        self.passed, self._new_pass = {}, False
        self._set_target(self.target)
        self._write_block("pass_time", self.pass_time)
        return self._start(rng, self.target.centre[1])

    def _set_target(self, window: Window) -> None:
        self.target = window
        self._reference = np.array(window.centre)
        self._write_block("window_position", window.centre)
        self._write_block("window_quat", window.quat)
        self._write_block("window_size", window.size)

    def _task_update(self) -> None:
        self._new_pass = False
        x0, x1 = float(self._prev[0]), float(self._xpos[0])
        if self.passed or not x0 < self._wall_x <= x1:
            return
        lam = (self._wall_x - x0) / (x1 - x0)
        p = self._prev + lam * (self._xpos - self._prev)
        n = self._prev_z + lam * (self._xmat[2::3] - self._prev_z)
        roll = math.atan2(-float(n[1]), float(n[2]))  # rotor plane's line in the wall plane
        t = (self._steps - self.decimation * (1.0 - lam)) * self.physics_dt
        inside = next((w for w in self.windows if w.contains(p)), None)
        u, v = self.target.offset(p)
        self.passed = {
            "window": None if inside is None else inside.name,
            "time": t,
            "time_error": t - self.pass_time,
            "position": p.tolist(),
            "offset": (u, v),
            "offset_error": math.hypot(u, v),
            "roll": roll,
            "roll_error": (roll - self.target.roll + math.pi / 2) % math.pi - math.pi / 2,
            "speed": math.sqrt(float(self._qvel[0:3] @ self._qvel[0:3])),
        }
        self._new_pass = True
        if inside is not self.target:
            self._fail("missed_window")

    def _task_rewards(self) -> dict[str, float]:
        terms = {"reward_progress": 0.0, "reward_pass": 0.0, "reward_precision": 0.0}
        d = self._position_error  # to the window centre
        if not self.passed or self._new_pass:
            terms["reward_progress"] = self.progress_weight * (self._prev_distance - d)
        self._prev_distance = d
        if self._new_pass and not self._failure:
            r = self.passed
            z = (
                (r["offset_error"] / 0.1) ** 2
                + (r["roll_error"] / 0.17) ** 2
                + (r["time_error"] / 0.25) ** 2
            )
            terms["reward_pass"] = self.pass_bonus
            terms["reward_precision"] = self.precision_bonus * math.exp(-0.5 * z)
        return terms

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        out = super().reset(seed=seed, options=options)
        self._prev_distance = math.dist(self._xpos, self._reference)
        return out

    def _task_info(self, info: dict[str, Any]) -> None:
        if self._new_pass:
            info["pass"] = dict(self.passed)

    def _task_metrics(self) -> dict[str, Any]:
        return {"target": self.target.name, "pass": dict(self.passed)}

    def _task_failure(self, outcome: dict[str, Any]) -> str:
        return "" if self.passed else "timeout"


class HexrotorTwoWindowEnv(HexrotorWindowEnv):
    """Fly through one of two windows; the target switches mid-flight (thesis Fig. 3.5).

    ## Description
    The wall of ``HexrotorWindowEnv`` with two windows side by side: ``left``
    (horizontal, 1.0 x 0.6 m, centre (0, -0.47, 0.83) m) and ``right`` (the tilted 0.85 x
    0.4 m window at (0, -1.87, 0.83) m). A target window is drawn; at a random
    ``switch_time`` it becomes the other one, as in the thesis's replanning experiment.
    The target blocks of the observation always describe the active target.

    ## Task blocks of the observation
    Those of ``HexrotorWindowEnv`` (for the active target), then
    | block | unit | frame | description |
    |---|---|---|---|
    | ``target_index`` | - | | active target: 0 left, 1 right |

    ## Rewards, pass metrics, episode end
    As in ``HexrotorWindowEnv`` for the active target; crossing through the other
    window is ``failure = "missed_window"``. ``outcome`` adds ``switch_time`` and
    ``initial_target``. ``duration`` 4 s.

    ## Starting state
    At rest, 1.6-2 m in front of the wall, within 0.3 m (y) of the point between the
    windows. ``reset(options=...)`` also accepts ``target`` (``"left"``/``"right"`` or
    0/1, the initial target) and ``switch_time`` [s] (``math.inf``: no switch).

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | ``pass_time`` | ``2.5`` | desired time of the pass [s] |
    | ``duration`` | ``4.0`` | episode length [s] |
    | ``switch_time`` | ``(0.5, 1.2)`` | range of the switch time [s] |
    | others | | as in ``HexrotorWindowEnv`` |
    """

    task_blocks: ClassVar[list[tuple]] = [
        *HexrotorWindowEnv.task_blocks,
        ("target_index", 1, "-", "", "active target window: 0 left, 1 right"),
    ]
    targets = (HORIZONTAL_WINDOW, TILTED_WINDOW)

    def __init__(
        self,
        profile: str | dict[str, Any] | HardwareProfile = "nominal",
        action_mode: str = "rotor_speed",
        action_units: str = "normalized",
        pass_time: float = 2.5,
        duration: float = TWO_WINDOW_SECONDS,
        switch_time: tuple[float, float] = (0.5, 1.2),
        progress_weight: float = 1.0,
        pass_bonus: float = 5.0,
        precision_bonus: float = 5.0,
        effort_weight: float = 0.05,
        crash_penalty: float = 10.0,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
    ) -> None:
        if not 0 <= switch_time[0] <= switch_time[1]:
            raise ValueError(f"switch_time {switch_time!r} must be 0 <= min <= max")
        self.switch_range = switch_time
        self.switch_time = math.inf
        self.initial_target = 0
        super().__init__(
            profile=profile,
            action_mode=action_mode,
            action_units=action_units,
            pass_time=pass_time,
            duration=duration,
            progress_weight=progress_weight,
            pass_bonus=pass_bonus,
            precision_bonus=precision_bonus,
            effort_weight=effort_weight,
            crash_penalty=crash_penalty,
            render_mode=render_mode,
            width=width,
            height=height,
            windows=self.targets,
        )

    def _draw_task(self, rng: np.random.Generator, options: dict[str, Any]) -> tuple[Any, float]:
        index = int(rng.integers(2))
        switch = rng.uniform(*self.switch_range)
        target = options.get("target", index)
        names = [w.name for w in self.targets]
        index = names.index(target) if isinstance(target, str) else int(target)
        self.switch_time = float(options.get("switch_time", switch))
        self.initial_target = index
        self._switch_step = (
            round(self.switch_time / self.physics_dt) if math.isfinite(self.switch_time) else -1
        )
        self.passed, self._new_pass = {}, False
        self._select(index)
        self._write_block("pass_time", self.pass_time)
        middle = (self.targets[0].centre[1] + self.targets[1].centre[1]) / 2
        return self._start(rng, middle)

    def _select(self, index: int) -> None:
        self._index = index
        self._set_target(self.targets[index])
        self._write_block("target_index", float(index))

    def _before_physics(self) -> None:
        # Switch so that the observation at the switch time shows the new target.
        if self._steps < self._switch_step <= self._steps + self.decimation:
            self._select(1 - self._index)
            self._prev_distance = math.dist(self._xpos, self._reference)

    def _task_metrics(self) -> dict[str, Any]:
        return {
            **super()._task_metrics(),
            "initial_target": self.targets[self.initial_target].name,
            "switch_time": self.switch_time,
        }


def _steps(seconds: float) -> int:
    return round(seconds * CONTROL_HZ)


REGISTRATIONS = {
    "nocgym/Hexrotor-Hover-v0": Registration(
        "nocgym.envs.hexrotor:HexrotorHoverEnv",
        max_episode_steps=_steps(HOVER_SECONDS),
        tags=("leaderboard", "paper1", "hexrotor"),
        reference="nocgym.controllers.hexrotor:HexrotorCascade",
    ),
    "nocgym/Hexrotor-GoTo-v0": Registration(
        "nocgym.envs.hexrotor:HexrotorGoToEnv",
        max_episode_steps=_steps(GOTO_SECONDS),
        tags=("leaderboard", "paper1", "hexrotor"),
        reference="nocgym.controllers.hexrotor:HexrotorCascade",
    ),
    "nocgym/Hexrotor-Window-v0": Registration(
        "nocgym.envs.hexrotor:HexrotorWindowEnv",
        max_episode_steps=_steps(WINDOW_SECONDS),
        tags=("leaderboard", "paper1", "hexrotor"),
        reference="nocgym.controllers.hexrotor:HexrotorCascade",
    ),
    "nocgym/Hexrotor-TwoWindow-v0": Registration(
        "nocgym.envs.hexrotor:HexrotorTwoWindowEnv",
        max_episode_steps=_steps(TWO_WINDOW_SECONDS),
        tags=("leaderboard", "paper1", "hexrotor"),
        reference="nocgym.controllers.hexrotor:HexrotorCascade",
    ),
}
