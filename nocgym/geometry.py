"""Rotations and angles shared by the envs, controllers and estimators.

Conventions:
- Quaternions are MuJoCo's ``(w, x, y, z)``, scalar first, and unit unless said
  otherwise; ``q`` and ``-q`` are the same rotation.
- Rotation matrices act on column vectors: ``R`` of a body is world <- body.
- Euler angles are Z-Y-X: ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``, passed and returned in
  the order ``(roll, pitch, yaw)`` [rad]; pitch lies in [-pi/2, pi/2].
- ``so3_exp`` and ``so3_log`` map rotation vectors (axis times angle [rad]) to matrices
  and back.

These run inside env steps and control loops, on one rotation at a time: plain ``math``
on the elements, which keeps the dtype of the input (float32 observations give float32
arithmetic). ``skew``, ``so3_exp``, ``so3_log`` and ``quat_angle`` also take stacks
(leading axes), computed with numpy for the batched filters and metrics.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation


# -- angles ---------------------------------------------------------------------------
def wrap_angle(angle: float, near: float = 0.0) -> float:
    """``angle`` plus a multiple of 2 pi, in [near - pi, near + pi) (continuous headings)."""
    return near + (angle - near + math.pi) % (2 * math.pi) - math.pi


# -- vectors --------------------------------------------------------------------------
def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of 3-vectors (np.cross costs ten times more at this size)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices (..., 3, 3) of vectors (..., 3): ``skew(a) @ b = a x b``."""
    v = np.asarray(v)
    if v.ndim == 1:
        return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


# -- SO(3) ----------------------------------------------------------------------------
def so3_exp(w: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of rotation vectors (..., 3) [rad] (Rodrigues)."""
    w = np.asarray(w)
    k = skew(w)
    if w.ndim == 1:
        a = math.sqrt(float(w @ w))
        if a < 1e-9:
            return np.eye(3) + k
        return np.eye(3) + math.sin(a) / a * k + (1 - math.cos(a)) / (a * a) * (k @ k)
    a = np.linalg.norm(w, axis=-1)[..., None, None]
    small = a < 1e-8
    a_safe = np.where(small, 1.0, a)
    s = np.where(small, 1.0, np.sin(a_safe) / a_safe)
    c = np.where(small, 0.5, (1.0 - np.cos(a_safe)) / (a_safe * a_safe))
    return np.eye(3) + s * k + c * (k @ k)


def so3_log(r: np.ndarray) -> np.ndarray:
    """Rotation vectors (..., 3) [rad] of rotation matrices (..., 3, 3); angles in [0, pi]."""
    r = np.asarray(r)
    if r.ndim > 2:
        flat = r.reshape(-1, 3, 3)
        return Rotation.from_matrix(flat).as_rotvec().reshape(*r.shape[:-2], 3)
    c = min(1.0, max(-1.0, (np.trace(r) - 1.0) / 2))
    if c < 0.0:
        # Towards a half turn sin(a) vanishes and the skew part loses the axis: take it
        # from the quaternion, which stays well conditioned there.
        q = matrix_to_quat(r)
        n = math.sqrt(float(q[1:] @ q[1:]))
        return q[1:] * (2 * math.atan2(n, q[0]) / n)
    a = math.acos(c)
    v = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    if a < 1e-6:
        return v / 2
    return v * (a / (2 * math.sin(a)))


def rotation_angle(r: np.ndarray) -> float:
    """Angle [rad] in [0, pi] of the rotation matrix ``r``."""
    return math.acos(min(1.0, max(-1.0, (np.trace(r) - 1.0) / 2)))


def angle_between(r1: np.ndarray, r2: np.ndarray) -> float:
    """Angle [rad] of the rotation ``r1.T @ r2`` between two rotation matrices."""
    return rotation_angle(r1.T @ r2)


# -- quaternions ----------------------------------------------------------------------
def _parts(q: np.ndarray) -> Sequence:
    """The components of ``q``, as plain floats when that loses nothing (the same
    arithmetic as on float64 scalars, only faster); float32 ones stay float32."""
    if isinstance(q, np.ndarray) and q.dtype == np.float64:
        return q.tolist()
    return q


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of the unit quaternion ``q``."""
    w, x, y, z = _parts(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat(r: np.ndarray) -> np.ndarray:
    """Unit quaternion, ``w >= 0``, of the rotation matrix ``r`` (MuJoCo's mju_mat2Quat)."""
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(r, dtype=np.float64).ravel())
    return q if q[0] >= 0 else -q


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b``: the rotation ``b``, then ``a``."""
    w1, x1, y1, z1 = _parts(a)
    w2, x2, y2, z2 = _parts(b)
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def quat_angle(q1: np.ndarray, q2: np.ndarray) -> float | np.ndarray:
    """Angle [rad] in [0, pi] of the rotation between unit quaternions (..., 4).

    ``2 acos |q1 . q2|``: within about 1e-8 rad of the truth near zero.
    """
    q1, q2 = np.asarray(q1), np.asarray(q2)
    if q1.ndim == 1 and q2.ndim == 1:
        return 2.0 * math.acos(min(1.0, abs(float(q1 @ q2))))
    dots = np.abs(np.einsum("...i,...i->...", q1, q2))
    return 2.0 * np.arccos(np.clip(dots, 0.0, 1.0))


def quat_yaw(q: np.ndarray) -> float:
    """Heading [rad] of the unit quaternion ``q``: its Z-Y-X yaw."""
    w, x, y, z = _parts(q)
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def quat_tilt(q: np.ndarray) -> float:
    """Angle [rad] between the body z axis of the unit quaternion ``q`` and the world's."""
    _, x, y, _ = _parts(q)
    return math.acos(max(-1.0, min(1.0, 1 - 2 * (x * x + y * y))))


# -- Z-Y-X Euler angles ---------------------------------------------------------------
# Within about 5e-8 rad of pitch +-pi/2 (gimbal lock) only yaw -+ roll is defined and
# the general formulas divide rounding errors by cos(pitch): there roll is set to 0.
_LOCK = 1.0 - 1e-15


def quat_to_euler(q: np.ndarray) -> tuple[float, float, float]:
    """Roll, pitch, yaw [rad] of the unit quaternion ``q`` (roll 0 at gimbal lock)."""
    w, x, y, z = _parts(q)
    s = max(-1.0, min(1.0, 2 * (w * y - z * x)))
    if abs(s) > _LOCK:
        return 0.0, math.asin(s), math.atan2(2 * (w * z - x * y), 1 - 2 * (x * x + z * z))
    return (
        math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)),
        math.asin(s),
        math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)),
    )


