"""The MJCF of the fiducial workspace: its printed tags, occluders and the rig.

MuJoCo reads textures from files: the tag textures are written to ``texture_folder``,
named by their content so that runs share them safely.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from dm_control import mjcf

from nocgym.envs.fiducial_tags import (
    PRINT_SCALE,
    TAG_GROUP,
    CameraModel,
    TagLayout,
    tag_texture_png,
)
from nocgym.geometry import matrix_to_quat
from nocgym.sim.scene import add_scene

PHYSICS_HZ = 1000  # physics and carrier; IMU samples and policy steps at 200 Hz
GRAVITY = 9.81  # m/s^2
RIG_MASS = 0.3  # kg, camera, IMU and mount
RIG_INERTIA = (4e-4, 4e-4, 4e-4)  # kg m^2
# Camera-IMU extrinsics of the spec sheet: camera 5 cm ahead of the IMU, 4 cm to its
# right, looking along the IMU's x axis (camera x = -y_B, y = -z_B, z = x_B).
CAMERA_POSITION = (0.05, -0.04, 0.0)  # m, in the IMU frame
CAMERA_ROTATION = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # R_BV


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
