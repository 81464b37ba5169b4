"""MJCF models of HyQ and ANYmal C, generated from the example-robot-data URDFs.

Pinocchio reads the URDF (``pin.buildModelFromUrdf`` with a free-flyer root), which
merges the links that fixed joints attach into the body of their moving joint. Every
MuJoCo body is one pinocchio joint body: its placement, its joint axis and range, and
its mass, centre of mass and full inertia tensor come straight from that model, so the
simulated robot and a controller's pinocchio model of the same URDF have the same
kinematics and inertias (``tests/test_quadruped_model.py`` checks it to 1e-6).

The collision geometry is simple, as the URDF's meshes are not needed for contact: a
box for the trunk, a capsule per leg segment (hip, thigh, shank) between the joint
origins, and the URDF's foot sphere. The legs collide with the ground and the plank,
not with each other. The ground's friction is ``FLOOR_FRICTION``.

Run ``python -m nocgym.assets`` to regenerate ``hyq.xml`` and
``anymal.xml`` next to this file; a test checks that the committed files are what this
script writes.
"""

from __future__ import annotations

import functools
import importlib.metadata
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from dm_control import mjcf

from nocgym.sim.scene import BRIGHT_ROOM, add_scene

ASSETS = Path(__file__).parent
PHYSICS_DT = 0.001  # s, written into the files; the env sets its own rate
GRAVITY = 9.81  # m/s^2
# Sliding friction 1.0 as the URDF's foot contact (<lateral_friction value="1"/>): rubber
# feet on a dry floor. Small torsional and rolling friction keep a resting foot still.
FLOOR_FRICTION = (1.0, 0.005, 0.0001)
# Collision groups: the robot (2) touches the ground and the plank (1), nothing else.
ROBOT_COLLISION = {"contype": 2, "conaffinity": 1}
GROUND_COLLISION = {"contype": 1, "conaffinity": 2}
LEGS = ("LF", "LH", "RF", "RH")


@dataclass(frozen=True)
class RobotSpec:
    """What the generator needs beyond the URDF: file, names and collision sizes."""

    name: str
    urdf: str  # path inside example-robot-data's robots/ folder
    joint_names: tuple[str, ...]  # 12, in pinocchio's order: LF, LH, RF, RH x HAA, HFE, KFE
    foot_links: tuple[str, ...]  # URDF links of the feet (frames in pinocchio), same order
    imu_frame: str  # pinocchio frame of the IMU
    trunk_half_size: tuple[float, float, float]  # m, collision box about the base origin
    trunk_offset: tuple[float, float, float]  # m, box centre in the base frame
    segment_radius: tuple[float, float, float]  # m, hip, thigh and shank capsules
    rgba: tuple[float, float, float, float]
    standing_pose: tuple[float, ...]  # rad, 12 joints: the pose of the "home" keyframe


def _joint_names(prefixes: tuple[str, ...], pattern: str) -> tuple[str, ...]:
    return tuple(pattern.format(leg=p, dof=d) for p in prefixes for d in ("haa", "hfe", "kfe"))


