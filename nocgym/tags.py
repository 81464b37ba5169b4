"""AprilTag 36h11 tags as estimators see them: the tag frame and its corner order, the
family's ids, and the detection blocks of an observation turned back into detections.

A tag frame T has its origin at the centre of the printed square, x to the right and y
up in the printed image, z out of the printed face. Its corners, in the order every
detector here reports them (OpenCV aruco's order: top-left, top-right, bottom-right,
bottom-left of the printed image), are ``tag_corners(size)``; ``size`` is the side of
the black square. Envs that render and detect tags (``nocgym.envs.fiducial_tags``) and
the estimators that read them (``nocgym.estimation``) share this module.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from nocgym.sim import ObsLayout

TAG_FAMILY = "36h11"
TAG_IDS = 587  # ids in the AprilTag 36h11 family

Detection = tuple[int, np.ndarray]  # tag id, (4, 2) corner pixels in detection order


def tag_corners(size: float) -> np.ndarray:
    """(4, 3) corners of a tag of side ``size`` [m] in its frame, in detection order."""
    h = size / 2
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


def decode_detections(layout: ObsLayout, obs: np.ndarray) -> list[Detection]:
    """The valid detections of an observation as (id, (4, 2) corners)."""
    b = layout.decode(obs)
    corners = b["tag_corners"].reshape(-1, 4, 2)
    return [
        (round(float(b["tag_id"][k])), corners[k].copy())
        for k in range(b["tag_valid"].size)
        if b["tag_valid"][k] > 0.5
    ]
