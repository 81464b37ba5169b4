"""The fiducial visual-inertial EKF of thesis Paper VII (RCARS), robocentric.

State (eq. 4.28-4.29), with right (body-side) error rotations ``R = R_hat Exp(dtheta)``:

| block | symbol | meaning | error dims |
|---|---|---|---|
| ``r`` | B r_WB | IMU position, in the IMU frame | 0-2 |
| ``v`` | B v_B | IMU velocity, in the IMU frame | 3-5 |
| ``R`` | R_WB | attitude in a gravity-aligned inertial frame W | 6-8 |
| ``bf``, ``bw`` | | accelerometer and gyro biases | 9-11, 12-14 |
| ``rv``, ``Rv`` | B r_BV, R_VB | camera-IMU extrinsics | 15-17, 18-20 |
| per tag | V r_VT, R_TV | tag pose relative to the camera | 21 + 6 i + 0-5 |

Prediction (eq. 4.30-4.36) integrates each IMU interval as a rigid motion with the
interval's mean rate and the specific force turned by half the interval's rotation (the
rig moves, then every tag moves the other way in the camera frame). Its error-state
Jacobian has a fixed structure::

    Phi = [[A, 0], [C, I_N (x) D]]    A: 21 x 21, C: 6N x 21, D: 6 x 6 shared by all tags

because a tag's error dynamics depend only on the IMU state, the extrinsics and that tag,
and every tag turns with the same camera rate. The filter keeps the mean current at the
IMU rate and composes the samples' Phi in this structure; the covariance is propagated
once per camera frame (``flush``), P <- Phi P Phi' + Q, in O(n^2 27) instead of the
dense O(n^3) per sample, with Q the window's noise injected at its midpoint (midpoint
rule for the Van Loan integral).

Update (eq. 4.37): the 8-D corner reprojection innovation of every detected tag; a
tag's corners depend only on its own state, so H is block-sparse (8 x 6 per tag) and the
gain needs only P's columns of the seen tags. Joseph form, then error injection with the
reset Jacobian of the rotation errors. New tags enter from the detector's PnP pose
(OpenCV ``SOLVEPNP_IPPE_SQUARE``) with a large, uncorrelated covariance (robocentric:
the relative pose is measured directly).

Bad input is refused and counted by reason in ``rejected`` (logged once per reason at
WARNING, then at DEBUG): ``nan`` (non-finite corners), ``unknown_id``, ``duplicate_id``,
``outside_image``, ``degenerate`` (corners not a convex quadrilateral of the printed
order), ``behind_camera``, ``outlier`` (innovation failed the chi-square gate),
``pnp_failed``, ``ambiguous_pose`` (a new tag whose PnP tilt could be the mirrored one
waits for a clearer view), ``state_full``, ``imu_nan`` and ``numerical`` (a non-finite
update, undone); ``tag_restarted`` counts tags that failed the gate in
``max_tag_outliers`` frames in a row and were re-initialized. The filter never outputs
NaN.

``structured=False`` runs the same update through filterpy's dense
``ExtendedKalmanFilter.update`` (the reference the structured algebra is tested against).
"""

from __future__ import annotations

import logging
import math
from collections import Counter
from dataclasses import dataclass, fields
from typing import Any

import cv2
import numpy as np
from filterpy.kalman import ExtendedKalmanFilter
from scipy.linalg import cho_factor, cho_solve
from scipy.stats import chi2

from nocgym.geometry import cross, skew, so3_exp
from nocgym.tags import TAG_IDS, tag_corners

logger = logging.getLogger("nocgym.estimation")

NA = 21  # IMU state and extrinsics
R_, V_, TH, BF, BW, RV, THV = (slice(3 * k, 3 * k + 3) for k in range(7))
GRAVITY = np.array([0.0, 0.0, -9.81])


def _template() -> np.ndarray:
    """The constant entries of the continuous error-state Jacobian's IMU block."""
    F = np.zeros((NA, NA))
    F[R_, V_] = np.eye(3)
    F[V_, BF] = -np.eye(3)
    F[TH, BW] = -np.eye(3)
    return F


