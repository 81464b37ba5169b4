"""The fiducial visual-inertial rig (thesis Paper VII): a camera and an IMU among tags.

A sensor rig (a camera and an IMU, like the Skybotix VI-sensor) in a workspace with
AprilTag 36h11 tags. The rig is a free body moved by a stiff tracking controller (the
"carrier", the experimenter's hand) along the trajectory its task gives it, so MuJoCo's
accelerometer and gyro measure a physically consistent motion; the camera detects the
tags at 20 Hz. The policy is an estimator: its action is the rig's pose and velocity.
"""

from __future__ import annotations

import copy
import math
from dataclasses import replace
from typing import Any, ClassVar

import mujoco
import numpy as np

from nocgym.envs.fiducial.scene import (
    CAMERA_POSITION,
    CAMERA_ROTATION,
    GRAVITY,
    PHYSICS_HZ,
    RIG_INERTIA,
    RIG_MASS,
    build_mjcf,
)
from nocgym.envs.fiducial.trajectories import RigTrajectory, camera_rotations
from nocgym.envs.fiducial_tags import (
    LAYOUTS,
    CameraModel,
    ModelDetector,
    RenderedDetector,
    TagLayout,
)
from nocgym.geometry import cross, matrix_to_quat, so3_exp, so3_log
from nocgym.sim import Actuation, HardwareProfile, ObsLayout, RobotEnv
from nocgym.sim.task import Task, resolve_task
from nocgym.specs import IMU_HEAD_BLOCKS, FiducialNominalModel
from nocgym.tags import TAG_FAMILY, Detection

CONTROL_HZ = 200
MAX_TAGS = 8  # detection slots in the observation

# Camera presets by hardware profile name: the camera has no MuJoCo sensor, so its
# presets sit here, next to the IMU presets of profiles/fiducial.toml.
CAMERA_PRESETS: dict[str, CameraModel] = {
    "ideal": CameraModel(
        pixel_noise=0.0, blur_rate=math.inf, min_tag_pixels=1.0, max_view_angle=89.0
    ),
    "nominal": CameraModel(
        pixel_noise=0.5, blur_rate=3.0, extrinsic_position_error=0.005,
        extrinsic_angle_error=0.005,
    ),
    "harsh": CameraModel(
        pixel_noise=1.0, blur_rate=2.0, min_tag_pixels=20.0, max_view_angle=70.0,
        frame_dropout=0.05, miss_probability=0.05, extrinsic_position_error=0.02,
        extrinsic_angle_error=0.02,
    ),
}  # fmt: skip


def detection_blocks(max_tags: int) -> list[tuple]:
    """Observation blocks of one camera frame's detections, ``max_tags`` slots."""
    return [
        ("frame_new", 1, "-", "", "1 on a step that brings a camera frame (20 Hz), else 0"),
        ("tag_count", 1, "-", "", "number of valid detection slots in this step"),
        ("tag_valid", max_tags, "-", "", "1 where a slot holds a detection of this step"),
        ("tag_id", max_tags, "-", "", "36h11 id of each slot's tag, -1 if empty"),
        (
            "tag_corners", 8 * max_tags, "px", "image",
            "per slot u, v of the corners top-left, top-right, bottom-right, bottom-left",
        ),
    ]  # fmt: skip


class DetectionWriter:
    """Writes a frame's detections into the slots of an observation."""

    def __init__(self, layout: ObsLayout, obs: np.ndarray) -> None:
        self.max_tags = layout["tag_valid"].size
        self._frame = obs[layout["frame_new"].slice]
        self._count = obs[layout["tag_count"].slice]
        self._valid = obs[layout["tag_valid"].slice]
        self._ids = obs[layout["tag_id"].slice]
        self._corners = obs[layout["tag_corners"].slice].reshape(self.max_tags, 8)
        self.clear()

    def clear(self) -> None:
        self._frame[:] = 0.0
        self._count[:] = 0.0
        self._valid[:] = 0.0
        self._ids[:] = -1.0
        self._corners[:] = 0.0

    def write(self, detections: list[Detection]) -> int:
        """Fills the slots, the largest tags first; returns how many did not fit."""
        self.clear()
        self._frame[:] = 1.0
        order = sorted(detections, key=lambda d: -_area(d[1]))
        kept = sorted(order[: self.max_tags], key=lambda d: d[0])
        for k, (tag_id, px) in enumerate(kept):
            self._valid[k] = 1.0
            self._ids[k] = tag_id
            self._corners[k] = px.ravel()
        self._count[:] = len(kept)
        return len(detections) - len(kept)