ROBOTS = {
    "hyq": RobotSpec(
        name="hyq",
        urdf="hyq_description/robots/hyq_no_sensors.urdf",
        joint_names=_joint_names(("lf", "lh", "rf", "rh"), "{leg}_{dof}_joint"),
        foot_links=("lf_foot", "lh_foot", "rf_foot", "rh_foot"),
        imu_frame="trunk_imu",
        # The trunk between the hip assemblies: HAA axes at x +-0.3735, y +-0.207 m.
        trunk_half_size=(0.47, 0.17, 0.08),
        trunk_offset=(0.0, 0.0, 0.0),
        segment_radius=(0.045, 0.04, 0.02),  # the URDF's lower leg cylinder: r 0.02 m
        rgba=(0.75, 0.75, 0.78, 1.0),
        # robot-facts.md 3a: HAA -0.2, HFE +-0.75, KFE -+1.5 (front/hind).
        standing_pose=(-0.2, 0.75, -1.5, -0.2, -0.75, 1.5, -0.2, 0.75, -1.5, -0.2, -0.75, 1.5),
    ),
    "anymal": RobotSpec(
        name="anymal",
        urdf="anymal_c_simple_description/urdf/anymal.urdf",
        joint_names=tuple(f"{leg}_{dof}" for leg in LEGS for dof in ("HAA", "HFE", "KFE")),
        foot_links=tuple(f"{leg}_FOOT" for leg in LEGS),
        imu_frame="imu_link",
        # The hull of the URDF's base collision box, HAA drive cylinders and faces.
        trunk_half_size=(0.525, 0.16, 0.09),
        trunk_offset=(0.0, 0.0, 0.0),
        segment_radius=(0.05, 0.045, 0.0175),  # the URDF's shank adapter: r 0.0175 m
        rgba=(0.85, 0.35, 0.2, 1.0),
        # HFE +-0.6, KFE -+1.0 (front/hind), HAA 0: knees bent, feet under the hips.
        standing_pose=(0.0, 0.6, -1.0, 0.0, -0.6, 1.0, 0.0, 0.6, -1.0, 0.0, -0.6, 1.0),
    ),
}


def robots_folder() -> Path:
    """The ``robots/`` folder of the installed example-robot-data distribution."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise RuntimeError(
            "example-robot-data is not installed; the quadruped models are built from its "
            "URDFs: pip install example-robot-data"
        ) from None
    for f in dist.files or ():
        parts = f.parts
        if "example-robot-data" in parts and "robots" in parts:
            i = parts.index("robots")
            if parts[i - 1] == "example-robot-data":
                return Path(dist.locate_file(Path(*parts[: i + 1])))
    raise RuntimeError(
        "example-robot-data is installed but holds no share/example-robot-data/robots "
        "folder; reinstall it"
    )


def urdf_path(robot: str) -> Path:
    """Path of the URDF that ``robot`` (``"hyq"`` or ``"anymal"``) is built from."""
    spec = _spec(robot)
    path = robots_folder() / spec.urdf
    if not path.is_file():
        raise RuntimeError(f"the {robot} URDF is missing from example-robot-data: {path}")
    return path


@functools.cache
def _cached_pinocchio_model(robot: str) -> pin.Model:
    return pin.buildModelFromUrdf(str(urdf_path(robot)), pin.JointModelFreeFlyer())


def pinocchio_model(robot: str) -> pin.Model:
    """Pinocchio's model of the robot's URDF with a free-flyer root (a fresh copy)."""
    return pin.Model(_cached_pinocchio_model(robot))


def gravity_compensation(
    model: pin.Model, data: pin.Data, q: np.ndarray, feet: Sequence[str]
) -> np.ndarray:
    """Joint torques that hold configuration ``q`` still on the given stance feet.

    Statics of the floating base: ``g(q) = S^T tau + J_c^T f`` with the generalized
    gravity ``g`` and the stacked foot-point Jacobians ``J_c``. The six base rows fix the
    foot forces ``f`` (the least-norm ones that carry the weight); the joint rows then
    give ``tau = g_j - J_cj^T f``. ``q`` is pinocchio's (quaternion x, y, z, w).
    """
    g = pin.computeGeneralizedGravity(model, data, q)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    jac = np.vstack(
        [
            pin.getFrameJacobian(
                model, data, model.getFrameId(f), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
            )[:3]
            for f in feet
        ]
    )
    base = jac[:, :6].T
    forces = base.T @ np.linalg.solve(base @ base.T, g[:6])  # least-norm solution
    return g[6:] - jac[:, 6:].T @ forces


def _spec(robot: str) -> RobotSpec:
    if robot not in ROBOTS:
        raise ValueError(f"unknown quadruped {robot!r}; use one of {sorted(ROBOTS)}")
    return ROBOTS[robot]


def _axis(model: pin.Model, j: int) -> np.ndarray:
    short = model.joints[j].shortname()
    for suffix, axis in (("RX", (1, 0, 0)), ("RY", (0, 1, 0)), ("RZ", (0, 0, 1))):
        if short.endswith(suffix):
            return np.array(axis, dtype=float)
    if "RevoluteUnaligned" in short:
        return np.asarray(model.joints[j].extract().axis, dtype=float)
    raise ValueError(f"joint {model.names[j]!r} is a {short}; only revolute joints are supported")


def _quat(rotation: np.ndarray) -> list[float]:
    q = pin.Quaternion(rotation)  # (x, y, z, w) storage
    return [q.w, q.x, q.y, q.z]


def _foot_sphere(urdf: Path, link: str) -> tuple[np.ndarray, float]:
    """Centre (in the foot link frame) and radius of the URDF's foot collision sphere."""
    root = ET.parse(urdf).getroot()
    for element in root.iter("link"):
        if element.get("name") != link:
            continue
        for collision in element.iter("collision"):
            sphere = collision.find("geometry/sphere")
            if sphere is None:
                continue
            origin = collision.find("origin")
            xyz = origin.get("xyz", "0 0 0") if origin is not None else "0 0 0"
            return np.array([float(v) for v in xyz.split()]), float(sphere.get("radius"))
    raise ValueError(f"the URDF {urdf.name} has no collision sphere on link {link!r}")


