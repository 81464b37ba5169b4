"""The fiducial visual-inertial rig of thesis Paper VII."""

from nocgym.envs.fiducial.robot import (
    CAMERA_PRESETS,
    MAX_TAGS,
    DetectionWriter,
    FiducialLocalizationEnv,
    RigTrajectory,
    detection_blocks,
    random_trajectory,
    tag_elements,
)

__all__ = [
    "CAMERA_PRESETS",
    "MAX_TAGS",
    "DetectionWriter",
    "FiducialLocalizationEnv",
    "RigTrajectory",
    "detection_blocks",
    "random_trajectory",
    "tag_elements",
]
