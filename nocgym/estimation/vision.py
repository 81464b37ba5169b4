"""The vision-only baseline: what most fiducial systems do.

Every camera frame, the rig's pose comes from PnP on the detected corners of tags whose
workspace pose is known; velocity is the finite difference of consecutive poses. The map
is built by chaining: the reference tag defines the workspace, and a tag seen in a frame
with a mapped one is mapped from that frame's pose. Between frames the last pose is
held; a frame without any mapped tag leaves the baseline with no estimate until one is
seen again (no motion model, no IMU).
"""

from __future__ import annotations

import cv2
import numpy as np

from nocgym.estimation.ekf import tag_pnp
from nocgym.tags import tag_corners


class VisionOnlyEstimator:
    """Per-frame PnP against the chained tag map, finite-differenced velocity."""

    def __init__(
        self,
        camera_matrix: np.ndarray,
        tag_size: float,
        camera_position: np.ndarray,
        camera_rotation: np.ndarray,
        reference_tag: int = 0,
    ) -> None:
        self.K_cam = np.asarray(camera_matrix, dtype=np.float64)
        self.corners = tag_corners(tag_size)
        self.tag_size = tag_size
        self.reference_tag = reference_tag
        self.r_bv = np.asarray(camera_position, dtype=np.float64)
        self.R_bv = np.asarray(camera_rotation, dtype=np.float64)
        self.reset()

    def reset(self) -> None:
        self.map: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # id -> (R_WT, p_WT)
        self.pose: tuple[np.ndarray, np.ndarray] | None = None  # (R_WB, p_WB)
        self.velocity = np.zeros(3)
        self._last: tuple[float, np.ndarray] | None = None
        self.valid = False

    def update(self, detections: list[tuple[int, np.ndarray]], t: float) -> bool:
        """One camera frame at time ``t`` [s]; returns whether it gave a pose."""
        good = [
            (int(i), np.asarray(z, dtype=np.float64).reshape(4, 2))
            for i, z in detections
            if np.all(np.isfinite(np.asarray(z, dtype=np.float64)))
        ]
        if not self.map:
            for i, _ in good:
                if i == self.reference_tag:
                    self.map[i] = (np.eye(3), np.zeros(3))
        mapped = [(i, z) for i, z in good if i in self.map]
        if not mapped:
            self.valid = False
            return False
        # All mapped corners in one PnP, started from the first tag's own PnP.
        obj = np.concatenate([self.map[i][1] + self.corners @ self.map[i][0].T for i, _ in mapped])
        img = np.concatenate([z for _, z in mapped])
        first = tag_pnp(mapped[0][1], self.K_cam, self.tag_size)
        if first is None:
            self.valid = False
            return False
        R_vt, t_vt = first
        R_wt, p_wt = self.map[mapped[0][0]]
        R_wv = R_wt @ R_vt.T
        p_wv = p_wt - R_wv @ t_vt
        if len(mapped) > 1:
            rvec, _ = cv2.Rodrigues(R_wv.T)
            tvec = -R_wv.T @ p_wv
            ok, rvec, tvec = cv2.solvePnP(
                obj, img, self.K_cam, None, rvec, tvec.reshape(3, 1), True, cv2.SOLVEPNP_ITERATIVE
            )
            if ok:
                R_vw, _ = cv2.Rodrigues(rvec)
                R_wv = R_vw.T
                p_wv = -R_wv @ tvec.ravel()
        for i, z in good:  # chain new tags onto the map
            if i not in self.map:
                pose = tag_pnp(z, self.K_cam, self.tag_size)
                if pose is not None:
                    self.map[i] = (R_wv @ pose[0], p_wv + R_wv @ pose[1])
        R_wb = R_wv @ self.R_bv.T
        p_wb = p_wv - R_wb @ self.r_bv
        if self._last is not None and t > self._last[0]:
            self.velocity = (p_wb - self._last[1]) / (t - self._last[0])
        self._last = (t, p_wb)
        self.pose = (R_wb, p_wb)
        self.valid = True
        return True