def foot_centre(robot: str, link: str) -> np.ndarray:
    """Centre of a foot sphere in its link's frame [m] (from the URDF)."""
    return _foot_sphere(urdf_path(robot), link)[0]


def foot_radius(robot: str) -> float:
    """Radius of the robot's foot spheres [m] (from the URDF)."""
    spec = _spec(robot)
    return _foot_sphere(urdf_path(robot), spec.foot_links[0])[1]


def _inertial(body: mjcf.Element, inertia: pin.Inertia) -> None:
    i = inertia.inertia
    body.add(
        "inertial",
        pos=list(inertia.lever),
        mass=float(inertia.mass),
        fullinertia=[i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]],
    )


def build_mjcf(robot: str) -> str:
    """The MJCF of ``robot`` on a floor, with the plank, goal marker, sensors and motors."""
    spec = _spec(robot)
    model = pinocchio_model(robot)
    urdf = urdf_path(robot)
    names = [model.names[j] for j in range(2, model.njoints)]
    if tuple(names) != spec.joint_names:
        raise ValueError(f"{robot}: the URDF's joints {names} are not {spec.joint_names}")

    root = mjcf.RootElement(model=robot)
    root.compiler.angle = "radian"
    root.compiler.inertiafromgeom = "false"
    root.option.timestep = PHYSICS_DT
    root.option.gravity = [0, 0, -GRAVITY]
    root.option.integrator = "implicitfast"
    root.visual.map.znear = 0.01
    add_scene(
        root,
        **BRIGHT_ROOM,
        floor_size=10,
        repeat=10,
        light={
            "name": "top",
            "pos": [0, 0, 6],
            "dir": [0, 0, -1],
            "cutoff": 70,
            "diffuse": [0.6] * 3,
        },
        friction=list(FLOOR_FRICTION),
        **GROUND_COLLISION,
    )
    world = root.worldbody
    # The plank that is pushed under one foot in the Stand task; the env keeps it below
    # the floor until then.
    plank = world.add("body", name="plank", mocap=True, pos=[0, 0, -1])
    plank.add(
        "geom",
        name="plank",
        type="box",
        size=[0.15, 0.1, 0.025],
        rgba=[0.65, 0.45, 0.25, 1],
        friction=list(FLOOR_FRICTION),
        **GROUND_COLLISION,
    )
    goal = world.add("body", name="goal", mocap=True, pos=[0, 0, 0])
    marker = {"contype": 0, "conaffinity": 0, "group": 2}
    green = [0.1, 0.75, 0.25, 0.45]
    goal.add("geom", name="goal", type="cylinder", size=[0.1, 0.002], rgba=green, **marker)
    goal.add(
        "geom",
        name="goal_heading",
        type="capsule",
        size=[0.015],
        fromto=[0, 0, 0.01, 0.3, 0, 0.01],
        rgba=[0.05, 0.45, 0.15, 0.9],
        **marker,
    )
    push = world.add("body", name="push", mocap=True, pos=[0, 0, -1])
    red = [0.9, 0.1, 0.1, 0.9]
    push.add(
        "geom",
        name="push",
        type="capsule",
        size=[0.02],
        fromto=[-0.6, 0, 0, -0.2, 0, 0],
        rgba=red,
        **marker,
    )

    dark = [0.15, 0.15, 0.18, 1]
    trunk = world.add("body", name="trunk", pos=[0, 0, 0])
    trunk.add("freejoint", name="root")
    _inertial(trunk, model.inertias[1])
    trunk.add(
        "geom",
        name="trunk",
        type="box",
        size=list(spec.trunk_half_size),
        pos=list(spec.trunk_offset),
        rgba=list(spec.rgba),
        friction=list(FLOOR_FRICTION),
        **ROBOT_COLLISION,
    )
    trunk.add("site", name="base", pos=[0, 0, 0], size=[0.01])
    # Trunk contact (a fall) shows as force on this slightly larger volume.
    trunk.add(
        "site",
        name="trunk_touch",
        type="box",
        size=[h + 0.01 for h in spec.trunk_half_size],
        pos=list(spec.trunk_offset),
        rgba=[0, 0, 0, 0],
    )
    imu = model.frames[model.getFrameId(spec.imu_frame)]
    if imu.parentJoint != 1:
        raise ValueError(f"{robot}: the IMU frame {spec.imu_frame!r} is not on the trunk")
    trunk.add(
        "site",
        name="imu",
        # Readings in the base frame (the robot's software rotates them there).
        pos=list(imu.placement.translation),
        size=[0.015],
    )
    trunk.add(
        "camera",
        name="track",
        mode="trackcom",
        pos=[0.6, -1.9, 0.7],  # looks at the trunk from the front right, 30 deg down
        xyaxes=[0.954, 0.301, 0, -0.101, 0.321, 0.942],
        fovy=45,
    )

    bodies = {1: trunk}
    segment = {1: 0}  # joints' place in the leg: 0 HAA, 1 HFE, 2 KFE
    for j in range(2, model.njoints):
        parent = model.parents[j]
        placement = model.jointPlacements[j]
        body = bodies[parent].add(
            "body",
            name=model.names[j].removesuffix("_joint") + "_link",
            pos=list(placement.translation),
            quat=_quat(placement.rotation),
        )
        lo, hi = model.lowerPositionLimit[j + 5], model.upperPositionLimit[j + 5]
        body.add(
            "joint",
            name=model.names[j],
            type="hinge",
            axis=list(_axis(model, j)),
            range=[lo, hi],
            limited=True,
            damping=float(model.damping[j + 4]),
        )
        _inertial(body, model.inertias[j])
        bodies[j] = body
        segment[j] = 0 if parent == 1 else segment[parent] + 1
        # The capsule from the parent joint to this joint is the parent's segment.
        if parent != 1:
            bodies[parent].add(
                "geom",
                name=model.names[parent].removesuffix("_joint") + "_segment",
                type="capsule",
                size=[spec.segment_radius[segment[parent]]],
                fromto=[0, 0, 0, *placement.translation],
                rgba=list(spec.rgba) if segment[parent] == 0 else dark,
                friction=list(FLOOR_FRICTION),
                **ROBOT_COLLISION,
            )
    for leg, link in zip(LEGS, spec.foot_links, strict=True):
        frame = model.frames[model.getFrameId(link)]
        shank = bodies[frame.parentJoint]
        centre_local, radius = _foot_sphere(urdf, link)
        centre = frame.placement.act(centre_local)
        knee = model.names[frame.parentJoint].removesuffix("_joint")
        # The shank ends a foot radius short of the sphere centre, so that only the
        # foot touches the ground in stance.
        end = centre * (1.0 - radius / np.linalg.norm(centre))
        shank.add(
            "geom",
            name=knee + "_segment",
            type="capsule",
            size=[spec.segment_radius[2]],
            fromto=[0, 0, 0, *end],
            rgba=dark,
            friction=list(FLOOR_FRICTION),
            **ROBOT_COLLISION,
        )
        shank.add(
            "geom",
            name=f"{leg.lower()}_foot",
            type="sphere",
            size=[radius],
            pos=list(centre),
            rgba=[0.1, 0.1, 0.1, 1],
            friction=list(FLOOR_FRICTION),
            **ROBOT_COLLISION,
        )
        shank.add(
            "site",
            name=f"{leg.lower()}_foot",
            pos=list(frame.placement.translation),
            quat=_quat(frame.placement.rotation),
            size=[0.01],
        )
        # The touch sensor counts contacts inside this volume: the foot and a margin.
        shank.add(
            "site",
            name=f"{leg.lower()}_touch",
            type="sphere",
            pos=list(centre),
            size=[1.25 * radius],
            rgba=[0, 0, 0, 0],
        )

    for name in spec.joint_names:
        root.actuator.add("motor", name=name, joint=name, gear=[1])
    for name in spec.joint_names:
        root.sensor.add("jointpos", name=f"{name}_pos", joint=name)
    # Velocity sensors after the positions, so a profile can difference the encoders.
    for name in spec.joint_names:
        root.sensor.add("jointvel", name=f"{name}_vel", joint=name)
    for name in spec.joint_names:
        root.sensor.add("actuatorfrc", name=f"{name}_torque", actuator=name)
    root.sensor.add("gyro", name="imu_gyro", site="imu")
    root.sensor.add("accelerometer", name="imu_accel", site="imu")
    # The base state estimate: the true base state, which the profile's sensor models
    # turn into an estimate with the error characteristics of the robot's estimator.
    root.sensor.add("framepos", name="base_pos", objtype="site", objname="base")
    root.sensor.add("framequat", name="base_quat", objtype="site", objname="base")
    root.sensor.add("velocimeter", name="base_linvel", site="base")
    root.sensor.add("gyro", name="base_angvel", site="base")
    for leg in LEGS:
        root.sensor.add("touch", name=f"{leg.lower()}_touch", site=f"{leg.lower()}_touch")
    root.sensor.add("touch", name="trunk_touch", site="trunk_touch")
    # Loaded in plain MuJoCo, the model starts at qpos0 with the base in the floor; the
    # "home" keyframe stands it on its feet (mj_resetDataKeyframe).
    height = standing_height(robot, spec.standing_pose)
    root.keyframe.add(
        "key", name="home", qpos=[0.0, 0.0, height, 1.0, 0.0, 0.0, 0.0, *spec.standing_pose]
    )
    return root.to_xml_string(precision=12)


def standing_height(robot: str, pose: tuple[float, ...]) -> float:
    """Base height at which the lowest foot sphere of ``pose`` touches flat ground [m]."""
    spec, model = _spec(robot), pinocchio_model(robot)
    data = model.createData()
    q = np.r_[np.zeros(3), 0.0, 0.0, 0.0, 1.0, pose]
    pin.framesForwardKinematics(model, data, q)
    lowest = min(
        float(data.oMf[model.getFrameId(link)].act(foot_centre(robot, link))[2])
        for link in spec.foot_links
    )
    return -lowest + foot_radius(robot)


def mjcf_path(robot: str) -> Path:
    """The committed MJCF file of ``robot``."""
    _spec(robot)
    return ASSETS / f"{robot}.xml"


def load_mjcf(robot: str) -> str:
    """The committed MJCF of ``robot`` (what ``build_mjcf`` writes)."""
    return mjcf_path(robot).read_text()


def main() -> None:
    for robot in ROBOTS:
        path = mjcf_path(robot)
        path.write_text(build_mjcf(robot))
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