def matrix_to_euler(r: np.ndarray) -> tuple[float, float, float]:
    """Roll, pitch, yaw [rad] of the rotation matrix ``r`` (roll 0 at gimbal lock)."""
    s = max(-1.0, min(1.0, r[2, 0]))
    if abs(s) > _LOCK:
        return 0.0, -math.asin(s), math.atan2(-r[0, 1], r[1, 1])
    return math.atan2(r[2, 1], r[2, 2]), -math.asin(s), math.atan2(r[1, 0], r[0, 0])


def euler_to_quat(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Unit quaternion of the Z-Y-X angles [rad]."""
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def euler_to_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rotation matrix ``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` of the Z-Y-X angles [rad]."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def euler_rate_matrix(roll: float, pitch: float) -> np.ndarray:
    """``E`` with the body-frame angular velocity ``omega = E @ (roll, pitch, yaw)_dot``.

    Singular at ``pitch = +-pi/2``.
    """
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    return np.array([[1.0, 0.0, -sp], [0.0, cr, sr * cp], [0.0, -sr, cr * cp]])


def euler_rates(attitude: np.ndarray, gyro: np.ndarray) -> np.ndarray:
    """Euler angle rates [rad/s] from the body-frame angular velocity: ``E^-1 @ gyro``."""
    return np.linalg.solve(euler_rate_matrix(attitude[0], attitude[1]), np.asarray(gyro))


def body_rates(attitude: np.ndarray, rates: np.ndarray) -> np.ndarray:
    """Body-frame angular velocity [rad/s] (what a gyro shows) from Euler angle rates."""
    return euler_rate_matrix(attitude[0], attitude[1]) @ np.asarray(rates)
