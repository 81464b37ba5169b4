"""Fiducial visual-inertial localization (thesis Paper VII): a camera and an IMU among tags.

A sensor rig (a camera and an IMU, like the Skybotix VI-sensor) is carried along smooth
random trajectories through a workspace with AprilTag 36h11 tags. The policy is an
estimator: it reads the IMU samples and the tag detections and outputs the rig's pose and
velocity in the workspace frame, which the reference tag defines. The rig is a free body
moved by a stiff tracking controller (the "carrier"), so MuJoCo's accelerometer and gyro
measure a physically consistent motion.
"""

from __future__ import annotations

import hashlib
import math
import os
from dataclasses import replace
from pathlib import Path
from typing import Any, ClassVar

import mujoco
import numpy as np
from dm_control import mjcf
from scipy.interpolate import CubicSpline

from nocgym.envs.fiducial_tags import (
    LAYOUTS,
    PRINT_SCALE,
    TAG_GROUP,
    CameraModel,
    ModelDetector,
    RenderedDetector,
    TagLayout,
    tag_texture_png,
)
from nocgym.envs.registration import Registration
from nocgym.geometry import cross, matrix_to_quat, so3_exp, so3_log
from nocgym.sim import Actuation, HardwareProfile, ObsLayout, RobotEnv
from nocgym.sim.actions import ActionScaling
from nocgym.sim.scene import add_scene
from nocgym.specs import IMU_HEAD_BLOCKS, FiducialNominalModel
from nocgym.tags import TAG_FAMILY, Detection

PHYSICS_HZ = 1000  # physics and carrier; IMU samples and policy steps at 200 Hz
CONTROL_HZ = 200
GRAVITY = 9.81  # m/s^2
RIG_MASS = 0.3  # kg, camera, IMU and mount
RIG_INERTIA = (4e-4, 4e-4, 4e-4)  # kg m^2
# Camera-IMU extrinsics of the spec sheet: camera 5 cm ahead of the IMU, 4 cm to its
# right, looking along the IMU's x axis (camera x = -y_B, y = -z_B, z = x_B).
CAMERA_POSITION = (0.05, -0.04, 0.0)  # m, in the IMU frame
CAMERA_ROTATION = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # R_BV
MAX_TAGS = 8  # detection slots in the observation

# Camera presets by hardware profile name: the camera has no MuJoCo sensor, so its
# presets sit here, next to the IMU presets of profiles/fiducial.toml.
CAMERA_PRESETS: dict[str, CameraModel] = {
    "ideal": CameraModel(
        pixel_noise=0.0, blur_rate=math.inf, min_tag_pixels=1.0, max_view_angle=89.0
    ),
    "nominal": CameraModel(
        pixel_noise=0.5, blur_rate=3.0, extrinsic_position_error=0.005,
        extrinsic_angle_error=0.005,
    ),
    "harsh": CameraModel(
        pixel_noise=1.0, blur_rate=2.0, min_tag_pixels=20.0, max_view_angle=70.0,
        frame_dropout=0.05, miss_probability=0.05, extrinsic_position_error=0.02,
        extrinsic_angle_error=0.02,
    ),
}  # fmt: skip


# -- trajectories ---------------------------------------------------------------------------
def camera_rotation(heading: float, pitch: float, roll: float) -> np.ndarray:
    """World<-camera rotation (x right, y down, z forward) of a camera whose optical axis
    points along ``heading`` [rad] and ``pitch`` [rad] below the horizon (beyond pi/2:
    looking down and back), turned by ``roll`` about its axis. Smooth in all three."""
    f = np.array([math.cos(heading), math.sin(heading), 0.0])
    right = np.array([math.sin(heading), -math.cos(heading), 0.0])
    down = np.array([0.0, 0.0, -1.0])
    cp, sp = math.cos(pitch), math.sin(pitch)
    z = cp * f + sp * down
    y = cp * down - sp * f
    cr, sr = math.cos(roll), math.sin(roll)
    return np.column_stack([cr * right + sr * y, -sr * right + cr * y, z])


def camera_rotations(heading: np.ndarray, pitch: np.ndarray, roll: np.ndarray) -> np.ndarray:
    """``camera_rotation`` for arrays of angles: (n, 3, 3)."""
    ch, sh = np.cos(heading), np.sin(heading)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cr, sr = np.cos(roll), np.sin(roll)
    zero = np.zeros_like(ch)
    f = np.stack([ch, sh, zero], axis=-1)
    right = np.stack([sh, -ch, zero], axis=-1)
    down = np.stack([zero, zero, zero - 1.0], axis=-1)
    z = cp[:, None] * f + sp[:, None] * down
    y = cp[:, None] * down - sp[:, None] * f
    x_r = cr[:, None] * right + sr[:, None] * y
    y_r = -sr[:, None] * right + cr[:, None] * y
    return np.stack([x_r, y_r, z], axis=-1)