@dataclass(frozen=True)
class EKFConfig:
    """Tuning of the filter. Noise densities are continuous-time (data-sheet units).

    IMU noise and bias walks come from the spec sheet (``from_nominal``); the walks of
    the IMU position, tags and extrinsics are the small extra noises Paper VII adds to
    excite the state and absorb discretization errors.
    """

    pixel_noise: float = 1.0  # px, corner std assumed by the update
    accel_noise: float = 2.0e-3  # m/s^2/sqrt(Hz)
    accel_bias_walk: float = 3.0e-3  # m/s^3/sqrt(Hz)
    gyro_noise: float = 1.7e-4  # rad/s/sqrt(Hz)
    gyro_bias_walk: float = 2.0e-5  # rad/s^2/sqrt(Hz)
    position_walk: float = 1e-3  # m/sqrt(s), w_r
    tag_position_walk: float = 2e-4  # m/sqrt(s), w_rt
    tag_angle_walk: float = 2e-4  # rad/sqrt(s), w_qt
    extrinsic_position_walk: float = 1e-4  # m/sqrt(s), w_rv
    extrinsic_angle_walk: float = 1e-4  # rad/sqrt(s), w_qv
    init_velocity_std: float = 0.05  # m/s (the rig starts still)
    init_attitude_std: float = 0.02  # rad, roll and pitch from gravity
    init_accel_bias_std: float = 0.05  # m/s^2
    init_gyro_bias_std: float = 0.01  # rad/s
    init_extrinsic_position_std: float = 0.01  # m
    init_extrinsic_angle_std: float = 0.01  # rad
    init_tag_position_std: float = 0.02  # m, plus init_tag_position_rel of the distance
    init_tag_position_rel: float = 0.03
    init_tag_angle_std: float = 0.1  # rad
    gate_probability: float = 1e-6  # of rejecting a consistent tag (8-DoF chi-square)
    init_ambiguity: float = 4.0  # a new tag waits for a view whose PnP is this unambiguous
    max_tag_outliers: int = 5  # frames a tag may fail the gate in a row before it restarts
    reobservation_gap: float = 10.0  # s unseen after which a sighting is a loop closure
    estimate_extrinsics: bool = True
    max_tags: int = 64
    tag_ids: tuple[int, ...] | None = None  # ids that may appear; None: any 36h11 id
    # Surveyed tags (id -> workspace position, rotation ws <- tag): the workspace
    # estimate hangs on one of them until the reference tag is seen (Paper VII's option).
    known_tags: dict[int, tuple[np.ndarray, np.ndarray]] | None = None
    structured: bool = True

    @classmethod
    def from_nominal(cls, model: Any, **overrides: Any) -> EKFConfig:
        """IMU noise from a spec sheet (``FiducialNominalModel``-like), other fields default."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            raise ValueError(f"unknown EKF settings {unknown}; known: {sorted(known)}")
        base = {
            "accel_noise": model.accel_noise_density or 1e-3,
            "accel_bias_walk": model.accel_bias_density or 1e-4,
            "gyro_noise": model.gyro_noise_density or 1e-4,
            "gyro_bias_walk": model.gyro_bias_density or 1e-5,
            "init_accel_bias_std": max(model.accel_bias_init, 0.01),
            "init_gyro_bias_std": max(model.gyro_bias_init, 0.002),
            "pixel_noise": max(2.0 * model.pixel_noise, 0.5),
            "known_tags": getattr(model, "tag_map", None),
        }
        return cls(**{**base, **overrides})


class _Transition:
    """A structured error-state transition Phi = [[A, 0], [C, I_N (x) D]]."""

    __slots__ = ("A", "C", "D")

    def __init__(self, A: np.ndarray, C: np.ndarray, D: np.ndarray) -> None:
        self.A, self.C, self.D = A, C, D

    @classmethod
    def identity(cls, n_tags: int) -> _Transition:
        return cls(np.eye(NA), np.zeros((n_tags, 6, NA)), np.eye(6))

    def then(self, later: _Transition) -> _Transition:
        """``later`` after ``self``."""
        return _Transition(later.A @ self.A, later.C @ self.A + later.D @ self.C, later.D @ self.D)

    def apply(self, m: np.ndarray) -> np.ndarray:
        """Phi @ m for an (n, k) matrix."""
        ma, n_tags = m[:NA], self.C.shape[0]
        out = np.empty_like(m)
        out[:NA] = self.A @ ma
        if n_tags:
            mt = m[NA:].reshape(n_tags, 6, -1)
            out[NA:] = (self.C @ ma + self.D @ mt).reshape(6 * n_tags, -1)
        return out


class FiducialEKF:
    """Paper VII's filter: IMU propagation, tag-corner updates, tags and extrinsics online.

    Build it from the camera (``camera_matrix`` 3 x 3 px, image ``width``/``height``),
    the printed ``tag_size`` [m], the spec-sheet extrinsics (``camera_position`` r_BV [m],
    ``camera_rotation`` R_BV) and the ``reference_tag`` whose frame is the workspace.
    Call ``initialize(accel)`` at rest, then ``predict(accel, gyro, dt)`` per IMU sample
    and ``update(detections)`` per camera frame; ``estimate()`` is the pose and velocity
    in the workspace frame (``None`` until the reference tag has been seen).

    Textbook names as in filterpy: ``x`` (the error state, zero between updates), ``P``
    (n x n, n = 21 + 6 tags), ``y``, ``S``, ``K`` of the last update, ``P_prior`` and
    ``P_post`` around it; ``nis`` holds each accepted tag's normalised innovation squared.
    """

    def __init__(
        self,
        camera_matrix: np.ndarray,
        width: int,
        height: int,
        tag_size: float,
        camera_position: np.ndarray,
        camera_rotation: np.ndarray,
        reference_tag: int = 0,
        config: EKFConfig | None = None,
    ) -> None:
        self.config = c = config or EKFConfig()
        self.K_cam = np.asarray(camera_matrix, dtype=np.float64)
        self.fx, self.fy = self.K_cam[0, 0], self.K_cam[1, 1]
        self.cx, self.cy = self.K_cam[0, 2], self.K_cam[1, 2]
        self.width, self.height = int(width), int(height)
        self.tag_size = float(tag_size)
        self.corners = tag_corners(self.tag_size)
        self.reference_tag = int(reference_tag)
        self._rv0 = np.asarray(camera_position, dtype=np.float64)
        self._Rv0 = np.asarray(camera_rotation, dtype=np.float64).T  # R_VB
        self._R = np.diag([c.pixel_noise**2] * 8)
        self._gate = float(chi2.ppf(1.0 - c.gate_probability, 8))
        walks = [
            c.gyro_noise, c.accel_noise, c.position_walk, c.accel_bias_walk, c.gyro_bias_walk,
            c.extrinsic_position_walk, c.extrinsic_angle_walk,
        ]  # fmt: skip
        if not c.estimate_extrinsics:
            walks[5] = walks[6] = 0.0
        self._W = np.repeat(np.square(walks), 3)  # PSDs of the 21 shared noise inputs
        self._W_tag = np.repeat(np.square([c.tag_position_walk, c.tag_angle_walk]), 3)
        self._F_template = _template()
        self.rejected: Counter[str] = Counter()
        self.initialized = False
        self.reset()

    # -- state --------------------------------------------------------------------------
    def reset(self) -> None:
        """Forgets everything: the next ``initialize`` starts a new run."""
        c = self.config
        self.r, self.v = np.zeros(3), np.zeros(3)
        self.R = np.eye(3)
        self.bf, self.bw = np.zeros(3), np.zeros(3)
        self.rv, self.Rv = self._rv0.copy(), self._Rv0.copy()
        self.tag_ids: list[int] = []
        self.tag_r = np.zeros((0, 3))
        self.tag_R = np.zeros((0, 3, 3))
        ext = (c.init_extrinsic_position_std, c.init_extrinsic_angle_std)
        if not c.estimate_extrinsics:
            ext = (0.0, 0.0)
        # Position and heading in W are arbitrary (W is the start frame): tiny variance.
        std = np.repeat(
            [1e-4, c.init_velocity_std, c.init_attitude_std, c.init_accel_bias_std,
             c.init_gyro_bias_std, *ext],
            3,
        )  # fmt: skip
        std[8] = 1e-4
        self.P = np.diag(std**2)
        self.x = np.zeros(NA)
        self.P_prior = self.P.copy()
        self.P_post = self.P.copy()
        self.y = np.zeros(0)
        self.S = np.zeros((0, 0))
        self.K = np.zeros((NA, 0))
        self.nis: list[float] = []
        self.loop_closures: list[dict[str, float]] = []
        self.rejected.clear()
        self._window: list[tuple] = []
        self._last_seen: dict[int, float] = {}
        self._outliers: dict[int, int] = {}
        self._last_f = np.array([0.0, 0.0, 9.81])
        self._last_w = np.zeros(3)
        self.t = 0.0
        self.initialized = False

    @property
    def n_tags(self) -> int:
        return len(self.tag_ids)

    @property
    def dim(self) -> int:
        """Error-state dimension, 21 + 6 per tag."""
        return NA + 6 * self.n_tags

    def initialize(self, accel: np.ndarray, t: float = 0.0) -> None:
        """Aligns W with gravity from a specific-force sample taken at rest (heading 0)."""
        f = np.asarray(accel, dtype=np.float64)
        if not np.all(np.isfinite(f)) or np.linalg.norm(f) < 1.0:
            self._reject("imu_nan", "cannot align with gravity: bad accelerometer sample")
            f = np.array([0.0, 0.0, 9.81])
        up = f / np.linalg.norm(f)  # world z in the IMU frame
        axis = np.cross(up, [0.0, 0.0, 1.0])
        s, cth = np.linalg.norm(axis), float(up[2])
        angle = math.atan2(s, cth)
        self.R = (
            so3_exp(axis / s * angle)
            if s > 1e-9
            else (np.eye(3) if cth > 0 else np.diag([1.0, -1, -1]))
        )
        self.t = t
        self._last_f, self._last_w = f, np.zeros(3)
        self.initialized = True

    # -- prediction ---------------------------------------------------------------------
    def predict(self, accel: np.ndarray, gyro: np.ndarray, dt: float) -> None:
        """Propagates the mean over ``dt`` [s] with the IMU's specific force [m/s^2]
        (body frame, constant in it over the interval) and mean rate [rad/s] over the
        interval, and queues its Jacobian."""
        if not dt > 0:
            return
        f_m, w_m = np.asarray(accel, dtype=np.float64), np.asarray(gyro, dtype=np.float64)
        if not (np.all(np.isfinite(f_m)) and np.all(np.isfinite(w_m))):
            self._reject("imu_nan", "non-finite IMU sample; the previous one is held")
            f_m, w_m = self._last_f, self._last_w
        self._last_f, self._last_w = f_m, w_m
        w = w_m - self.bw
        f = f_m - self.bf
        R, Rv, rv, r, v = self.R, self.Rv, self.rv, self.r, self.v
        g_b = R.T @ GRAVITY
        # The Jacobian needs the state before the step: keep what it depends on; flush
        # builds all of a window's Jacobians at once.
        self._window.append((dt, w, r, v, g_b, self.tag_r))
        # Mean: the specific force turns with the IMU during the step; its mean over the
        # step is the sample turned by half the step's rotation (to first order).
        dR = so3_exp(w * dt)
        a = f + 0.5 * dt * cross(w, f) + g_b
        dp = v * dt + 0.5 * a * dt * dt  # the new IMU origin in the old IMU frame
        self.r = dR.T @ (r + dp)
        self.v = dR.T @ (v + a * dt)
        self.R = R @ dR
        if self.n_tags:
            dRv = Rv @ dR @ Rv.T  # the camera's rotation, old <- new
            shift = Rv @ (dR.T @ (rv - dp) - rv)
            self.tag_r = self.tag_r @ dRv + shift
            self.tag_R = self.tag_R @ dRv
        self.t += dt

    def _jacobians(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Continuous error-state Jacobians of the queued samples: dt (S,), the IMU block
        F (S, 21, 21), the tag rows Ft (S, n, 6, 21) and the camera rates (S, 3)."""
        dt = np.array([s[0] for s in self._window])
        w = np.array([s[1] for s in self._window])
        r = np.array([s[2] for s in self._window])
        v = np.array([s[3] for s in self._window])
        g = np.array([s[4] for s in self._window])
        wx = skew(w)
        F = np.broadcast_to(self._F_template, (len(dt), NA, NA)).copy()
        F[:, R_, R_], F[:, R_, BW] = -wx, -skew(r)
        F[:, V_, V_], F[:, V_, TH], F[:, V_, BW] = -wx, skew(g), -skew(v)
        F[:, TH, TH] = -wx
        Rv, rv = self.Rv, self.rv
        w_v = w @ Rv.T
        n = self.n_tags
        Ft = np.zeros((len(dt), n, 6, NA))
        if n:
            tags = np.array([s[5] for s in self._window])  # (S, n, 3)
            Rv_wx = Rv @ wx  # (S, 3, 3)
            tx = skew(tags)  # (S, n, 3, 3)
            txRv = tx @ Rv
            Ft[:, :, 0:3, V_] = -Rv
            Ft[:, :, 0:3, BW] = -txRv - Rv @ skew(rv)
            Ft[:, :, 0:3, RV] = -Rv_wx[:, None]
            u = np.cross(w, rv) + v
            Ft[:, :, 0:3, THV] = (Rv @ skew(u))[:, None] - tx @ Rv_wx[:, None]
            Ft[:, :, 3:6, BW] = -Rv
            Ft[:, :, 3:6, THV] = -Rv_wx[:, None]
        return dt, F, Ft, w_v

    def flush(self) -> None:
        """Brings P up to the mean: applies the queued samples' transition and noise."""
        if not self._window:
            return
        n = self.n_tags
        dt, F, Ft, w_v = self._jacobians()
        A = np.eye(NA) + F * dt[:, None, None]
        C = Ft * dt[:, None, None, None]
        D = np.broadcast_to(np.eye(6), (len(dt), 6, 6)).copy()
        dw = skew(w_v) * dt[:, None, None]
        D[:, 0:3, 0:3] -= dw
        D[:, 3:6, 3:6] -= dw
        steps = [_Transition(A[k], C[k], D[k]) for k in range(len(dt))]
        mid = len(steps) // 2
        first, second = _Transition.identity(n), _Transition.identity(n)
        for st in steps[:mid]:
            first = first.then(st)
        for st in steps[mid:]:
            second = second.then(st)
        total = first.then(second)
        T = float(dt.sum())
        # Noise inputs at the window's middle sample: gyro noise enters like its bias,
        # accelerometer noise like its bias, the other walks on their own states.
        G = np.zeros((self.dim, NA))
        G[:NA, 0:3], G[:NA, 3:6] = F[mid][:, BW], F[mid][:, BF]
        G[R_, 6:9] = np.eye(3)
        G[9:21, 9:21] = np.eye(12)
        if n:
            G[NA:, 0:3] = Ft[mid][:, :, BW].reshape(6 * n, 3)
        L = second.apply(G)
        P = total.apply(total.apply(self.P).T)
        P += (L * (self._W * T)) @ L.T
        if n:
            q_tag = (second.D * (self._W_tag * T)) @ second.D.T
            tags = P[NA:, NA:].reshape(n, 6, n, 6)  # a view: adds in place
            i = np.arange(n)
            tags[i, :, i, :] += q_tag
        self.P = 0.5 * (P + P.T)
        self._window.clear()
        # Keep the rotations orthonormal against round-off.
        u, _, vt = np.linalg.svd(np.concatenate([self.R[None], self.Rv[None], self.tag_R]))
        fixed = u @ vt
        self.R, self.Rv, self.tag_R = fixed[0], fixed[1], fixed[2:]

    # -- update -------------------------------------------------------------------------
    def update(self, detections: list[tuple[int, np.ndarray]]) -> dict[str, Any]:
        """Fuses one camera frame's detections (id, (4, 2) corner pixels).

        Known tags update the state through their corner reprojection errors; new tags
        are added from their PnP pose. Returns the ids used, added and refused (with the
        reason) in this frame.
        """
        self.flush()
        report: dict[str, Any] = {"updated": [], "added": [], "refused": []}
        frame: dict[int, np.ndarray] = {}
        for tag_id, corners in detections:
            why = self._check(tag_id, corners, frame)
            if why:
                report["refused"].append((tag_id, why))
                continue
            frame[int(tag_id)] = np.asarray(corners, dtype=np.float64).reshape(4, 2)
        known = [(i, z) for i, z in frame.items() if i in self.tag_ids]
        new = [(i, z) for i, z in frame.items() if i not in self.tag_ids]
        used = self._fuse(known, report)
        report["updated"] = used
        for tag_id, z in new:
            if self._add_tag(tag_id, z):
                report["added"].append(tag_id)
            else:
                report["refused"].append((tag_id, "not_added"))
        for tag_id in frame:
            self._last_seen[tag_id] = self.t
        return report

    def _check(self, tag_id: Any, corners: Any, frame: dict[int, np.ndarray]) -> str:
        """Why a detection is refused, ``""`` if it is usable."""
        try:
            z = np.asarray(corners, dtype=np.float64).reshape(4, 2)
            idf = float(tag_id)
        except (TypeError, ValueError):
            return self._reject("nan", f"detection {tag_id!r}: corners are not 4 x 2 numbers")
        if not (np.all(np.isfinite(z)) and math.isfinite(idf)):
            return self._reject("nan", f"tag {tag_id}: non-finite id or corners")
        allowed = self.config.tag_ids
        if (
            idf != round(idf)
            or not 0 <= idf < TAG_IDS
            or (allowed is not None and int(idf) not in allowed)
        ):
            return self._reject("unknown_id", f"tag id {tag_id!r} is not a tag of this workspace")
        i = int(idf)
        if i in frame:
            return self._reject("duplicate_id", f"tag {i} detected twice in one frame")
        if (
            z[:, 0].min() < -0.5
            or z[:, 1].min() < -0.5
            or z[:, 0].max() > self.width - 0.5
            or z[:, 1].max() > self.height - 0.5
        ):
            return self._reject("outside_image", f"tag {i}: a corner lies outside the image")
        # Printed order top-left, top-right, bottom-right, bottom-left: clockwise on screen
        # (y down), every turn the same way, and a real area.
        e = np.roll(z, -1, axis=0) - z
        turns = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
        if not (np.all(turns > 0) or np.all(turns < 0)) or abs(turns).min() < 1.0:
            return self._reject("degenerate", f"tag {i}: corners are not a convex quadrilateral")
        return ""

    def _predicted(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Predicted corners (8,), their Jacobian (8, 6) w.r.t. tag k's error, and the
        corners in the camera frame (4, 3)."""
        R_vt = self.tag_R[k].T
        rc = self.corners @ R_vt.T  # R_VT c, rows
        p = self.tag_r[k] + rc
        x, y, z = p[:, 0], p[:, 1], p[:, 2]
        zi = 1.0 / z
        h = np.column_stack([self.fx * x * zi + self.cx, self.fy * y * zi + self.cy]).ravel()
        J = np.zeros((4, 2, 3))
        J[:, 0, 0], J[:, 0, 2] = self.fx * zi, -self.fx * x * zi * zi
        J[:, 1, 1], J[:, 1, 2] = self.fy * zi, -self.fy * y * zi * zi
        H = np.concatenate([J, J @ skew(rc)], axis=2).reshape(8, 6)
        return h, H, p

    def _fuse(self, known: list[tuple[int, np.ndarray]], report: dict[str, Any]) -> list[int]:
        """Joint update with the known tags that pass the gate."""
        blocks, ys, hs, used, drop = [], [], [], [], []
        for tag_id, z in known:
            k = self.tag_ids.index(tag_id)
            h, H, p = self._predicted(k)
            if p[:, 2].min() < 0.02:
                report["refused"].append(
                    (
                        tag_id,
                        self._reject("behind_camera", f"tag {tag_id} predicted behind the camera"),
                    )
                )
                continue
            y = z.ravel() - h
            s0 = NA + 6 * k
            Pkk = self.P[s0 : s0 + 6, s0 : s0 + 6]
            S = H @ Pkk @ H.T + self._R
            nis = float(y @ np.linalg.solve(S, y))
            gap = self.t - self._last_seen.get(tag_id, self.t)
            if gap >= self.config.reobservation_gap:
                self._record_loop_closure(tag_id, k, z, y, gap)
            if nis > self._gate:
                why = f"tag {tag_id}: innovation {nis:.0f} over the gate {self._gate:.0f}"
                report["refused"].append((tag_id, self._reject("outlier", why)))
                self._outliers[tag_id] = self._outliers.get(tag_id, 0) + 1
                if self._outliers[tag_id] >= self.config.max_tag_outliers:
                    drop.append(tag_id)
                continue
            self._outliers[tag_id] = 0
            self.nis.append(nis)
            blocks.append(k)
            ys.append(y)
            hs.append(H)
            used.append(tag_id)
        for tag_id in drop:  # a tag that keeps failing the gate restarts from PnP
            self._remove_tag(tag_id)
        if drop:
            blocks = [self.tag_ids.index(i) for i in used]
        if not blocks:
            return []
        y = np.concatenate(ys)
        saved = self._snapshot()
        self.P_prior = self.P.copy()
        try:
            dx = (
                self._dense_update(blocks, hs, y)
                if not self.config.structured
                else self._structured_update(blocks, hs, y)
            )
            self._inject(dx)
        except np.linalg.LinAlgError:
            dx = None
        if dx is None or not self._finite():
            self._restore(saved)
            self._reject("numerical", "the update was not finite; it was undone")
            return []
        self.P_post = self.P.copy()
        return used

    def _columns(self, blocks: list[int]) -> np.ndarray:
        return np.concatenate([np.arange(NA + 6 * k, NA + 6 * k + 6) for k in blocks])

    def _structured_update(
        self, blocks: list[int], hs: list[np.ndarray], y: np.ndarray
    ) -> np.ndarray:
        m = len(blocks)
        cols = self._columns(blocks)
        Hs = np.zeros((8 * m, 6 * m))
        for j, H in enumerate(hs):
            Hs[8 * j : 8 * j + 8, 6 * j : 6 * j + 6] = H
        Pc = self.P[:, cols]  # n x 6m
        PHt = Pc @ Hs.T  # n x 8m
        S = Hs @ PHt[cols] + np.kron(np.eye(m), self._R)
        cho = cho_factor(S)
        K = cho_solve(cho, PHt.T).T  # n x 8m
        # Joseph form (I - K H) P (I - K H)' + K R K', written with H's sparsity: it keeps
        # P symmetric and positive even when K is not exactly optimal after round-off.
        KPHt = K @ PHt.T
        P = self.P - KPHt - KPHt.T + K @ S @ K.T
        self.P = 0.5 * (P + P.T)
        self.y, self.S, self.K = y, S, K
        return K @ y

    def _dense_update(self, blocks: list[int], hs: list[np.ndarray], y: np.ndarray) -> np.ndarray:
        n, m = self.dim, len(blocks)
        H = np.zeros((8 * m, n))
        for j, (k, Hk) in enumerate(zip(blocks, hs, strict=True)):
            H[8 * j : 8 * j + 8, NA + 6 * k : NA + 6 * k + 6] = Hk
        kf = ExtendedKalmanFilter(dim_x=n, dim_z=8 * m)
        kf.x = np.zeros((n, 1))
        kf.P = self.P.copy()
        kf.R = np.kron(np.eye(m), self._R)
        # The error state is zero before the update: the measurement model is linear in it.
        kf.update(y.reshape(-1, 1), lambda x: H, lambda x: H @ x)
        self.P = 0.5 * (kf.P + kf.P.T)
        self.y, self.S, self.K = y, kf.S, kf.K
        return kf.x.ravel()

    def _inject(self, dx: np.ndarray) -> None:
        """Moves the mean by the error estimate and resets the error to zero."""
        self.r = self.r + dx[R_]
        self.v = self.v + dx[V_]
        self.R = self.R @ so3_exp(dx[TH])
        self.bf = self.bf + dx[BF]
        self.bw = self.bw + dx[BW]
        self.rv = self.rv + dx[RV]
        self.Rv = self.Rv @ so3_exp(dx[THV])
        n = self.n_tags
        dt = dx[NA:].reshape(n, 6)
        self.tag_r = self.tag_r + dt[:, :3]
        self.tag_R = self.tag_R @ so3_exp(dt[:, 3:])
        # Reset Jacobian of each rotation error: dtheta_new = (I - skew(dtheta) / 2) dtheta,
        # identity elsewhere: P <- J P J', applied to the rotation rows, then columns.
        starts = np.array([6, 18, *(NA + 6 * i + 3 for i in range(n))])
        idx = (starts[:, None] + np.arange(3)).ravel()
        G = np.eye(3) - 0.5 * skew(dx[idx].reshape(-1, 3))  # (blocks, 3, 3)
        P = self.P
        rows = np.einsum("bij,bjk->bik", G, P[idx].reshape(-1, 3, self.dim))
        P[idx] = rows.reshape(-1, self.dim)
        cols = np.einsum("bij,kbj->kbi", G, P[:, idx].reshape(self.dim, -1, 3))
        P[:, idx] = cols.reshape(self.dim, -1)
        self.P = 0.5 * (P + P.T)
        self.x = np.zeros(self.dim)

    def _remove_tag(self, tag_id: int) -> None:
        k = self.tag_ids.index(tag_id)
        self._reject("tag_restarted", f"tag {tag_id} failed the gate repeatedly: restarted")
        keep = np.r_[0 : NA + 6 * k, NA + 6 * k + 6 : self.dim]
        self.P = self.P[np.ix_(keep, keep)]
        del self.tag_ids[k]
        self.tag_r = np.delete(self.tag_r, k, axis=0)
        self.tag_R = np.delete(self.tag_R, k, axis=0)
        self._outliers.pop(tag_id, None)
        self.x = np.zeros(self.dim)

    def _add_tag(self, tag_id: int, z: np.ndarray) -> bool:
        c = self.config
        if self.n_tags >= c.max_tags:
            self._reject("state_full", f"tag {tag_id}: the state already holds {c.max_tags} tags")
            return False
        pose = _ippe(z, self.K_cam, self.tag_size)
        if pose is None:
            self._reject("pnp_failed", f"tag {tag_id}: PnP found no pose")
            return False
        R_vt, t, ambiguity = pose
        if ambiguity < c.init_ambiguity:
            # A small or far tag: its tilt may be the mirrored one; wait for a better view.
            self._reject("ambiguous_pose", f"tag {tag_id}: PnP ambiguous ({ambiguity:.1f})")
            return False
        depth = float(np.linalg.norm(t))
        n = self.dim
        P = np.zeros((n + 6, n + 6))
        P[:n, :n] = self.P
        sp = c.init_tag_position_std + c.init_tag_position_rel * depth
        P[n : n + 3, n : n + 3] = np.eye(3) * sp**2
        P[n + 3 :, n + 3 :] = np.eye(3) * c.init_tag_angle_std**2
        self.P = P
        self.tag_ids.append(int(tag_id))
        self.tag_r = np.vstack([self.tag_r, t])
        self.tag_R = np.concatenate([self.tag_R, R_vt.T[None]])
        self.x = np.zeros(self.dim)
        return True

    def _record_loop_closure(
        self, tag_id: int, k: int, z: np.ndarray, y: np.ndarray, gap: float
    ) -> None:
        """Paper VII's loop-closure measures, taken before the update: the mean corner
        reprojection error and the offset of the predicted tag position from PnP."""
        pose = tag_pnp(z, self.K_cam, self.tag_size)
        offset = float(np.linalg.norm(self.tag_r[k] - pose[1])) if pose is not None else math.nan
        err = float(np.linalg.norm(y.reshape(4, 2), axis=1).mean())
        self.loop_closures.append(
            {
                "tag": tag_id,
                "time": self.t,
                "gap": gap,
                "reprojection_px": err,
                "position_offset": offset,
            }
        )

    # -- bookkeeping --------------------------------------------------------------------
    def _reject(self, reason: str, message: str) -> str:
        first = self.rejected[reason] == 0
        self.rejected[reason] += 1
        logger.log(
            logging.WARNING if first else logging.DEBUG,
            "fiducial EKF refused input (%s): %s",
            reason,
            message,
        )
        return reason

    def _snapshot(self) -> tuple:
        return (
            self.r.copy(), self.v.copy(), self.R.copy(), self.bf.copy(), self.bw.copy(),
            self.rv.copy(), self.Rv.copy(), self.tag_r.copy(), self.tag_R.copy(), self.P.copy(),
        )  # fmt: skip

    def _restore(self, s: tuple) -> None:
        (
            self.r,
            self.v,
            self.R,
            self.bf,
            self.bw,
            self.rv,
            self.Rv,
            self.tag_r,
            self.tag_R,
            self.P,
        ) = s
        self.x = np.zeros(self.dim)

    def _finite(self) -> bool:
        return bool(
            np.all(np.isfinite(self.P))
            and all(
                np.all(np.isfinite(a))
                for a in (
                    self.r,
                    self.v,
                    self.R,
                    self.bf,
                    self.bw,
                    self.rv,
                    self.Rv,
                    self.tag_r,
                    self.tag_R,
                )
            )
        )

    # -- outputs ------------------------------------------------------------------------
    def estimate(self) -> dict[str, np.ndarray] | None:
        """IMU position, rotation (workspace <- IMU), velocity in the workspace frame and
        the body rate; ``None`` until the reference tag (or a tag of ``known_tags``) is in
        the state. The reference tag is used when it is; else the best known tag."""
        anchor = self._anchor()
        if anchor is None:
            return None
        k, R_wt, p_wt = anchor
        R_tv = self.tag_R[k]
        R_wv = R_wt @ R_tv
        p_wv = p_wt - R_wt @ R_tv @ self.tag_r[k]
        R_wb = R_wv @ self.Rv
        return {
            "position": p_wv - R_wv @ self.Rv @ self.rv,
            "rotation": R_wb,
            "velocity": R_wb @ self.v,
            "angular_velocity": self._last_w - self.bw,
        }

    def _anchor(self) -> tuple[int, np.ndarray, np.ndarray] | None:
        """State index and workspace pose of the tag the workspace estimate hangs on."""
        if self.reference_tag in self.tag_ids:
            return self.tag_ids.index(self.reference_tag), np.eye(3), np.zeros(3)
        known = self.config.known_tags or {}
        best = None
        for k, i in enumerate(self.tag_ids):
            if i in known:
                s0 = NA + 6 * k
                spread = float(np.trace(self.P[s0 : s0 + 3, s0 : s0 + 3]))
                if best is None or spread < best[0]:
                    best = (spread, k, i)
        if best is None:
            return None
        p, R = known[best[2]]
        return best[1], np.asarray(R, dtype=np.float64), np.asarray(p, dtype=np.float64)

    def tag_poses(self) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        """Every tag's pose in the workspace frame: id -> (position, rotation ws <- tag)."""
        if self.reference_tag not in self.tag_ids:
            return {}
        k = self.tag_ids.index(self.reference_tag)
        R0, r0 = self.tag_R[k], self.tag_r[k]
        return {
            i: (R0 @ (self.tag_r[j] - r0), R0 @ self.tag_R[j].T) for j, i in enumerate(self.tag_ids)
        }

    def extrinsics(self) -> tuple[np.ndarray, np.ndarray]:
        """Estimated camera position in the IMU frame (r_BV) and rotation R_BV."""
        return self.rv.copy(), self.Rv.T.copy()


def tag_pnp(
    corners: np.ndarray, camera_matrix: np.ndarray, size: float
) -> tuple[np.ndarray, np.ndarray] | None:
    """A tag's pose in the camera frame from its corners: (R_VT, V r_VT), or ``None``.

    OpenCV's IPPE for squares; of its two solutions the one with the smaller
    reprojection error.
    """
    out = _ippe(corners, camera_matrix, size)
    return None if out is None else out[:2]


def _ippe(
    corners: np.ndarray, camera_matrix: np.ndarray, size: float
) -> tuple[np.ndarray, np.ndarray, float] | None:
    obj = tag_corners(size)
    img = np.asarray(corners, dtype=np.float64).reshape(4, 1, 2)
    try:
        n, rvecs, tvecs, errs = cv2.solvePnPGeneric(
            obj, img, camera_matrix, None, flags=cv2.SOLVEPNP_IPPE_SQUARE
        )
    except cv2.error:
        return None
    if not n:
        return None
    R, _ = cv2.Rodrigues(rvecs[0])
    t = tvecs[0].ravel()
    if not (np.all(np.isfinite(R)) and np.all(np.isfinite(t))) or t[2] <= 0:
        return None
    e = np.asarray(errs, dtype=np.float64).ravel()
    ratio = float(e[1] / max(e[0], 1e-9)) if len(e) > 1 else math.inf
    return R, t, ratio
