"""The Firefly hexrotor without motion capture: it hovers on its camera and IMU among
AprilTags, the policy estimating its own state (thesis Paper VII used in Paper I's loop)."""

from __future__ import annotations

import math
from dataclasses import fields, replace
from typing import Any, ClassVar

import numpy as np

from nocgym.envs.fiducial import (
    CAMERA_PRESETS,
    MAX_TAGS,
    DetectionWriter,
    add_tags,
    detection_blocks,
    rig_nominal_model,
    xml_with_textures,
)
from nocgym.envs.fiducial_tags import CameraModel, ModelDetector, Tag, TagLayout
from nocgym.envs.hexrotor import HOVER_SPEED, K_N, PHYSICS_HZ, HexrotorEnv, build_root
from nocgym.geometry import matrix_to_quat
from nocgym.sim import HardwareProfile
from nocgym.sim.task import Task
from nocgym.specs import IMU_HEAD_BLOCKS, HexrotorFiducialNominalModel

CONTROL_HZ = 200  # the IMU rate: one IMU sample per policy step
# Camera under the hull looking down, the top of the image towards the nose.
CAMERA_POSITION = (0.06, 0.0, -0.04)  # m, in the body (IMU) frame
CAMERA_ROTATION = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])  # R_BV
TAG_SPACING = 0.45  # m


def hover_layout() -> TagLayout:
    """Twenty-five tags in a 5 x 5 grid on the floor of the flight room, 0.45 m apart;
    tag 0 at the origin, aligned with the world axes, is the reference (workspace frame
    = world frame). The camera sees at least one from every height of the task."""
    cells = [(0, 0)] + [(i, j) for i in range(-2, 3) for j in range(-2, 3) if (i, j) != (0, 0)]
    tags = tuple(
        Tag(k, (i * TAG_SPACING, j * TAG_SPACING, 0.002), (1.0, 0.0, 0.0, 0.0))
        for k, (i, j) in enumerate(cells)
    )
    return TagLayout(
        "hover_floor", tags, 0, (), ((-1.0, -1.0, 0.5), (1.0, 1.0, 2.0)), "table",
        "25 surveyed tags in a 5 x 5 grid, 0.45 m apart, on the floor",
    )  # fmt: skip


