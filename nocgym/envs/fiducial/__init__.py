"""The fiducial visual-inertial rig of thesis Paper VII: the robot (``robot``, its
workspace model in ``scene``), its carrier's trajectories (``trajectories``) and its
task (``localization``)."""

from nocgym.envs.fiducial.robot import (
    CAMERA_PRESETS,
    CONTROL_HZ,
    MAX_TAGS,
    DetectionWriter,
    FiducialLocalizationEnv,
    detection_blocks,
    rig_nominal_model,
)
from nocgym.envs.fiducial.scene import (
    CAMERA_POSITION,
    CAMERA_ROTATION,
    GRAVITY,
    PHYSICS_HZ,
    RIG_MASS,
    add_tags,
    build_mjcf,
    tag_box,
    texture_folder,
    xml_with_textures,
)
from nocgym.envs.fiducial.trajectories import (
    RigTrajectory,
    camera_rotation,
    camera_rotations,
    random_trajectory,
)

__all__ = [
    "CAMERA_POSITION",
    "CAMERA_PRESETS",
    "CAMERA_ROTATION",
    "CONTROL_HZ",
    "GRAVITY",
    "MAX_TAGS",
    "PHYSICS_HZ",
    "RIG_MASS",
    "DetectionWriter",
    "FiducialLocalizationEnv",
    "RigTrajectory",
    "add_tags",
    "build_mjcf",
    "camera_rotation",
    "camera_rotations",
    "detection_blocks",
    "random_trajectory",
    "rig_nominal_model",
    "tag_box",
    "texture_folder",
    "xml_with_textures",
]
