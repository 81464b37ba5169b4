"""The quadruped model of the solvers, built from the same URDF as the simulated robot.

``quadruped_model(spec, contact)`` reads the URDF the env names (``env.nominal_model()``)
with pinocchio and hands its kinematic tree, inertias and foot spheres to the compiled
``QuadrupedModel`` (rigid-body dynamics and their analytical derivatives by pinocchio,
the smooth contact model of thesis eq. 3.34 at the feet).

The state (36) is ``[p, roll, pitch, yaw, q_j, v, w, dq_j]``: base position in the world,
Z-Y-X angles base to world (``R = Rz(yaw) Ry(pitch) Rx(roll)``), the 12 joint angles in
pinocchio's order (LF, LH, RF, RH; HAA, HFE, KFE), then pinocchio's free-flyer twist,
linear and angular velocity in the base frame, and the joint rates. This is eq. 3.32 with
the pose and twist blocks in pinocchio's order. The input is the 12 joint torques.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from nocgym.controllers import _nmpc
from nocgym.geometry import quat_to_euler

if TYPE_CHECKING:
    from nocgym.specs import QuadrupedNominalModel

NJ = 12
NQ = 6 + NJ
NX = 2 * NQ
#: State indices of the Z-Y-X angles.
ROLL, PITCH, YAW = 3, 4, 5

_JOINT_TYPES = {
    "JointModelFreeFlyer": "free",
    "JointModelRX": "rx",
    "JointModelRY": "ry",
    "JointModelRZ": "rz",
    "JointModelRevoluteUnaligned": "revolute",
}


def contact_model(config: dict[str, Any]) -> _nmpc.ContactModel:
    """The contact parameters of a cost file's ``[contact]`` table."""
    return _nmpc.ContactModel(
        float(config["stiffness"]),
        float(config["stiffness_sharpness"]),
        float(config["damping"]),
        float(config["damping_sharpness"]),
    )


def quadruped_model(
    spec: QuadrupedNominalModel, contact: _nmpc.ContactModel
) -> _nmpc.QuadrupedModel:
    """The solvers' model of the robot ``spec`` describes (its URDF, with a free flyer)."""
    model = pin.buildModelFromUrdf(spec.urdf, pin.JointModelFreeFlyer())
    types, axes = [], []
    for j in model.joints[1:]:
        name = j.shortname()
        if name not in _JOINT_TYPES:
            raise ValueError(f"{spec.urdf}: joint type {name} is not supported")
        types.append(_JOINT_TYPES[name])
        axes.append(
            np.asarray(j.extract().axis, float) if name.endswith("Unaligned") else np.zeros(3)
        )
    if model.nv != NQ:
        raise ValueError(f"{spec.urdf}: expected 6 + {NJ} velocities, the model has {model.nv}")
    names = [model.names[i] for i in range(2, model.njoints)]
    if tuple(names) != tuple(spec.joint_names):
        raise ValueError(f"{spec.urdf}: joint order {names} differs from the env's")
    feet_joints, feet_offsets = [], []
    for frame_name, centre in zip(spec.foot_frames, spec.foot_centres, strict=True):
        if not model.existFrame(frame_name):
            raise ValueError(f"{spec.urdf}: no frame {frame_name!r} for a foot")
        frame = model.frames[model.getFrameId(frame_name)]
        feet_joints.append(int(frame.parentJoint))
        feet_offsets.append(frame.placement.act(np.asarray(centre, dtype=float)))
    placements = model.jointPlacements[1:]
    inertias = model.inertias[1:]
    return _nmpc.QuadrupedModel(
        parents=[int(p) for p in model.parents[1:]],
        types=types,
        axes=axes,
        rotations=[np.asarray(p.rotation) for p in placements],
        translations=[np.asarray(p.translation) for p in placements],
        masses=[float(i.mass) for i in inertias],
        coms=[np.asarray(i.lever) for i in inertias],
        inertias=[np.asarray(i.inertia) for i in inertias],
        foot_joints=feet_joints,
        foot_offsets=feet_offsets,
        foot_radius=spec.foot_radius,
        gravity=spec.gravity,
        contact=contact,
    )


def state_of(
    position: np.ndarray,
    quat_wxyz: np.ndarray,
    joints: np.ndarray,
    linear_velocity: np.ndarray,
    angular_velocity: np.ndarray,
    joint_rates: np.ndarray,
) -> np.ndarray:
    """The model state of a base pose and twist (base frame) and the joints."""
    angles = quat_to_euler(np.asarray(quat_wxyz).tolist())  # in double, also from float32
    return np.concatenate(
        [position, angles, joints, linear_velocity, angular_velocity, joint_rates]
    ).astype(np.float64)