class HexrotorFiducialEnv(HexrotorEnv):
    """The Firefly hexrotor on a camera and an IMU, without motion capture.

    ## Description
    ``HexrotorEnv``'s vehicle and tasks (by default ``hover``), but the motion-capture
    blocks are gone: the vehicle carries the VI-sensor (an accelerometer and the gyro at
    200 Hz, a camera under the hull looking down at 20 Hz) and 25 AprilTag 36h11 tags
    (0.16 m) lie on the floor in a 5 x 5 grid, 0.45 m apart, tag 0 at the origin aligned
    with the world (the workspace frame is the world frame). The tag poses are surveyed:
    ``nominal_model().rig.tag_map`` has them. A policy must estimate the vehicle's state
    from the IMU and the detections, e.g. ``nocgym.estimation.policy.FiducialCascade``
    (the Paper VII EKF feeding ``HexrotorCascade``). Detections follow the model of
    ``FiducialLocalizationEnv`` (camera presets ``CAMERA_PRESETS`` by profile name;
    ``camera=`` a ``CameraModel`` or a dict of changes to the preset).

    ## Observation space
    | block | unit | frame | description |
    |---|---|---|---|
    | ``accel``, ``gyro`` | m/s^2, rad/s | body | IMU at 200 Hz (body origin) |
    | ``time`` | s | | time since the episode started |
    | the task's blocks | | | e.g. ``target_position``, ``target_quat`` of ``hover`` |
    | ``frame_new`` ... ``tag_corners`` | | image | detection slots (``FiducialLocalizationEnv``) |

    ## Timing
    Physics, rotor lag and sensors at 1 kHz; the policy at 200 Hz (``dt = 0.005``), one
    IMU sample per step; a camera frame every 10th step.

    Actions, rewards, starting state, episode end and ``info``: as ``HexrotorEnv`` and
    its task; the outcome adds ``frames_without_tags`` (the fraction of camera frames
    that saw no tag). Profiles (``profiles/hexrotor_fiducial.toml``): the rotors and gusts
    of the hexrotor presets, the IMU of the fiducial presets.
    """

    robot = "hexrotor_fiducial"
    control_hz: ClassVar[int] = CONTROL_HZ
    head_blocks: ClassVar[list[tuple]] = IMU_HEAD_BLOCKS
    tail_blocks: ClassVar[list[tuple]] = detection_blocks(MAX_TAGS)

    def __init__(
        self,
        task: str | Task = "hover",
        profile: str | dict[str, Any] | HardwareProfile = "nominal",
        camera: CameraModel | dict[str, Any] | None = None,
        **kwargs: Any,
    ) -> None:
        self.layout = hover_layout()
        name = profile if isinstance(profile, str) else getattr(profile, "name", "nominal")
        base = CAMERA_PRESETS.get(name, CAMERA_PRESETS["nominal"])
        base = replace(base, extrinsic_position_error=0.0, extrinsic_angle_error=0.0)
        self.camera_model = replace(base, **camera) if isinstance(camera, dict) else camera or base
        super().__init__(task, profile, **kwargs)
        self._writer = DetectionWriter(self.obs_layout, self._obs)
        self._cam_site = self.model.site("camera").id
        self._detector = ModelDetector(self.model, self.layout, self.camera_model, self._body)
        self._frame_steps = round(PHYSICS_HZ / self.camera_model.rate)
        self._frame_at = -1
        self.frames_without_tags = self._frames = 0

    def _build_xml(self) -> str:
        root = build_root(self.windows)
        add_tags(root, self.layout)
        body = root.find("body", "firefly")
        q = matrix_to_quat(CAMERA_ROTATION)
        # MuJoCo's camera looks along -z.
        q_cam = matrix_to_quat(CAMERA_ROTATION @ np.diag([1.0, -1.0, -1.0]))
        pos = list(CAMERA_POSITION)
        body.insert("site", 0, name="camera", pos=pos, quat=list(q), size=[0.005])
        body.insert(
            "camera", 1, name="onboard", pos=pos, quat=list(q_cam), fovy=self.camera_model.fovy
        )
        # The IMU's accelerometer is the model's first sensor, before the motion capture's.
        root.sensor.insert("accelerometer", 0, name="accel", site="imu")
        return xml_with_textures(root)

    def _sensor_blocks(self) -> dict[str, list[str]]:
        return {
            "accel": [f"accel[{i}]" for i in range(3)],
            "gyro": [f"gyro[{i}]" for i in range(3)],
        }

    def _reset_task(self, rng: np.random.Generator, options: dict[str, Any]) -> None:
        super()._reset_task(rng, options)
        # The rotors already hover (the hardware's initial state): the first IMU sample
        # reads the thrust that holds the vehicle, not free fall.
        self.data.ctrl[:] = K_N * HOVER_SPEED**2
        self._frame_at = -1
        self.frames_without_tags = self._frames = 0

    def _before_physics(self) -> None:
        self._writer.clear()
        super()._before_physics()

    def _observe_robot(self, obs: np.ndarray) -> None:
        # A camera frame every 10th step, from the state after physics (once per step).
        if self._steps % self._frame_steps == 0 and self._frame_at != self._steps:
            self._frame_at = self._steps
            d = self.data
            w = self._qvel[3:6]
            dets, _ = self._detector.detect(
                d,
                d.site_xpos[self._cam_site],
                d.site_xmat[self._cam_site].reshape(3, 3),
                math.sqrt(float(w @ w)),
                self.np_random,
            )
            self._writer.write(dets)
            self._frames += 1
            self.frames_without_tags += not dets
        super()._observe_robot(obs)

    def _robot_metrics(self) -> dict[str, Any]:
        return {
            **super()._robot_metrics(),
            "frames_without_tags": self.frames_without_tags / max(self._frames, 1),
        }

    def nominal_model(self) -> HexrotorFiducialNominalModel:
        base = super().nominal_model()
        cam = self.camera_model
        rig = rig_nominal_model(
            self.profile,
            cam,
            (CAMERA_POSITION, CAMERA_ROTATION),
            self.layout,
            control_dt=self.dt,
            max_tags=MAX_TAGS,
            tag_map={t.id: (np.array(t.position), t.rotation) for t in self.layout.tags},
        )
        values = {f.name: getattr(base, f.name) for f in fields(base)}
        # No motion capture: the controller gets the estimate now, without a latency.
        values.update(mocap_rate=cam.rate, mocap_latency=0.0)
        return HexrotorFiducialNominalModel(**values, rig=rig)