class RigTrajectory:
    """Smooth camera motion: a C2 cubic spline through knots of the camera position and
    of its heading, pitch and roll (``camera_rotation``), at rest at both ends."""

    def __init__(self, times: np.ndarray, positions: np.ndarray, angles: np.ndarray) -> None:
        self.spline = CubicSpline(
            np.asarray(times), np.hstack([positions, angles]), bc_type="clamped"
        )
        self.t_end = float(times[-1])

    def camera_poses(self, times: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Camera position and rotation world<-camera at each time (clamped to the end)."""
        values = self.spline(np.minimum(times, self.t_end))
        return [(v[:3], camera_rotation(v[3], v[4], v[5])) for v in values]

    def camera_pose(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        return self.camera_poses(np.array([t]))[0]


def _aim(p: np.ndarray, look: np.ndarray, heading: float, flip: bool) -> tuple[float, float]:
    """Heading and pitch that point the camera at p from ``look``; with ``flip`` the
    heading nearest ``heading`` among the view's and its opposite (looking down and back)."""
    d = look - p
    horizontal = math.hypot(d[0], d[1])
    psi = math.atan2(d[1], d[0])
    pitch = math.atan2(-d[2], horizontal)
    psi += 2 * math.pi * round((heading - psi) / (2 * math.pi))  # unwrap
    if flip and abs(psi - heading) > math.pi / 2:
        psi += math.pi if psi < heading else -math.pi
        pitch = math.pi - pitch
    return psi, pitch


def random_trajectory(
    layout: TagLayout, duration: float, rng: np.random.Generator
) -> RigTrajectory:
    """A smooth random trajectory for ``layout``, with fast segments (motion blur).

    Segments last 1-2.2 s; one in five is fast (0.45-0.7 s). The first knot looks at the
    reference tag from rest.
    """
    if layout.style == "loop":
        return _loop_trajectory(layout, duration, rng)
    lo, hi = (np.array(v) for v in layout.volume)
    ref = np.array(layout.tag(layout.reference).position)
    centres = np.array([t.position for t in layout.tags])
    table = layout.style == "table"
    if table:
        start = np.array([ref[0] - 0.1, ref[1] - 0.25, lo[2] + 0.2])
    else:
        start = np.clip(ref + np.array([-0.4, 0.9, 1.3]), lo, hi)
    psi, pitch = _aim(start, ref, 0.0, False)
    times, positions, angles = [0.0], [start], [(psi, pitch, 0.0)]
    t, heading, roll = 0.0, psi, 0.0
    while t < duration + 2.0:
        fast = rng.random() < 0.2
        t += rng.uniform(0.45, 0.7) if fast else rng.uniform(1.0, 2.2)
        p = rng.uniform(lo, hi)
        if table:
            look = centres.mean(axis=0) + np.array([*rng.uniform(-0.3, 0.3, 2), 0.0])
        elif rng.random() < 0.55:  # at a tag
            look = centres[rng.integers(len(centres))] + rng.normal(0.0, 0.25, 3)
        else:  # anywhere on a wall or the floor
            half, height = layout.extras["half_room"], layout.extras["height"]
            u, w = rng.uniform(-half, half), rng.uniform(0.0, height * 0.8)
            look = [
                np.array([half, u, w]),
                np.array([-half, u, w]),
                np.array([u, half, w]),
                np.array([u, -half, w]),
                np.array([u, rng.uniform(-half, half), 0.0]),
            ][int(rng.integers(5))]
        look = np.asarray(look, dtype=float)
        look[2] = min(look[2], p[2] + 0.8 * np.linalg.norm(look[:2] - p[:2]))  # <= 39 deg up
        turn = 1.5 if fast else 0.6
        heading += rng.uniform(-turn, turn) if table else 0.0
        psi, pitch = _aim(p, look, heading if table else angles[-1][0], table)
        heading = psi if not table else heading
        roll = float(np.clip(roll + rng.uniform(-turn, turn) * 0.4, -0.5, 0.5))
        times.append(t)
        positions.append(p)
        angles.append((psi, pitch, roll))
    return RigTrajectory(np.array(times), np.array(positions), np.array(angles))


def _loop_path(s: float, ix: float, iy: float, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Point and outward normal of the corridor's centre line (a rounded rectangle at
    ``radius`` around the inner block), arc length s [m] from the south middle, counter-
    clockwise."""
    straight = (ix, 2 * iy, 2 * ix, 2 * iy, ix)  # south half, east, north, west, south half
    arc = math.pi / 2 * radius
    corners = ((ix, -iy), (ix, iy), (-ix, iy), (-ix, -iy))
    total = 2 * (2 * ix + 2 * iy) + 4 * arc
    s %= total
    starts = [
        (0.0, -iy - radius),
        (ix + radius, -iy),
        (ix, iy + radius),
        (-ix - radius, iy),
        (-ix, -iy - radius),
    ]
    dirs = [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0), (1.0, 0.0)]
    normals = [(0.0, -1.0), (1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)]
    for k in range(5):
        if s <= straight[k] or k == 4:
            p = np.array(starts[k]) + s * np.array(dirs[k])
            return p, np.array(normals[k])
        s -= straight[k]
        if s <= arc:
            cx, cy = corners[k]
            a = -math.pi / 2 + k * math.pi / 2 + s / radius
            n = np.array([math.cos(a), math.sin(a)])
            return np.array([cx, cy]) + radius * n, n
        s -= arc
    raise AssertionError("unreachable")


def _loop_trajectory(layout: TagLayout, duration: float, rng: np.random.Generator) -> RigTrajectory:
    """Around the ring corridor, counter-clockwise, looking at the outer wall."""
    ix, iy = layout.extras["inner"]
    ox, _ = layout.extras["outer"]
    radius = (ox - ix) / 2
    times, positions, angles = [], [], []
    t, s, heading = 0.0, 0.0, -math.pi / 2
    while t < duration + 2.0:
        p2, n = _loop_path(s, ix, iy, radius)
        first = t == 0.0
        lateral = 0.0 if first else rng.uniform(-0.25, 0.25)
        p = np.array([*(p2 - lateral * n), 1.2 if first else rng.uniform(1.0, 1.5)])
        q2, m = _loop_path(s + (0.0 if first else rng.uniform(-0.3, 0.8)), ix, iy, radius)
        look = np.array([*(q2 + m * (radius + 0.2)), 1.2 if first else rng.uniform(0.9, 1.3)])
        psi, pitch = _aim(p, look, heading, False)
        heading = psi
        times.append(t)
        positions.append(p)
        angles.append((psi, pitch, 0.0 if first else rng.uniform(-0.25, 0.25)))
        fast = rng.random() < 0.15
        dt = rng.uniform(0.5, 0.7) if fast else rng.uniform(0.9, 1.4)
        s += dt * (0.8 if first else rng.uniform(0.55, 0.95))
        t += dt
    return RigTrajectory(np.array(times), np.array(positions), np.array(angles))


# -- model ----------------------------------------------------------------------------------
def build_mjcf(layout: TagLayout, camera: CameraModel) -> str:
    """The MJCF of the workspace, its tags and the rig (textures in ``texture_folder``)."""
    root = mjcf.RootElement(model=f"fiducial_{layout.name}")
    root.option.timestep = 1.0 / PHYSICS_HZ
    root.option.gravity = [0, 0, -GRAVITY]
    root.option.integrator = "Euler"
    g = getattr(root.visual, "global")
    g.offwidth, g.offheight = max(1280, camera.width), max(960, camera.height)
    add_scene(
        root,
        floor_size=20,
        checker=([0.42, 0.44, 0.46], [0.36, 0.38, 0.4]),
        repeat=10,
        light={"name": "sun", "pos": [0, 0, 6], "dir": [0.1, 0.2, -1], "diffuse": [0.5] * 3},
        ambient=[0.55, 0.55, 0.55],
        diffuse=[0.45, 0.45, 0.45],
        contype=0,
        conaffinity=0,
    )
    world = root.worldbody
    pos, target = layout.camera_view
    f = np.asarray(target, dtype=float) - pos
    f /= np.linalg.norm(f)
    x = np.cross(f, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    world.add("camera", name="overview", pos=list(pos), xyaxes=[*x, *np.cross(x, f)], fovy=50)
    for o in layout.occluders:
        world.add(
            "geom", name=o.name, type="box", pos=list(o.centre), size=list(o.half_size),
            rgba=list(o.rgba), contype=0, conaffinity=0,
        )  # fmt: skip
    add_tags(root, layout)

    rig = world.add("body", name="rig", pos=[0, 0, 1])
    rig.add("freejoint", name="root")
    rig.add("inertial", pos=[0, 0, 0], mass=RIG_MASS, diaginertia=list(RIG_INERTIA))
    rig.add("site", name="imu", size=[0.005], rgba=[1, 1, 1, 0])
    q_bv = matrix_to_quat(CAMERA_ROTATION)
    rig.add("site", name="camera", pos=list(CAMERA_POSITION), quat=list(q_bv), size=[0.005])
    # MuJoCo's camera looks along its -z with y up: the optical frame turned about x by pi.
    q_cam = matrix_to_quat(CAMERA_ROTATION @ np.diag([1.0, -1.0, -1.0]))
    rig.add(
        "camera", name="rig_camera", pos=list(CAMERA_POSITION), quat=list(q_cam), fovy=camera.fovy
    )
    dark = [0.12, 0.12, 0.14, 1]
    rig.add("geom", name="housing", type="box", size=[0.02, 0.07, 0.025], rgba=dark,
            contype=0, conaffinity=0, mass=0, group=1)  # fmt: skip
    lens = np.add(CAMERA_POSITION, [0.005, 0.0, 0.0])
    rig.add("geom", name="lens", type="cylinder", size=[0.012, 0.01], pos=list(lens),
            zaxis=[1, 0, 0], rgba=[0.3, 0.3, 0.4, 1], contype=0, conaffinity=0, mass=0,
            group=1)  # fmt: skip
    axes = ("fx", "fy", "fz", "tx", "ty", "tz")
    for k, name in enumerate(axes):
        gear = [0.0] * 6
        gear[k] = 1.0
        root.actuator.add("motor", name=f"carrier_{name}", site="imu", gear=gear)
    root.sensor.add("accelerometer", name="accel", site="imu")
    root.sensor.add("gyro", name="gyro", site="imu")
    return xml_with_textures(root)


def tag_box(tag: Any) -> tuple[list[float], list[float]]:
    """Half sizes and centre of the thin box that shows a printed tag: its face is the
    tag plane, the box lies behind it."""
    half = tag.size * PRINT_SCALE / 2
    centre = np.asarray(tag.position) - tag.rotation[:, 2] * 0.0005
    return [half, half, 0.0005], list(centre)


def add_tags(root: mjcf.RootElement, layout: TagLayout) -> None:
    """Adds the layout's printed tags (textured thin boxes, geom group ``TAG_GROUP``)."""
    for tag in layout.tags:
        name = f"tag_{tag.id}"
        png = mjcf.Asset(tag_texture_png(tag.id), ".png")
        root.asset.add("texture", name=name, type="2d", file=png)
        root.asset.add("material", name=name, texture=name)
        size, centre = tag_box(tag)
        root.worldbody.add(
            "geom", name=name, type="box", size=size, pos=centre, quat=list(tag.quat),
            material=name, group=TAG_GROUP, contype=0, conaffinity=0,
        )  # fmt: skip


def tag_elements(layout: TagLayout) -> tuple[str, str]:
    """The layout's tags as MJCF text for a model built elsewhere: (asset elements,
    worldbody elements); the textures are written to ``texture_folder``."""
    assets, geoms = [], []
    for tag in layout.tags:
        name = f"tag_{tag.id}"
        png = tag_texture_png(tag.id)
        path = _store(hashlib.sha1(png).hexdigest() + ".png", png)
        assets.append(f'<texture name="{name}" type="2d" file="{path}"/>')
        assets.append(f'<material name="{name}" texture="{name}"/>')
        size, centre = tag_box(tag)
        geoms.append(
            f'<geom name="{name}" type="box" size="{_v(size)}" pos="{_v(centre)}" '
            f'quat="{_v(tag.quat)}" material="{name}" group="{TAG_GROUP}" contype="0" '
            f'conaffinity="0"/>'
        )
    return "\n".join(assets), "\n".join(geoms)


def _v(values: Any) -> str:
    return " ".join(repr(float(x)) for x in values)


def _store(filename: str, contents: bytes) -> Path:
    path = texture_folder() / filename
    if not path.exists():
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_bytes(contents)
        os.replace(tmp, path)
    return path


def xml_with_textures(root: mjcf.RootElement) -> str:
    """The model's XML, its texture assets written to ``texture_folder`` (MuJoCo reads
    textures from files), named by content so that runs share them safely."""
    xml = root.to_xml_string()
    for filename, contents in root.get_assets().items():
        path = _store(filename, contents)
        xml = xml.replace(f'file="{filename}"', f'file="{path}"')
    return xml


def texture_folder() -> Path:
    """Where generated tag textures are kept (``$NOCGYM_CACHE`` or ~/.cache/nocgym)."""
    base = (
        os.environ.get("NOCGYM_CACHE")
        or Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "nocgym"
    )
    folder = Path(base) / "textures"
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def detection_blocks(max_tags: int) -> list[tuple]:
    """Observation blocks of one camera frame's detections, ``max_tags`` slots."""
    return [
        ("frame_new", 1, "-", "", "1 on a step that brings a camera frame (20 Hz), else 0"),
        ("tag_count", 1, "-", "", "number of valid detection slots in this step"),
        ("tag_valid", max_tags, "-", "", "1 where a slot holds a detection of this step"),
        ("tag_id", max_tags, "-", "", "36h11 id of each slot's tag, -1 if empty"),
        (
            "tag_corners", 8 * max_tags, "px", "image",
            "per slot u, v of the corners top-left, top-right, bottom-right, bottom-left",
        ),
    ]  # fmt: skip


class DetectionWriter:
    """Writes a frame's detections into the slots of an observation."""

    def __init__(self, layout: ObsLayout, obs: np.ndarray) -> None:
        self.max_tags = layout["tag_valid"].size
        self._frame = obs[layout["frame_new"].slice]
        self._count = obs[layout["tag_count"].slice]
        self._valid = obs[layout["tag_valid"].slice]
        self._ids = obs[layout["tag_id"].slice]
        self._corners = obs[layout["tag_corners"].slice].reshape(self.max_tags, 8)
        self.clear()

    def clear(self) -> None:
        self._frame[:] = 0.0
        self._count[:] = 0.0
        self._valid[:] = 0.0
        self._ids[:] = -1.0
        self._corners[:] = 0.0

    def write(self, detections: list[Detection]) -> int:
        """Fills the slots, the largest tags first; returns how many did not fit."""
        self.clear()
        self._frame[:] = 1.0
        order = sorted(detections, key=lambda d: -_area(d[1]))
        kept = sorted(order[: self.max_tags], key=lambda d: d[0])
        for k, (tag_id, px) in enumerate(kept):
            self._valid[k] = 1.0
            self._ids[k] = tag_id
            self._corners[k] = px.ravel()
        self._count[:] = len(kept)
        return len(detections) - len(kept)


def _area(px: np.ndarray) -> float:
    x, y = px[:, 0], px[:, 1]
    return 0.5 * abs(float(x @ np.roll(y, -1) - y @ np.roll(x, -1)))


class FiducialLocalizationEnv(RobotEnv):
    """Localize a camera-IMU rig against AprilTags (thesis Paper VII).

    ## Description
    A rig (camera and IMU, 0.3 kg) is carried along smooth random trajectories through a
    workspace with AprilTag 36h11 tags (``layout``, ``nocgym.envs.fiducial_tags.LAYOUTS``):

    | layout | tags | what it tests |
    |---|---|---|
    | ``table`` | 3, flat on a table, one orientation | tag map accuracy (Paper VII "table") |
    | ``sparse`` | 4, sparsely in a 4 x 4 x 4 m room | no tag in view, fast ("dataset_1") |
    | ``loop`` | 30, outer walls of a 14 x 10 m ring corridor | loop closure ("cube") |

    One segment in five is fast (up to ~4 rad/s): above the camera's blur rate the
    detector sees nothing. The policy is an estimator: each step it reads the IMU sample
    and, at 20 Hz, the detected tags, and outputs the rig's pose and velocity in the
    workspace frame, the frame of the reference tag (``nominal_model().reference_tag``,
    id 0). The rig's IMU frame is the estimated body frame.

    ## Action space: the estimate
    | index | meaning | unit | frame |
    |---|---|---|---|
    | 0-2 | position of the IMU | m | workspace |
    | 3-6 | attitude (w, x, y, z), normalised by the env | - | workspace<-IMU |
    | 7-9 | velocity of the IMU | m/s | workspace |
    | 10 | estimate valid: > 0.5 if the estimator has one | - | |

    Bounds: +-100 m, +-1, +-50 m/s, [0, 1]. NaN or inf is refused with a ``ValueError``.
    By default (``action_units="normalized"``) each element is in [-1, 1] and maps
    linearly onto its bounds (0 is their middle); ``action_units="physical"`` takes the
    units above.

    ## Observation space
    | block | unit | frame | description |
    |---|---|---|---|
    | ``accel`` | m/s^2 | imu | specific force, 200 Hz |
    | ``gyro`` | rad/s | imu | angular velocity, 200 Hz |
    | ``time`` | s | | time since reset |
    | ``frame_new`` | - | | 1 on a step that brings a camera frame (every 10th) |
    | ``tag_count`` | - | | number of detections in this step |
    | ``tag_valid`` | - | | ``max_tags`` flags, 1 where a slot holds a detection |
    | ``tag_id`` | - | | ``max_tags`` ids, -1 where empty |
    | ``tag_corners`` | px | image | ``8 max_tags``: u, v of the 4 corners per slot |

    A variable number of detections fits the fixed space through ``max_tags`` slots with
    validity flags: a frame's detections (sorted by id; when more than ``max_tags`` tags
    are seen, the largest in the image are kept) appear only in the step the frame
    arrives; the other steps have ``frame_new = 0`` and empty slots. Corners are in
    OpenCV pixel coordinates (pinhole, ``nominal_model().camera_matrix``), in the order of
    ``nocgym.tags.tag_corners``. ``nocgym.tags.decode_detections`` turns a slot block back into a
    list. The IMU measures the specific force and rate of the rig's IMU frame with white
    noise, a random-walk bias and a turn-on bias (profile).

    ## Detection model (``detector="model"``)
    Pinhole projection of the true corners; a tag is detected when all its corners lie in
    the image and in front of the camera, its shortest side spans ``min_tag_pixels``, it
    is seen within ``max_view_angle`` of its normal, and no scene geometry hides a corner
    (``mj_ray``). Frames while the rig turns faster than ``blur_rate`` have no detections
    (motion blur); frames may be lost and tags missed at random; corners carry Gaussian
    noise of ``pixel_noise`` px. ``detector="rendered"`` renders the rig's MuJoCo camera
    instead (tag textures from OpenCV's 36h11 dictionary), blurs the image along the
    rotation during the exposure, and runs OpenCV's aruco AprilTag detector (about 40 ms
    per frame). Camera presets: ``CAMERA_PRESETS`` by profile name; ``camera=`` overrides.

    ## Rewards
    ``reward = reward_position + reward_attitude + reward_velocity + reward_missing``:
    ``-position_weight |p - p_true| dt``, ``-attitude_weight angle(q, q_true) dt``,
    ``-velocity_weight |v - v_true| dt`` while the estimate is valid, and
    ``reward_missing = -missing_penalty dt`` on steps without an estimate.

    ## Starting state and episode end
    The rig starts at rest, looking at the reference tag. Episodes run ``duration`` s
    (layout default: table 40, sparse 60, loop 70) and never terminate early. Every
    step's ``info`` has the ``reward_*`` terms, ``frame_reason`` (``""``, ``"blur"``,
    ``"lost"``, only on frame steps), ``detections`` and ``true_state``: ``position``,
    ``quat``, ``velocity`` of the IMU in the workspace frame, ``angular_velocity`` (IMU
    frame). ``reset`` returns ``info["tags"]``: the true tag poses in the workspace frame
    (for map metrics). The last step reports ``outcome`` with ``position_rms``,
    ``attitude_rms`` [rad], ``velocity_rms`` (over steps with an estimate),
    ``availability`` (fraction of steps with one), ``frames_without_tags``; success:
    ``availability >= 0.95`` and ``position_rms <= success_rms``, else ``failure`` is
    ``"no_estimate"`` or ``"tracking_error"``.

    ## Timing
    Physics and the carrier at 1 kHz (the carrier's wrench is held over each policy
    step); IMU samples and the policy at 200 Hz (``dt = 0.005``); camera frames at
    20 Hz, at the time of the step they arrive in (hardware-synchronised, as on the
    VI-sensor).

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | ``layout`` | ``"table"`` | ``"table"``, ``"sparse"``, ``"loop"`` or a ``TagLayout`` |
    | ``profile`` | ``"nominal"`` | IMU preset (``profiles/fiducial.toml``), table or profile |
    | ``camera`` | ``None`` | ``CameraModel`` or dict of its fields over the preset |
    | ``detector`` | ``"model"`` | ``"model"`` or ``"rendered"`` |
    | ``duration`` | layout's | episode length [s] |
    | ``max_tags`` | ``8`` | detection slots |
    | ``position_weight`` | ``1.0`` | [1/(m s)] |
    | ``attitude_weight``, ``velocity_weight`` | ``0.3``, ``0.3`` | [1/(rad s)], [1/m] |
    | ``missing_penalty`` | ``1.0`` | [1/s] |
    | ``success_rms`` | ``0.05`` | [m] |
    | ``render_mode`` | ``None`` | ``"rgb_array"``: camera ``overview`` |
    """

    robot = "fiducial"
    action_modes: ClassVar[tuple[str, ...]] = ("estimate",)
    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": CONTROL_HZ}

    def __init__(
        self,
        layout: str | TagLayout = "table",
        profile: str | dict[str, Any] | HardwareProfile = "nominal",
        camera: CameraModel | dict[str, Any] | None = None,
        detector: str = "model",
        duration: float | None = None,
        max_tags: int = MAX_TAGS,
        position_weight: float = 1.0,
        attitude_weight: float = 0.3,
        velocity_weight: float = 0.3,
        missing_penalty: float = 1.0,
        success_rms: float = 0.05,
        action_units: str = "normalized",
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
    ) -> None:
        if isinstance(layout, str):
            if layout not in LAYOUTS:
                raise ValueError(f"unknown layout {layout!r}; use one of {sorted(LAYOUTS)}")
            layout = LAYOUTS[layout]
        if detector not in ("model", "rendered"):
            raise ValueError(f"detector must be 'model' or 'rendered', got {detector!r}")
        if max_tags < 1:
            raise ValueError("max_tags must be >= 1")
        self.layout = layout
        self.duration = float(layout.duration if duration is None else duration)
        if not (self.duration > 0 and math.isfinite(self.duration)):
            raise ValueError(f"duration must be a finite time > 0 s, got {duration!r}")
        self.episode_seconds = self.duration
        self.weights = (position_weight, attitude_weight, velocity_weight)
        self.missing_penalty, self.success_rms = missing_penalty, success_rms
        self.obs_layout = ObsLayout(IMU_HEAD_BLOCKS + detection_blocks(max_tags))
        name = profile if isinstance(profile, str) else getattr(profile, "name", "nominal")
        base = CAMERA_PRESETS.get(name, CAMERA_PRESETS["nominal"])
        if isinstance(camera, dict):
            camera = replace(base, **camera)
        self.camera_model = camera or base
        xml = build_mjcf(layout, self.camera_model)
        super().__init__(
            xml,
            physics_dt=1.0 / PHYSICS_HZ,
            control_dt=1.0 / CONTROL_HZ,
            actuation=[Actuation(f"carrier_{a}") for a in ("fx", "fy", "fz", "tx", "ty", "tz")],
            action_mode="estimate",
            action_low=np.full(6, -1e3),
            action_high=np.full(6, 1e3),
            profile=profile,
            action_units="physical",
            render_mode=render_mode,
            width=width,
            height=height,
            camera="overview",
        )
        # The policy's action is the estimate (normalized: 0 is the middle of each
        # range); the carrier's wrench goes to the loop.
        low = np.array([-100.0] * 3 + [-1.0] * 4 + [-50.0] * 3 + [0.0])
        high = np.array([100.0] * 3 + [1.0] * 4 + [50.0] * 3 + [1.0])
        self.action_scaling = ActionScaling(low, high, 0.5 * (low + high), action_units)
        self.action_space = self.action_scaling.space()
        self._obs = np.zeros(self.obs_layout.size)
        self.observe_channels(
            self._obs,
            {
                "accel": [f"accel[{i}]" for i in range(3)],
                "gyro": [f"gyro[{i}]" for i in range(3)],
            },
        )
        self._writer = DetectionWriter(self.obs_layout, self._obs)
        self._time_obs = self.obs_layout["time"].start
        m, d = self.model, self.data
        self._rig = self._body_id("rig")
        self._cam_site = self._id(mujoco.mjtObj.mjOBJ_SITE, "camera", "site")
        self._cam = self._id(mujoco.mjtObj.mjOBJ_CAMERA, "rig_camera", "camera")
        self._xpos, self._xmat = d.xpos[self._rig], d.xmat[self._rig]
        self._qpos, self._qvel = d.qpos, d.qvel
        self._frame_steps = round(PHYSICS_HZ / self.camera_model.rate)
        if abs(self._frame_steps * self.camera_model.rate - PHYSICS_HZ) > 1e-9:
            raise ValueError(f"camera rate must divide {PHYSICS_HZ} Hz")
        self.detector_kind = detector
        self._model_detector = ModelDetector(m, layout, self.camera_model, self._rig)
        self._rendered: RenderedDetector | None = None
        ref = layout.tag(layout.reference)
        self._r_tw = ref.rotation.T  # workspace <- world
        self._p_ref = np.asarray(ref.position)
        self._estimate = np.zeros(11)
        self._estimate_clipped = False
        self.trajectory: RigTrajectory | None = None
        self.extrinsics = (np.array(CAMERA_POSITION), CAMERA_ROTATION.copy())
        self._inertia = np.array(RIG_INERTIA)

    # -- the loop -----------------------------------------------------------------------
    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = np.asarray(action, dtype=np.float64)
        if a.shape != self.action_space.shape:
            raise ValueError(
                f"action has shape {a.shape}, but {type(self).__name__} expects shape "
                f"{self.action_space.shape} (position, quat, velocity, valid)"
            )
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"action contains NaN or inf at index {i} (value {a[i]})")
        scaling = self.action_scaling
        lo, hi = (-1.0, 1.0) if scaling.normalized else (scaling.low, scaling.high)
        self._estimate_clipped = bool(np.any((a < lo) | (a > hi)))
        self._estimate = np.clip(scaling.to_physical(np.clip(a, lo, hi)), scaling.low, scaling.high)
        return super().step(self._carrier_wrench())

    def _action_map(self) -> list[int]:
        return [3 * i + 2 for i in range(6)]  # the carrier's wrench: actuator inputs

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = super().reset(seed=seed, options=options)
        info["tags"] = self.true_tags()
        return obs, info

    def _reset_task(self, rng: np.random.Generator, options: dict[str, Any]) -> None:
        cam = self.camera_model
        r_bv = np.array(CAMERA_POSITION) + rng.normal(0.0, 1.0, 3) * cam.extrinsic_position_error
        rot = CAMERA_ROTATION @ so3_exp(rng.normal(0.0, 1.0, 3) * cam.extrinsic_angle_error)
        self.extrinsics = (r_bv, rot)
        m = self.model
        m.site_pos[self._cam_site], m.site_quat[self._cam_site] = r_bv, matrix_to_quat(rot)
        m.cam_pos[self._cam] = r_bv
        m.cam_quat[self._cam] = matrix_to_quat(rot @ np.diag([1.0, -1.0, -1.0]))
        self.trajectory = options.get("trajectory") or random_trajectory(
            self.layout, self.duration, rng
        )
        self._plan()
        self._qpos[0:3], self._qpos[3:7] = self._ref_p[0], matrix_to_quat(self._ref_r[0])
        self._qvel[:] = 0.0
        # The carrier already holds the rig still: the first IMU sample reads gravity.
        self.data.ctrl[:] = self._hold_wrench()
        self._sums = np.zeros(3)
        self._valid_steps = self._steps_seen = 0
        self._frames = self._empty_frames = 0
        self._frame_reason = ""
        self._detections: list[Detection] = []
        self._new_frame = False

    def _plan(self) -> None:
        """The IMU's reference on the control grid (pose, velocity, acceleration, body
        rate and its derivative), for the carrier: computed once per episode."""
        h = self.dt
        n = round(self.duration / h) + 3
        t = h * np.arange(n)
        values = self.trajectory.spline(np.minimum(t, self.trajectory.t_end))
        r_wc = camera_rotations(values[:, 3], values[:, 4], values[:, 5])
        r_bv, rot = self.extrinsics
        r_wb = r_wc @ rot.T
        p = values[:, :3] - r_wb @ r_bv
        w = so3_log(np.einsum("nji,njk->nik", r_wb[:-1], r_wb[1:])) / h
        self._ref_p, self._ref_r = p, r_wb
        self._ref_v = np.gradient(p, h, axis=0)
        self._ref_a = np.gradient(self._ref_v, h, axis=0)
        w_mid = np.vstack([w[:1], 0.5 * (w[:-1] + w[1:]), w[-1:]])  # at the grid points
        self._ref_w = w_mid
        self._ref_alpha = np.gradient(w_mid, h, axis=0)

    def _hold_wrench(self) -> np.ndarray:
        """The carrier's wrench (IMU frame) holding the rig still at its start."""
        return np.concatenate([RIG_MASS * GRAVITY * self._ref_r[0][2], np.zeros(3)])

    def _initial_actuation(self) -> tuple[np.ndarray, np.ndarray]:
        command = np.zeros((6, 3))
        command[:, 2] = self._hold_wrench()
        return command, command[:, 2].copy()

    def _carrier_wrench(self) -> np.ndarray:
        """Force and torque (IMU frame) that keep the rig on its reference: feedforward
        of its derivatives and a stiff PD on the error (20 rad/s)."""
        k = min(self._steps // self.decimation, len(self._ref_p) - 1)
        r = self._xmat.reshape(3, 3)
        wn, zeta = 20.0, 0.9
        kp, kd = wn * wn, 2 * zeta * wn
        p, v, w = self._xpos, self._qvel[0:3], self._qvel[3:6]
        a = self._ref_a[k] + kp * (self._ref_p[k] - p) + kd * (self._ref_v[k] - v)
        a[2] += GRAVITY
        force = RIG_MASS * (r.T @ a)
        J = self._inertia
        r_err = r.T @ self._ref_r[k]
        e_r = so3_log(r_err)
        torque = J * (self._ref_alpha[k] + kp * e_r + kd * (r_err @ self._ref_w[k] - w))
        torque += cross(w, J * w)
        return np.concatenate([force, torque])

    def _camera_frame(self, rng: np.random.Generator) -> None:
        d = self.data
        p_c = d.site_xpos[self._cam_site].copy()
        r_wc = d.site_xmat[self._cam_site].reshape(3, 3).copy()
        omega = self._qvel[3:6]
        if self.detector_kind == "rendered":
            if self._rendered is None:
                self._rendered = RenderedDetector(self.model, "rig_camera", self.camera_model)
            omega_cam = self.extrinsics[1].T @ omega
            dets, reason = self._rendered.detect(d, omega_cam, rng)
        else:
            rate = math.sqrt(float(omega @ omega))
            dets, reason = self._model_detector.detect(d, p_c, r_wc, rate, rng)
        self._dropped = self._writer.write(dets)
        self._detections, self._frame_reason = dets, reason
        self._frames += 1
        self._empty_frames += not dets

    def _observation(self) -> np.ndarray:
        # A camera frame every 10th step, taken from the state after physics.
        self._new_frame = self._steps % self._frame_steps == 0
        if self._new_frame:
            self._camera_frame(self.np_random)
        self._obs[self._time_obs] = self._steps * self.physics_dt
        return self._obs.copy()

    def _before_physics(self) -> None:
        self._writer.clear()

    def _reward_terms(self, action: np.ndarray) -> dict[str, float]:
        truth = self._truth()
        est = self._estimate
        dt = self.dt
        self._steps_seen += 1
        wp, wa, wv = self.weights
        terms = {"reward_position": 0.0, "reward_attitude": 0.0, "reward_velocity": 0.0}
        terms["reward_missing"] = 0.0
        if est[10] > 0.5:
            q = est[3:7]
            n = math.sqrt(float(q @ q))
            q = q / n if n > 1e-9 else np.array([1.0, 0.0, 0.0, 0.0])
            ep = float(np.linalg.norm(est[0:3] - truth["position"]))
            ea = 2.0 * math.acos(min(1.0, abs(float(q @ truth["quat"]))))
            ev = float(np.linalg.norm(est[7:10] - truth["velocity"]))
            self._sums += np.array([ep * ep, ea * ea, ev * ev])
            self._valid_steps += 1
            self._errors = (ep, ea, ev)
            terms.update(
                reward_position=-wp * ep * dt,
                reward_attitude=-wa * ea * dt,
                reward_velocity=-wv * ev * dt,
            )
        else:
            self._errors = None
            terms["reward_missing"] = -self.missing_penalty * dt
        return terms

    def _truth(self) -> dict[str, np.ndarray]:
        r = self._r_tw
        r_wb = self._xmat.reshape(3, 3)
        return {
            "position": r @ (self._xpos - self._p_ref),
            "quat": matrix_to_quat(r @ r_wb),
            "velocity": r @ self._qvel[0:3],
            "angular_velocity": self._qvel[3:6].copy(),
        }

    def _true_state(self) -> dict[str, Any]:
        return self._truth()

    def true_tags(self) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        """True pose of every tag in the workspace frame: id -> (position, quat)."""
        r = self._r_tw
        return {
            t.id: (r @ (np.asarray(t.position) - self._p_ref), matrix_to_quat(r @ t.rotation))
            for t in self.layout.tags
        }

    def _step_info(self, info: dict[str, Any], terminated: bool, truncated: bool) -> None:
        info["action_clipped"] = self._estimate_clipped
        info["estimate_valid"] = self._errors is not None
        if self._errors is not None:
            info["position_error"], info["attitude_error"], info["velocity_error"] = self._errors
        if self._new_frame:
            info["frame_reason"] = self._frame_reason
            info["detections"] = len(self._detections)
        if terminated or truncated:
            n = max(self._valid_steps, 1)
            rms = np.sqrt(self._sums / n)
            availability = self._valid_steps / max(self._steps_seen, 1)
            failure = ""
            if availability < 0.95:
                failure = "no_estimate"
            elif rms[0] > self.success_rms:
                failure = "tracking_error"
            self._report_outcome(
                info,
                {
                    "is_success": not failure,
                    "failure": failure,
                    "layout": self.layout.name,
                    "duration": self._steps * self.physics_dt,
                    "position_rms": float(rms[0]),
                    "attitude_rms": float(rms[1]),
                    "velocity_rms": float(rms[2]),
                    "availability": availability,
                    "frames": self._frames,
                    "frames_without_tags": self._empty_frames / max(self._frames, 1),
                },
            )

    def render_camera(self) -> np.ndarray:
        """The rig camera's current grey image, as the rendered detector sees it."""
        if self._rendered is None:
            self._rendered = RenderedDetector(self.model, "rig_camera", self.camera_model)
        return self._rendered.image(self.data, np.zeros(3))

    def close(self) -> None:
        if self._rendered is not None:
            self._rendered.close()
            self._rendered = None
        super().close()

    def nominal_model(self) -> FiducialNominalModel:
        accel, gyro = self.profile.sensor("accel"), self.profile.sensor("gyro")
        cam = self.camera_model
        size = {t.size for t in self.layout.tags}
        if len(size) != 1:
            raise ValueError("the layout's tags must share one size")
        k = cam.matrix
        k.setflags(write=False)
        rot = CAMERA_ROTATION.copy()
        rot.setflags(write=False)
        return FiducialNominalModel(
            camera_matrix=k,
            width=cam.width,
            height=cam.height,
            camera_rate=cam.rate,
            pixel_noise=cam.pixel_noise,
            camera_position=CAMERA_POSITION,
            camera_rotation=rot,
            tag_size=size.pop(),
            tag_family=TAG_FAMILY,
            reference_tag=self.layout.reference,
            imu_rate=gyro.rate or float(PHYSICS_HZ),
            accel_noise_density=accel.noise_density,
            accel_bias_density=accel.bias_density,
            accel_bias_init=accel.bias_init_std,
            gyro_noise_density=gyro.noise_density,
            gyro_bias_density=gyro.bias_density,
            gyro_bias_init=gyro.bias_init_std,
            gravity=GRAVITY,
            control_dt=self.dt,
            max_tags=self.obs_layout["tag_valid"].size,
        )


def _steps(seconds: float) -> int:
    return round(seconds * CONTROL_HZ)


REGISTRATIONS = {
    "nocgym/Fiducial-Localization-v0": Registration(
        "nocgym.envs.fiducial.robot:FiducialLocalizationEnv",
        max_episode_steps=_steps(LAYOUTS["table"].duration),
        tags=("leaderboard", "paper7", "fiducial"),
        reference="nocgym.estimation.policy:FiducialEKFPolicy",
    ),
}

__all__ = [
    "CAMERA_PRESETS",
    "FiducialLocalizationEnv",
    "RigTrajectory",
    "random_trajectory",
]
