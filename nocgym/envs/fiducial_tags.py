"""AprilTag 36h11 tags: the layouts of thesis Paper VII's datasets, textures, detection.

Tag frames, corner order and ids are ``nocgym.tags``'s. A white margin of one cell
surrounds the black square on the print.

Two detectors turn the scene into detections (id, four corner pixels):

- ``ModelDetector`` projects the tag corners through a pinhole camera and applies the
  camera's limits: field of view, minimum tag size in pixels, viewing angle, occlusion by
  scene geometry (``mj_ray`` to every corner), motion-blur misses above an angular-rate
  threshold, lost frames, random misses, and Gaussian corner noise;
- ``RenderedDetector`` renders the MuJoCo camera (tag textures from OpenCV), blurs the
  image along the motion of the last exposure, and runs OpenCV's AprilTag 36h11 detector.

Pixel coordinates follow OpenCV: the centre of the top-left pixel is (0, 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import cv2
import mujoco
import numpy as np

from nocgym.tags import TAG_IDS, Detection, tag_corners

TAG_GROUP = 2  # MuJoCo geom group of the tags: rays for occlusion skip it
PAPER = 0.002  # m, a printed tag's face above the surface it is stuck on
_CELLS = 8  # 36h11: 6 x 6 data cells inside a one-cell black border
_PIXELS_PER_CELL = 10


def tag_texture(tag_id: int) -> np.ndarray:
    """RGB image (uint8) of a printed 36h11 tag: the code inside a one-cell white margin."""
    if not 0 <= tag_id < TAG_IDS:
        raise ValueError(f"tag id {tag_id} is not in the 36h11 family (0-{TAG_IDS - 1})")
    d = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
    code = cv2.aruco.generateImageMarker(d, tag_id, _CELLS * _PIXELS_PER_CELL, borderBits=1)
    printed = np.pad(code, _PIXELS_PER_CELL, constant_values=255)
    return np.repeat(printed[:, :, None], 3, axis=2)


def tag_texture_png(tag_id: int) -> bytes:
    """The printed tag as PNG bytes, for an MJCF texture asset."""
    ok, png = cv2.imencode(".png", tag_texture(tag_id))
    if not ok:
        raise RuntimeError(f"OpenCV could not encode the texture of tag {tag_id}")
    return png.tobytes()


PRINT_SCALE = (_CELLS + 2) / _CELLS  # printed side over black-square side


def look_quat(normal: np.ndarray, up: np.ndarray) -> np.ndarray:
    """(w, x, y, z) of a tag frame whose z is ``normal`` and whose y points along ``up``
    (projected into the tag plane)."""
    z = np.asarray(normal, dtype=float)
    z = z / np.linalg.norm(z)
    y = np.asarray(up, dtype=float) - z * float(np.dot(up, z))
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    m = np.column_stack([x, y, z])
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, m.ravel())
    return q


@dataclass(frozen=True)
class Tag:
    """One printed tag: its id, pose in the world (w, x, y, z: world<-tag) and side [m]."""

    id: int
    position: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    size: float = 0.16  # RCARS default (robot-facts.md §4)

    @property
    def rotation(self) -> np.ndarray:
        r = np.empty(9)
        mujoco.mju_quat2Mat(r, np.asarray(self.quat, dtype=float))
        return r.reshape(3, 3)

    def corners_world(self) -> np.ndarray:
        """(4, 3) corner positions in the world frame [m], in detection order."""
        return np.asarray(self.position) + tag_corners(self.size) @ self.rotation.T


@dataclass(frozen=True)
class Occluder:
    """A box in the scene (furniture, walls) that hides tags behind it."""

    name: str
    centre: tuple[float, float, float]
    half_size: tuple[float, float, float]
    rgba: tuple[float, float, float, float] = (0.7, 0.68, 0.62, 1.0)


@dataclass(frozen=True)
class TagLayout:
    """A workspace with tags, like one of Paper VII's datasets.

    ``reference`` is the id of the tag whose frame is the workspace frame. The rig's
    random trajectories keep its position in ``volume`` (world, [m]) and aim the camera at
    points drawn by ``style`` (``"table"``: near the tags below; ``"room"``: at tags or
    anywhere on the walls; ``"loop"``: at the outer wall around a ring corridor).
    """

    name: str
    tags: tuple[Tag, ...]
    reference: int
    occluders: tuple[Occluder, ...]
    volume: tuple[tuple[float, float, float], tuple[float, float, float]]
    style: str
    description: str = ""
    duration: float = 40.0  # s, default episode length
    camera_view: tuple[tuple[float, float, float], tuple[float, float, float]] = (
        (-2.0, -2.0, 2.0),
        (0.0, 0.0, 0.8),
    )  # (position, target) of the overview camera
    extras: dict[str, Any] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        ids = [t.id for t in self.tags]
        if len(set(ids)) != len(ids):
            raise ValueError(f"layout {self.name!r}: tag ids repeat: {ids}")
        if self.reference not in ids:
            raise ValueError(f"layout {self.name!r}: reference tag {self.reference} is not placed")

    def tag(self, tag_id: int) -> Tag:
        for t in self.tags:
            if t.id == tag_id:
                return t
        raise KeyError(f"layout {self.name!r} has no tag {tag_id}")


def _table() -> TagLayout:
    # Paper VII "table": three tags flat on a table at one orientation, similar spacing.
    top = 0.75
    up = (0.0, 1.0, 0.0)
    q = tuple(look_quat(np.array([0.0, 0.0, 1.0]), np.array(up)))
    tags = tuple(
        Tag(i, (x, y, top + PAPER), q)
        for i, (x, y) in enumerate(((-0.3, -0.15), (0.25, -0.2), (0.0, 0.3)))
    )
    occluders = (
        Occluder("table", (0.0, 0.0, top / 2), (0.8, 0.5, top / 2), (0.55, 0.4, 0.28, 1.0)),
        Occluder("mug", (0.32, 0.18, top + 0.06), (0.04, 0.04, 0.06), (0.8, 0.2, 0.2, 1.0)),
    )
    return TagLayout(
        "table",
        tags,
        0,
        occluders,
        ((-0.6, -0.6, top + 0.45), (0.6, 0.6, top + 1.0)),
        "table",
        "three tags flat on a table, one orientation (Paper VII dataset 'table')",
        duration=40.0,
        camera_view=((-1.6, -1.4, 1.9), (0.0, 0.0, 0.9)),
    )


def _sparse() -> TagLayout:
    # Paper VII "dataset_1": few tags sparsely around a 4 x 4 x 4 m room, poor viewing
    # angles, rarely two tags in view, fast motions.
    z = np.array([0.0, 0.0, 1.0])
    tags = (
        Tag(0, (0.4, -0.6, PAPER), tuple(look_quat(z, np.array([1.0, 0.3, 0.0])))),
        Tag(1, (1.99, 0.7, 1.7), tuple(look_quat(np.array([-1.0, 0.0, 0.0]), z))),
        Tag(2, (-0.9, -1.99, 1.1), tuple(look_quat(np.array([0.0, 1.0, 0.0]), [0.5, 0, 1.0]))),
        Tag(3, (-1.6, 1.3, 0.64), tuple(look_quat(np.array([0.2, -0.1, 1.0]), [1.0, 0.0, 0.0]))),
    )
    h = 2.0
    occluders = (
        Occluder("wall_east", (h + 0.05, 0.0, 2.0), (0.05, h, 2.0)),
        Occluder("wall_west", (-h - 0.05, 0.0, 2.0), (0.05, h, 2.0)),
        Occluder("wall_north", (0.0, h + 0.05, 2.0), (h, 0.05, 2.0)),
        Occluder("wall_south", (0.0, -h - 0.05, 2.0), (h, 0.05, 2.0)),
        Occluder("crate", (-1.6, 1.3, 0.3), (0.3, 0.3, 0.3), (0.5, 0.45, 0.3, 1.0)),
        Occluder("column", (1.5, -1.4, 2.0), (0.12, 0.12, 2.0), (0.6, 0.6, 0.6, 1.0)),
    )
    return TagLayout(
        "sparse",
        tags,
        0,
        occluders,
        ((-1.3, -1.3, 0.9), (1.3, 1.3, 2.4)),
        "room",
        "four tags sparsely in a 4 x 4 x 4 m room, often none in view (Paper VII 'dataset_1')",
        duration=60.0,
        camera_view=((-1.9, -1.9, 3.6), (0.3, 0.3, 0.6)),
        extras={"half_room": h, "height": 4.0},
    )


def _loop() -> TagLayout:
    # Paper VII "cube"/"pavillon": a round trip past ~30 tags; here a ring corridor around
    # a block, tags on the outer walls, so the first tag is seen again only after the loop.
    ox, oy, ix, iy, height = 7.0, 5.0, 5.0, 3.0, 2.5
    tags = []
    perimeter = 4 * (ox + oy)
    n = 30
    for k in range(n):
        s = (ox + k * perimeter / n) % perimeter  # tag 0 in the middle of the south wall
        # Walk the outer wall counter-clockwise from its south-west corner.
        if s < 2 * ox:
            p, normal = (-ox + s, -oy + 0.01), (0.0, 1.0)
        elif s < 2 * ox + 2 * oy:
            p, normal = (ox - 0.01, -oy + s - 2 * ox), (-1.0, 0.0)
        elif s < 4 * ox + 2 * oy:
            p, normal = (ox - (s - 2 * ox - 2 * oy), oy - 0.01), (0.0, -1.0)
        else:
            p, normal = (-ox + 0.01, oy - (s - 4 * ox - 2 * oy)), (1.0, 0.0)
        zt = 1.0 + 0.3 * math.sin(1.7 * k)
        q = look_quat(np.array([*normal, 0.0]), np.array([0.0, 0.0, 1.0]))
        tags.append(Tag(k, (p[0], p[1], zt), tuple(q)))
    t = 0.05
    occluders = (
        Occluder("block", (0.0, 0.0, height / 2), (ix, iy, height / 2), (0.6, 0.6, 0.62, 1.0)),
        Occluder("wall_south", (0.0, -oy - t, height / 2), (ox + 2 * t, t, height / 2)),
        Occluder("wall_north", (0.0, oy + t, height / 2), (ox + 2 * t, t, height / 2)),
        Occluder("wall_east", (ox + t, 0.0, height / 2), (t, oy, height / 2)),
        Occluder("wall_west", (-ox - t, 0.0, height / 2), (t, oy, height / 2)),
    )
    return TagLayout(
        "loop",
        tuple(tags),
        0,
        occluders,
        ((-ox + 0.6, -oy + 0.6, 0.9), (ox - 0.6, oy - 0.6, 1.6)),
        "loop",
        f"{n} tags on the outer walls of a {2 * ox:g} x {2 * oy:g} m ring corridor (loop closure)",
        duration=70.0,
        camera_view=((-9.0, -8.0, 9.0), (0.0, 0.0, 0.0)),
        extras={"outer": (ox, oy), "inner": (ix, iy)},
    )


LAYOUTS: dict[str, TagLayout] = {layout.name: layout for layout in (_table(), _sparse(), _loop())}


# -- camera ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class CameraModel:
    """The camera and what its detector can see.

    Intrinsics: pinhole, square pixels (``focal`` [px]), principal point at the image
    centre; undistorted images as the thesis feeds its filter. Defaults: the VI-sensor's
    MT9V034 as in EuRoC (752 x 480 px, f 457.3 px, 20 Hz; robot-facts.md §4).

    Detection limits: tags whose side spans fewer than ``min_tag_pixels`` px, seen more
    than ``max_view_angle`` [deg] off their normal, with a corner out of the image or
    hidden behind scene geometry are missed; while the camera turns faster than
    ``blur_rate`` [rad/s] the frame is blurred and nothing is detected. A frame is lost
    with probability ``frame_dropout``, a visible tag missed with ``miss_probability``.
    ``pixel_noise`` [px] is the std of each corner coordinate (no authoritative figure:
    0.3-1 px is the common assumption). ``exposure`` [s] sets the rendered blur.
    The true camera-IMU extrinsics differ from the spec sheet's by a draw per episode
    with std ``extrinsic_position_error`` [m] per axis and ``extrinsic_angle_error``
    [rad] per axis (a factory calibration that is a little off).
    """

    width: int = 752
    height: int = 480
    focal: float = 457.3
    rate: float = 20.0
    pixel_noise: float = 0.5
    min_tag_pixels: float = 15.0
    max_view_angle: float = 75.0
    blur_rate: float = 3.0
    exposure: float = 0.005
    frame_dropout: float = 0.0
    miss_probability: float = 0.0
    extrinsic_position_error: float = 0.0
    extrinsic_angle_error: float = 0.0

    def __post_init__(self) -> None:
        if self.width < 16 or self.height < 16 or not self.focal > 0:
            raise ValueError("camera width/height must be >= 16 px and focal > 0 px")
        for name in (
            "pixel_noise", "min_tag_pixels", "blur_rate", "exposure",
            "extrinsic_position_error", "extrinsic_angle_error",
        ):  # fmt: skip
            if not getattr(self, name) >= 0:
                raise ValueError(f"camera {name} must be >= 0, got {getattr(self, name)!r}")
        if not 0 < self.max_view_angle <= 90:
            raise ValueError("camera max_view_angle must be in (0, 90] deg")
        for name in ("frame_dropout", "miss_probability"):
            if not 0 <= getattr(self, name) < 1:
                raise ValueError(f"camera {name} must be in [0, 1)")

    @property
    def matrix(self) -> np.ndarray:
        """3 x 3 intrinsic matrix K (OpenCV pixel convention)."""
        return np.array([[self.focal, 0.0, self.cx], [0.0, self.focal, self.cy], [0.0, 0.0, 1.0]])

    @property
    def cx(self) -> float:
        return self.width / 2 - 0.5

    @property
    def cy(self) -> float:
        return self.height / 2 - 0.5

    @property
    def fovy(self) -> float:
        """Vertical field of view [deg] (what MuJoCo's camera takes)."""
        return math.degrees(2 * math.atan(self.height / (2 * self.focal)))

    def project(self, points: np.ndarray) -> np.ndarray:
        """Pixels (..., 2) of camera-frame points (..., 3) (x right, y down, z forward)."""
        p = np.asarray(points)
        z = p[..., 2:3]
        return self.focal * p[..., :2] / z + np.array([self.cx, self.cy])


class ModelDetector:
    """Detections from the scene's geometry and the camera model (no image)."""

    def __init__(
        self, model: mujoco.MjModel, layout: TagLayout, camera: CameraModel, exclude_body: int
    ) -> None:
        self.model, self.layout, self.camera = model, layout, camera
        self.exclude_body = exclude_body
        self.ids = np.array([t.id for t in layout.tags])
        self.corners = np.stack([t.corners_world() for t in layout.tags])  # (N, 4, 3)
        self.normals = np.stack([t.rotation[:, 2] for t in layout.tags])
        self.centres = np.array([t.position for t in layout.tags])
        self._groups = np.ones(6, dtype=np.uint8)
        self._groups[TAG_GROUP] = 0
        self._geom = np.zeros(1, dtype=np.int32)

    def visible(
        self, data: mujoco.MjData, p_wc: np.ndarray, r_wc: np.ndarray
    ) -> list[tuple[int, np.ndarray]]:
        """Tags the camera at (p_wc, r_wc: world<-camera) sees, with exact corner pixels."""
        cam = self.camera
        to_cam = self.centres - p_wc
        dist = np.linalg.norm(to_cam, axis=1)
        cos_view = -np.einsum("ij,ij->i", to_cam, self.normals) / np.maximum(dist, 1e-9)
        local = (self.corners - p_wc) @ r_wc  # (N, 4, 3) camera frame
        out = []
        cos_max = math.cos(math.radians(cam.max_view_angle))
        for k in np.flatnonzero(cos_view > cos_max):
            pts = local[k]
            if pts[:, 2].min() < 0.05:
                continue
            px = cam.project(pts)
            if (
                px[:, 0].min() < 0
                or px[:, 1].min() < 0
                or px[:, 0].max() > cam.width - 1
                or px[:, 1].max() > cam.height - 1
            ):
                continue
            sides = np.linalg.norm(px - np.roll(px, 1, axis=0), axis=1)
            if sides.min() < cam.min_tag_pixels:
                continue
            if self._occluded(data, p_wc, self.corners[k]):
                continue
            out.append((int(self.ids[k]), px))
        return out

    def _occluded(self, data: mujoco.MjData, origin: np.ndarray, corners: np.ndarray) -> bool:
        for c in corners:
            d = c - origin
            length = math.sqrt(float(d @ d))
            hit = mujoco.mj_ray(
                self.model, data, origin, d / length, self._groups, 1, self.exclude_body,
                self._geom,
            )  # fmt: skip
            if 0 <= hit < length - 0.005:
                return True
        return False

    def detect(
        self,
        data: mujoco.MjData,
        p_wc: np.ndarray,
        r_wc: np.ndarray,
        angular_rate: float,
        rng: np.random.Generator,
    ) -> tuple[list[Detection], str]:
        """One frame's detections and why the frame has none (``""``, ``"lost"``, ``"blur"``).

        Random draws happen in a fixed order, so a seed gives the same detections.
        """
        cam = self.camera
        lost = cam.frame_dropout > 0 and rng.random() < cam.frame_dropout
        seen = self.visible(data, p_wc, r_wc)
        misses = rng.random(len(seen)) if cam.miss_probability > 0 else np.ones(len(seen))
        noise = rng.standard_normal((len(seen), 4, 2)) * cam.pixel_noise
        if lost:
            return [], "lost"
        if angular_rate > cam.blur_rate:
            return [], "blur"
        out = []
        for (tag_id, px), u, n in zip(seen, misses, noise, strict=True):
            if u < cam.miss_probability:
                continue
            out.append((tag_id, px + n))
        return out, ""


class RenderedDetector:
    """Renders the rig's MuJoCo camera and runs OpenCV's AprilTag 36h11 detector on it."""

    def __init__(self, model: mujoco.MjModel, camera_name: str, camera: CameraModel) -> None:
        self.camera = camera
        self.camera_name = camera_name
        self._renderer = mujoco.Renderer(model, camera.height, camera.width)
        d = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        self._detector = cv2.aruco.ArucoDetector(d, params)
        self.last_image: np.ndarray | None = None

    def image(self, data: mujoco.MjData, omega_cam: np.ndarray) -> np.ndarray:
        """Grey image of the camera, blurred by the rotation during the exposure."""
        self._renderer.update_scene(data, camera=self.camera_name)
        grey = cv2.cvtColor(self._renderer.render(), cv2.COLOR_RGB2GRAY)
        cam = self.camera
        # Image motion of the centre during the exposure: f (omega_y, -omega_x) t [px].
        flow = cam.focal * cam.exposure * np.array([omega_cam[1], -omega_cam[0]])
        length = float(np.linalg.norm(flow))
        if length >= 1.5:
            n = math.ceil(length) | 1
            kernel = np.zeros((n, n), np.float32)
            c = n // 2
            d = flow / length * (n - 1) / 2
            cv2.line(
                kernel, (round(c - d[0]), round(c - d[1])), (round(c + d[0]), round(c + d[1])), 1.0
            )
            grey = cv2.filter2D(grey, -1, kernel / kernel.sum())
        self.last_image = grey
        return grey

    def detect(
        self, data: mujoco.MjData, omega_cam: np.ndarray, rng: np.random.Generator
    ) -> tuple[list[Detection], str]:
        cam = self.camera
        lost = cam.frame_dropout > 0 and rng.random() < cam.frame_dropout
        if lost:
            return [], "lost"
        corners, ids, _ = self._detector.detectMarkers(self.image(data, omega_cam))
        if ids is None:
            return [], ""
        out = [
            (int(i), np.asarray(c, dtype=np.float64).reshape(4, 2))
            for i, c in zip(ids.ravel(), corners, strict=True)
        ]
        return sorted(out, key=lambda d: d[0]), ""

    def close(self) -> None:
        self._renderer.close()
