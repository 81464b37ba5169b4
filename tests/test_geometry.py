"""nocgym.geometry against scipy's Rotation, its own round trips and the edge cases."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from nocgym import geometry as g

N = 200


def _rotations(seed: int, n: int = N) -> Rotation:
    return Rotation.random(n, random_state=seed)


def _wxyz(r: Rotation) -> np.ndarray:
    return r.as_quat()[..., [3, 0, 1, 2]]


def _same_rotation(q1: np.ndarray, q2: np.ndarray, atol: float = 1e-12) -> None:
    """q1 == +-q2."""
    sign = 1.0 if float(q1 @ q2) >= 0 else -1.0
    np.testing.assert_allclose(q1, sign * q2, rtol=0, atol=atol)


# -- agreement with scipy ---------------------------------------------------------------
def test_quaternion_and_matrix_conversions_agree_with_scipy():
    rots = _rotations(1)
    for q, m in zip(_wxyz(rots), rots.as_matrix(), strict=True):
        np.testing.assert_allclose(g.quat_to_matrix(q), m, rtol=0, atol=1e-14)
        q_back = g.matrix_to_quat(m)
        assert q_back[0] >= 0
        _same_rotation(q_back, q, atol=1e-14)


def test_euler_angles_agree_with_scipy():
    rots = _rotations(2)
    # scipy's intrinsic "ZYX" is R = Rz(yaw) Ry(pitch) Rx(roll), returned (yaw, pitch, roll).
    ypr = rots.as_euler("ZYX")
    for q, m, (yaw, pitch, roll) in zip(_wxyz(rots), rots.as_matrix(), ypr, strict=True):
        np.testing.assert_allclose(g.quat_to_euler(q), (roll, pitch, yaw), rtol=0, atol=1e-12)
        np.testing.assert_allclose(g.matrix_to_euler(m), (roll, pitch, yaw), rtol=0, atol=1e-12)
        _same_rotation(g.euler_to_quat(roll, pitch, yaw), q, atol=1e-14)
        np.testing.assert_allclose(g.euler_to_matrix(roll, pitch, yaw), m, rtol=0, atol=1e-14)
        assert g.quat_yaw(q) == pytest.approx(yaw, abs=1e-12)


def test_so3_maps_agree_with_scipy_one_by_one_and_stacked():
    rng = np.random.default_rng(3)
    axes = Rotation.random(N, random_state=3).apply([0.0, 0.0, 1.0])
    w = axes * rng.choice([1e-10, 1e-4, 0.1, 1.0, 2.0, 3.0, 3.14], size=(N, 1))
    m = Rotation.from_rotvec(w).as_matrix()
    np.testing.assert_allclose(g.so3_exp(w), m, rtol=0, atol=1e-14)
    np.testing.assert_allclose(g.so3_log(m), w, rtol=0, atol=1e-12)
    for wi, mi in zip(w, m, strict=True):
        np.testing.assert_allclose(g.so3_exp(wi), mi, rtol=0, atol=1e-14)
        np.testing.assert_allclose(g.so3_log(mi), wi, rtol=0, atol=1e-12)


def test_products_and_angles_agree_with_scipy():
    a, b = _rotations(4), _rotations(5)
    qa, qb = _wxyz(a), _wxyz(b)
    relative = (a.inv() * b).magnitude()
    for i in range(N):
        _same_rotation(g.quat_multiply(qa[i], qb[i]), _wxyz(a[i] * b[i]), atol=1e-14)
        assert g.quat_angle(qa[i], qb[i]) == pytest.approx(relative[i], abs=1e-7)
        ma, mb = a[i].as_matrix(), b[i].as_matrix()
        assert g.angle_between(ma, mb) == pytest.approx(relative[i], abs=1e-7)
        assert g.rotation_angle(ma) == pytest.approx(a[i].magnitude(), abs=1e-7)
        tilt = math.acos(np.clip(ma[2, 2], -1.0, 1.0))  # body z against world z
        assert g.quat_tilt(qa[i]) == pytest.approx(tilt, abs=1e-7)
    np.testing.assert_allclose(g.quat_angle(qa, qb), relative, rtol=0, atol=1e-7)


def test_skew_is_the_cross_product():
    rng = np.random.default_rng(6)
    a, b = rng.normal(size=(N, 3)), rng.normal(size=(N, 3))
    expected = np.cross(a, b)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", g.skew(a), b), expected, atol=1e-14)
    for ai, bi, ci in zip(a, b, expected, strict=True):
        np.testing.assert_allclose(g.skew(ai) @ bi, ci, atol=1e-14)
        np.testing.assert_allclose(g.cross(ai, bi), ci, atol=1e-14)
    np.testing.assert_array_equal(g.skew(a[0]), g.skew(a[:1])[0])


# -- round trips -------------------------------------------------------------------------
def test_round_trips():
    rng = np.random.default_rng(7)
    rots = _rotations(8)
    for q, m in zip(_wxyz(rots), rots.as_matrix(), strict=True):
        _same_rotation(g.matrix_to_quat(g.quat_to_matrix(q)), q, atol=1e-14)
        np.testing.assert_allclose(g.so3_exp(g.so3_log(m)), m, rtol=0, atol=1e-13)
    for _ in range(N):
        angles = rng.uniform([-math.pi, -1.5, -math.pi], [math.pi, 1.5, math.pi])
        back = g.quat_to_euler(g.euler_to_quat(*angles))
        np.testing.assert_allclose(back, angles, rtol=0, atol=1e-12)
        back = g.matrix_to_euler(g.euler_to_matrix(*angles))
        np.testing.assert_allclose(back, angles, rtol=0, atol=1e-12)


def test_euler_rates_invert_body_rates_and_match_finite_differences():
    rng = np.random.default_rng(9)
    h = 1e-6
    for _ in range(50):
        att = rng.uniform([-1.0, -1.2, -math.pi], [1.0, 1.2, math.pi])
        rates = rng.normal(size=3)
        omega = g.body_rates(att, rates)
        np.testing.assert_allclose(g.euler_rates(att, omega), rates, rtol=0, atol=1e-12)
        # omega = R' dR/dt in the body frame.
        r_plus = g.euler_to_matrix(*(att + h * rates))
        r_minus = g.euler_to_matrix(*(att - h * rates))
        dr = (r_plus - r_minus) / (2 * h)
        w_hat = g.euler_to_matrix(*att).T @ dr
        np.testing.assert_allclose([w_hat[2, 1], w_hat[0, 2], w_hat[1, 0]], omega, atol=1e-8)


# -- edge cases --------------------------------------------------------------------------
def test_identity():
    identity = np.array([1.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(g.quat_to_matrix(identity), np.eye(3))
    np.testing.assert_array_equal(g.matrix_to_quat(np.eye(3)), identity)
    np.testing.assert_array_equal(g.so3_exp(np.zeros(3)), np.eye(3))
    np.testing.assert_array_equal(g.so3_log(np.eye(3)), np.zeros(3))
    np.testing.assert_array_equal(g.so3_exp(np.zeros((2, 3))), np.stack([np.eye(3)] * 2))
    assert g.quat_to_euler(identity) == (0.0, 0.0, 0.0)
    assert g.matrix_to_euler(np.eye(3)) == (0.0, 0.0, 0.0)
    assert g.quat_angle(identity, -identity) == 0.0
    assert g.angle_between(np.eye(3), np.eye(3)) == 0.0
    assert g.quat_yaw(identity) == 0.0 and g.quat_tilt(identity) == 0.0


@pytest.mark.parametrize(
    "axis",
    [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (1.0, 1.0, 0.0), (0.3, -0.5, 0.8)],
)
@pytest.mark.parametrize("angle", [math.pi, math.pi - 1e-9, math.pi - 1e-4, 3.0])
def test_rotations_near_a_half_turn(axis, angle):
    n = np.asarray(axis) / np.linalg.norm(axis)
    m = Rotation.from_rotvec(angle * n).as_matrix()
    w = g.so3_log(m)
    assert np.linalg.norm(w) == pytest.approx(angle, abs=1e-12)
    np.testing.assert_allclose(g.so3_exp(w), m, rtol=0, atol=1e-14)
    if angle < math.pi:  # at exactly pi, w and -w are the same rotation
        np.testing.assert_allclose(w, angle * n, rtol=0, atol=1e-12)
        np.testing.assert_allclose(g.so3_log(m[None])[0], angle * n, rtol=0, atol=1e-12)
    assert g.rotation_angle(m) == pytest.approx(angle, abs=1e-7)
    q = g.matrix_to_quat(m)
    _same_rotation(g.matrix_to_quat(g.quat_to_matrix(q)), q, atol=1e-14)
    assert g.quat_angle(q, np.array([1.0, 0.0, 0.0, 0.0])) == pytest.approx(angle, abs=1e-7)


@pytest.mark.parametrize("pitch", [math.pi / 2, -math.pi / 2])
def test_gimbal_lock(pitch):
    # Roll and yaw share one axis there: the angles come back as some pair that makes
    # the same rotation, with the pitch exact.
    rng = np.random.default_rng(10)
    for _ in range(20):
        roll, yaw = rng.uniform(-math.pi, math.pi, size=2)
        q = g.euler_to_quat(roll, pitch, yaw)
        m = g.euler_to_matrix(roll, pitch, yaw)
        for angles in (g.quat_to_euler(q), g.matrix_to_euler(m)):
            assert angles[1] == pytest.approx(pitch, abs=1e-7)
            np.testing.assert_allclose(g.euler_to_matrix(*angles), m, rtol=0, atol=1e-7)
        assert g.quat_tilt(q) == pytest.approx(math.pi / 2, abs=1e-7)


def test_wrap_at_plus_minus_pi():
    pi = math.pi
    assert g.wrap_angle(pi) == -pi
    assert g.wrap_angle(-pi) == -pi
    assert g.wrap_angle(0.0) == 0.0
    assert g.wrap_angle(3 * pi) == pytest.approx(-pi)
    assert g.wrap_angle(pi - 1e-12) == pytest.approx(pi - 1e-12, abs=1e-15)
    assert g.wrap_angle(-pi + 1e-12) == pytest.approx(-pi + 1e-12, abs=1e-15)
    assert g.wrap_angle(2 * pi + 0.5) == pytest.approx(0.5)
    assert g.wrap_angle(7.0, near=10.0) == 7.0
    assert g.wrap_angle(-3.0, near=3.0) == pytest.approx(-3.0 + 2 * pi)
    assert g.wrap_angle(0.0, near=pi) == 0.0
    rng = np.random.default_rng(11)
    for a, near in rng.uniform(-50.0, 50.0, size=(N, 2)):
        # The default is the plain (a + pi) mod 2 pi - pi, bit for bit.
        assert g.wrap_angle(a) == (a + pi) % (2 * pi) - pi
        w = g.wrap_angle(a, near)
        assert near - pi <= w < near + pi + 1e-12
        assert math.remainder(w - a, 2 * pi) == pytest.approx(0.0, abs=1e-12)


def test_single_precision_stays_single():
    q = _wxyz(_rotations(12, 1))[0].astype(np.float32)
    assert g.quat_to_matrix(q).dtype == np.float32
    np.testing.assert_allclose(g.quat_to_matrix(q), g.quat_to_matrix(q.astype(float)), atol=1e-6)