def _area(px: np.ndarray) -> float:
    x, y = px[:, 0], px[:, 1]
    return 0.5 * abs(float(x @ np.roll(y, -1) - y @ np.roll(x, -1)))


# The estimate (the action) and its bounds: position, attitude (w, x, y, z), velocity, valid.
ESTIMATE_LOW = np.array([-100.0] * 3 + [-1.0] * 4 + [-50.0] * 3 + [0.0])
ESTIMATE_HIGH = np.array([100.0] * 3 + [1.0] * 4 + [50.0] * 3 + [1.0])
CARRIER_AXES = ("fx", "fy", "fz", "tx", "ty", "tz")
# The carrier's wrench goes to the actuators' feedforward rows, bounded (N, N m).
CARRIER_ROWS = [3 * i + 2 for i in range(6)]
CARRIER_LIMIT = 1e3


class FiducialLocalizationEnv(RobotEnv):
    """A camera-IMU rig carried among AprilTags (thesis Paper VII) and the task it runs.

    ## Description
    A rig (camera and IMU, 0.3 kg) is carried through a workspace with AprilTag 36h11
    tags (``layout``, ``nocgym.envs.fiducial_tags.LAYOUTS``):

    | layout | tags | what it tests |
    |---|---|---|
    | ``table`` | 3, flat on a table, one orientation | tag map accuracy (Paper VII "table") |
    | ``sparse`` | 4, sparsely in a 4 x 4 x 4 m room | no tag in view, fast ("dataset_1") |
    | ``loop`` | 30, outer walls of a 14 x 10 m ring corridor | loop closure ("cube") |

    The task (``task``, by default ``"localization"``:
    ``nocgym.envs.fiducial.localization.Localize``) gives the carrier its trajectory
    (``carry``) and scores the estimate; its own documentation follows this one. The
    workspace frame is the frame of the reference tag (``nominal_model().reference_tag``,
    id 0); the rig's IMU frame is the estimated body frame.

    ## Action space: the estimate
    | index | meaning | unit | frame |
    |---|---|---|---|
    | 0-2 | position of the IMU | m | workspace |
    | 3-6 | attitude (w, x, y, z), normalised by the task | - | workspace<-IMU |
    | 7-9 | velocity of the IMU | m/s | workspace |
    | 10 | estimate valid: > 0.5 if the estimator has one | - | |

    Bounds: +-100 m, +-1, +-50 m/s, [0, 1]. NaN or inf is refused with a ``ValueError``.
    By default (``action_units="normalized"``) each element is in [-1, 1] and maps
    linearly onto its bounds (0 is their middle); ``action_units="physical"`` takes the
    units above. The estimate moves nothing: the carrier moves the rig.

    ## Observation space
    The robot's blocks (the task adds none):

    | block | unit | frame | description |
    |---|---|---|---|
    | ``accel`` | m/s^2 | imu | specific force, 200 Hz |
    | ``gyro`` | rad/s | imu | angular velocity, 200 Hz |
    | ``time`` | s | | time since reset |
    | ``frame_new`` | - | | 1 on a step that brings a camera frame (every 10th) |
    | ``tag_count`` | - | | number of detections in this step |
    | ``tag_valid`` | - | | ``max_tags`` flags, 1 where a slot holds a detection |
    | ``tag_id`` | - | | ``max_tags`` ids, -1 where empty |
    | ``tag_corners`` | px | image | ``8 max_tags``: u, v of the 4 corners per slot |

    A variable number of detections fits the fixed space through ``max_tags`` slots with
    validity flags: a frame's detections (sorted by id; when more than ``max_tags`` tags
    are seen, the largest in the image are kept) appear only in the step the frame
    arrives; the other steps have ``frame_new = 0`` and empty slots. Corners are in
    OpenCV pixel coordinates (pinhole, ``nominal_model().camera_matrix``), in the order of
    ``nocgym.tags.tag_corners``. ``nocgym.tags.decode_detections`` turns a slot block back into a
    list. The IMU measures the specific force and rate of the rig's IMU frame with white
    noise, a random-walk bias and a turn-on bias (profile).

    ## Detection model (``detector="model"``)
    Pinhole projection of the true corners; a tag is detected when all its corners lie in
    the image and in front of the camera, its shortest side spans ``min_tag_pixels``, it
    is seen within ``max_view_angle`` of its normal, and no scene geometry hides a corner
    (``mj_ray``). Frames while the rig turns faster than ``blur_rate`` have no detections
    (motion blur); frames may be lost and tags missed at random; corners carry Gaussian
    noise of ``pixel_noise`` px. ``detector="rendered"`` renders the rig's MuJoCo camera
    instead (tag textures from OpenCV's 36h11 dictionary), blurs the image along the
    rotation during the exposure, and runs OpenCV's aruco AprilTag detector (about 40 ms
    per frame). Camera presets: ``CAMERA_PRESETS`` by profile name; ``camera=`` overrides.
    The camera-IMU extrinsics are drawn every reset around the spec sheet's
    (``extrinsic_position_error``, ``extrinsic_angle_error``).

    ## Info
    Every step's ``info`` has ``frame_reason`` (``""``, ``"blur"``, ``"lost"``) and
    ``detections`` on frame steps, and ``true_state``: ``position``, ``quat``,
    ``velocity`` of the IMU in the workspace frame, ``angular_velocity`` (IMU frame).
    ``reset`` returns ``info["tags"]``: the true tag poses in the workspace frame (for
    map metrics).

    ## Timing
    Physics and the carrier at 1 kHz (the carrier's wrench is held over each policy
    step); IMU samples and the policy at 200 Hz (``dt = 0.005``); camera frames at
    20 Hz, at the time of the step they arrive in (hardware-synchronised, as on the
    VI-sensor).

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | ``task`` | ``"localization"`` | a name of ``TASKS``, a ``"module:Class"`` or a ``Task`` |
    | ``layout`` | ``"table"`` | ``"table"``, ``"sparse"``, ``"loop"`` or a ``TagLayout`` |
    | ``profile`` | ``"nominal"`` | IMU preset (``profiles/fiducial.toml``), table or profile |
    | ``camera`` | ``None`` | ``CameraModel`` or dict of its fields over the preset |
    | ``detector`` | ``"model"`` | ``"model"`` or ``"rendered"`` |
    | ``max_tags`` | ``8`` | detection slots |
    | ``action_units`` | ``"normalized"`` | or ``"physical"`` (see the action space) |
    | ``render_mode`` | ``None`` | ``"rgb_array"``: camera ``overview`` |
    | other keywords | | the task's (see its documentation) |

    A task whose ``duration`` is ``None`` runs for the layout's (table 40 s, sparse 60 s,
    loop 70 s).
    """

    robot = "fiducial"
    TASKS: ClassVar[dict[str, str]] = {"localization": "nocgym.envs.fiducial.localization:Localize"}
    action_modes: ClassVar[tuple[str, ...]] = ("estimate",)
    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": CONTROL_HZ}

    def __init__(
        self,
        task: str | Task = "localization",
        layout: str | TagLayout = "table",
        profile: str | dict[str, Any] | HardwareProfile = "nominal",
        camera: CameraModel | dict[str, Any] | None = None,
        detector: str = "model",
        max_tags: int = MAX_TAGS,
        action_units: str = "normalized",
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        **task_options: Any,
    ) -> None:
        if isinstance(layout, str):
            if layout not in LAYOUTS:
                raise ValueError(f"unknown layout {layout!r}; use one of {sorted(LAYOUTS)}")
            layout = LAYOUTS[layout]
        if detector not in ("model", "rendered"):
            raise ValueError(f"detector must be 'model' or 'rendered', got {detector!r}")
        if max_tags < 1:
            raise ValueError("max_tags must be >= 1")
        self.layout = layout
        task = resolve_task(task, self.TASKS, task_options)
        if getattr(task, "duration", None) is None:  # the layout's, on this env's own copy
            task = copy.copy(task)
            task.duration = float(layout.duration)
        self.episode_seconds = task.duration
        self.obs_layout = ObsLayout([*IMU_HEAD_BLOCKS, *detection_blocks(max_tags), *task.blocks])
        name = profile if isinstance(profile, str) else getattr(profile, "name", "nominal")
        base = CAMERA_PRESETS.get(name, CAMERA_PRESETS["nominal"])
        if isinstance(camera, dict):
            camera = replace(base, **camera)
        self.camera_model = camera or base
        super().__init__(
            build_mjcf(layout, self.camera_model),
            physics_dt=1.0 / PHYSICS_HZ,
            control_dt=1.0 / CONTROL_HZ,
            actuation=[Actuation(f"carrier_{a}") for a in CARRIER_AXES],
            action_mode="estimate",
            action_low=ESTIMATE_LOW,
            action_high=ESTIMATE_HIGH,
            profile=profile,
            task=task,
            action_units=action_units,
            render_mode=render_mode,
            width=width,
            height=height,
            camera="overview",
        )
        self.observe_channels(
            self._obs,
            {
                "accel": [f"accel[{i}]" for i in range(3)],
                "gyro": [f"gyro[{i}]" for i in range(3)],
            },
        )
        self._writer = DetectionWriter(self.obs_layout, self._obs)
        self._time_obs = self.obs_layout["time"].start
        self._estimate_map = (self._action_map(), ESTIMATE_LOW.tolist(), ESTIMATE_HIGH.tolist())
        self._carrier_map = (CARRIER_ROWS, [-CARRIER_LIMIT] * 6, [CARRIER_LIMIT] * 6)
        self._wrench = np.zeros(6)  # the carrier's wrench of this step, as the loop took it
        m, d = self.model, self.data
        self._rig = self._body_id("rig")
        self._cam_site = self._id(mujoco.mjtObj.mjOBJ_SITE, "camera", "site")
        self._cam = self._id(mujoco.mjtObj.mjOBJ_CAMERA, "rig_camera", "camera")
        self._xpos, self._xmat = d.xpos[self._rig], d.xmat[self._rig]
        self._qpos, self._qvel = d.qpos, d.qvel
        self._frame_steps = round(PHYSICS_HZ / self.camera_model.rate)
        if abs(self._frame_steps * self.camera_model.rate - PHYSICS_HZ) > 1e-9:
            raise ValueError(f"camera rate must divide {PHYSICS_HZ} Hz")
        self.detector_kind = detector
        self._model_detector = ModelDetector(m, layout, self.camera_model, self._rig)
        self._rendered: RenderedDetector | None = None
        ref = layout.tag(layout.reference)
        self._r_tw = ref.rotation.T  # workspace <- world
        self._p_ref = np.asarray(ref.position)
        self.trajectory: RigTrajectory | None = None
        self.extrinsics = (np.array(CAMERA_POSITION), CAMERA_ROTATION.copy())
        self._inertia = np.array(RIG_INERTIA)

    # -- actuation: the estimate and the carrier ----------------------------------------
    def _action_map(self) -> list[int]:
        # The estimate commands nothing. It takes the carriers' PD target rows, which no
        # actuator reads (kp = kd = 0), so that the loop validates and clips it as any
        # action; the carrier's wrench goes to the feedforward rows (_before_physics).
        return [3 * (i // 2) + i % 2 for i in range(len(ESTIMATE_LOW))]

    def _before_physics(self) -> None:
        self._writer.clear()  # the slots hold a frame's detections in its step only
        super()._before_physics()
        loop = self._loop
        loop.set_action_map(*self._carrier_map)
        loop.set_action(self._carrier_wrench(), self._wrench)
        loop.set_action_map(*self._estimate_map)

    def carry(self, trajectory: RigTrajectory) -> None:
        """Has the carrier move the rig's camera along ``trajectory`` this episode: the rig
        starts there at rest. A task calls this in its ``reset``."""
        self.trajectory = trajectory
        self._plan()
        self._qpos[0:3], self._qpos[3:7] = self._ref_p[0], matrix_to_quat(self._ref_r[0])
        self._qvel[:] = 0.0
        # The carrier already holds the rig still: the first IMU sample reads gravity.
        self.data.ctrl[:] = self._hold_wrench()

    def _plan(self) -> None:
        """The IMU's reference on the control grid (pose, velocity, acceleration, body
        rate and its derivative), for the carrier: computed once per episode."""
        h = self.dt
        n = round(self.duration / h) + 3
        t = h * np.arange(n)
        values = self.trajectory.spline(np.minimum(t, self.trajectory.t_end))
        r_wc = camera_rotations(values[:, 3], values[:, 4], values[:, 5])
        r_bv, rot = self.extrinsics
        r_wb = r_wc @ rot.T
        p = values[:, :3] - r_wb @ r_bv
        w = so3_log(np.einsum("nji,njk->nik", r_wb[:-1], r_wb[1:])) / h
        self._ref_p, self._ref_r = p, r_wb
        self._ref_v = np.gradient(p, h, axis=0)
        self._ref_a = np.gradient(self._ref_v, h, axis=0)
        w_mid = np.vstack([w[:1], 0.5 * (w[:-1] + w[1:]), w[-1:]])  # at the grid points
        self._ref_w = w_mid
        self._ref_alpha = np.gradient(w_mid, h, axis=0)

    def _hold_wrench(self) -> np.ndarray:
        """The carrier's wrench (IMU frame) holding the rig still at its start."""
        return np.concatenate([RIG_MASS * GRAVITY * self._ref_r[0][2], np.zeros(3)])

    def _initial_actuation(self) -> tuple[np.ndarray, np.ndarray]:
        command = np.zeros((6, 3))
        command[:, 2] = self._hold_wrench()
        return command, command[:, 2].copy()

    def _carrier_wrench(self) -> np.ndarray:
        """Force and torque (IMU frame) that keep the rig on its reference: feedforward
        of its derivatives and a stiff PD on the error (20 rad/s)."""
        k = min(self._steps // self.decimation, len(self._ref_p) - 1)
        r = self._xmat.reshape(3, 3)
        wn, zeta = 20.0, 0.9
        kp, kd = wn * wn, 2 * zeta * wn
        p, v, w = self._xpos, self._qvel[0:3], self._qvel[3:6]
        a = self._ref_a[k] + kp * (self._ref_p[k] - p) + kd * (self._ref_v[k] - v)
        a[2] += GRAVITY
        force = RIG_MASS * (r.T @ a)
        J = self._inertia
        r_err = r.T @ self._ref_r[k]
        e_r = so3_log(r_err)
        torque = J * (self._ref_alpha[k] + kp * e_r + kd * (r_err @ self._ref_w[k] - w))
        torque += cross(w, J * w)
        return np.concatenate([force, torque])

    # -- episode --------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = super().reset(seed=seed, options=options)
        info["tags"] = self.true_tags()
        return obs, info

    def _reset_task(self, rng: np.random.Generator, options: dict[str, Any]) -> None:
        # This episode's camera-IMU extrinsics, then the task's draws (its trajectory).
        cam = self.camera_model
        r_bv = np.array(CAMERA_POSITION) + rng.normal(0.0, 1.0, 3) * cam.extrinsic_position_error
        rot = CAMERA_ROTATION @ so3_exp(rng.normal(0.0, 1.0, 3) * cam.extrinsic_angle_error)
        self.extrinsics = (r_bv, rot)
        m = self.model
        m.site_pos[self._cam_site], m.site_quat[self._cam_site] = r_bv, matrix_to_quat(rot)
        m.cam_pos[self._cam] = r_bv
        m.cam_quat[self._cam] = matrix_to_quat(rot @ np.diag([1.0, -1.0, -1.0]))
        self.trajectory = None
        super()._reset_task(rng, options)
        if self.trajectory is None:
            raise RuntimeError(f"task {self.task.name!r} gave the carrier no trajectory (carry)")
        self.frames = self.empty_frames = 0
        self._frame_reason = ""
        self._detections: list[Detection] = []
        self._new_frame = False

    # -- sensing --------------------------------------------------------------------------
    def _observe_robot(self, obs: np.ndarray) -> None:
        # After physics (and at reset): the camera when a frame is due, then the clock;
        # the compiled loop has written the IMU channels.
        self._new_frame = self._steps % self._frame_steps == 0
        if self._new_frame:
            self._camera_frame(self.np_random)
        obs[self._time_obs] = self._steps * self.physics_dt

    def _camera_frame(self, rng: np.random.Generator) -> None:
        """Takes a camera frame from the current state: its detections go to the slots."""
        d = self.data
        p_c = d.site_xpos[self._cam_site].copy()
        r_wc = d.site_xmat[self._cam_site].reshape(3, 3).copy()
        omega = self._qvel[3:6]
        if self.detector_kind == "rendered":
            if self._rendered is None:
                self._rendered = RenderedDetector(self.model, "rig_camera", self.camera_model)
            omega_cam = self.extrinsics[1].T @ omega
            dets, reason = self._rendered.detect(d, omega_cam, rng)
        else:
            rate = math.sqrt(float(omega @ omega))
            dets, reason = self._model_detector.detect(d, p_c, r_wc, rate, rng)
        self._dropped = self._writer.write(dets)
        self._detections, self._frame_reason = dets, reason
        self.frames += 1
        self.empty_frames += not dets

    def _step_info(self, info: dict[str, Any], terminated: bool, truncated: bool) -> None:
        if self._new_frame:
            info["frame_reason"] = self._frame_reason
            info["detections"] = len(self._detections)
        super()._step_info(info, terminated, truncated)

    # -- named state --------------------------------------------------------------------
    def workspace_state(self) -> dict[str, np.ndarray]:
        """The rig's true state: ``position``, ``quat`` (w, x, y, z), ``velocity`` of the
        IMU in the workspace frame and its ``angular_velocity`` in the IMU frame."""
        r = self._r_tw
        r_wb = self._xmat.reshape(3, 3)
        return {
            "position": r @ (self._xpos - self._p_ref),
            "quat": matrix_to_quat(r @ r_wb),
            "velocity": r @ self._qvel[0:3],
            "angular_velocity": self._qvel[3:6].copy(),
        }

    def _robot_state(self) -> dict[str, Any]:
        return self.workspace_state()

    def true_tags(self) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        """True pose of every tag in the workspace frame: id -> (position, quat)."""
        r = self._r_tw
        return {
            t.id: (r @ (np.asarray(t.position) - self._p_ref), matrix_to_quat(r @ t.rotation))
            for t in self.layout.tags
        }

    def render_camera(self) -> np.ndarray:
        """The rig camera's current grey image, as the rendered detector sees it."""
        if self._rendered is None:
            self._rendered = RenderedDetector(self.model, "rig_camera", self.camera_model)
        return self._rendered.image(self.data, np.zeros(3))

    def close(self) -> None:
        if self._rendered is not None:
            self._rendered.close()
            self._rendered = None
        super().close()

    def nominal_model(self) -> FiducialNominalModel:
        size = {t.size for t in self.layout.tags}
        if len(size) != 1:
            raise ValueError("the layout's tags must share one size")
        return rig_nominal_model(
            self.profile,
            self.camera_model,
            (CAMERA_POSITION, CAMERA_ROTATION),
            self.layout,
            control_dt=self.dt,
            max_tags=self.obs_layout["tag_valid"].size,
            tag_size=size.pop(),
        )


def rig_nominal_model(
    profile: HardwareProfile,
    camera: CameraModel,
    extrinsics: tuple[Any, np.ndarray],
    layout: TagLayout,
    **fields: Any,
) -> FiducialNominalModel:
    """The spec sheet of a camera-IMU rig: the camera's intrinsics and nominal
    ``extrinsics`` (position, R_BV in the IMU frame), the IMU of ``profile`` (sensors
    ``accel`` and ``gyro``), the layout's reference tag; ``fields`` adds the rest
    (``control_dt``, ``max_tags``, ``tag_size`` or ``tag_map``...)."""
    accel, gyro = profile.sensor("accel"), profile.sensor("gyro")
    k = camera.matrix
    k.setflags(write=False)
    rot = np.array(extrinsics[1])
    rot.setflags(write=False)
    return FiducialNominalModel(
        **{"tag_size": layout.tags[0].size, **fields},
        camera_matrix=k,
        width=camera.width,
        height=camera.height,
        camera_rate=camera.rate,
        pixel_noise=camera.pixel_noise,
        camera_position=extrinsics[0],
        camera_rotation=rot,
        tag_family=TAG_FAMILY,
        reference_tag=layout.reference,
        imu_rate=gyro.rate or float(PHYSICS_HZ),
        accel_noise_density=accel.noise_density,
        accel_bias_density=accel.bias_density,
        accel_bias_init=accel.bias_init_std,
        gyro_noise_density=gyro.noise_density,
        gyro_bias_density=gyro.bias_density,
        gyro_bias_init=gyro.bias_init_std,
        gravity=GRAVITY,
    )
