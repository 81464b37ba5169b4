"""Estimators as policies: the localization env's estimate action, and estimators that
feed a controller (composed policies for closed-loop flight without motion capture)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from nocgym.estimation.ekf import EKFConfig, FiducialEKF
from nocgym.estimation.vision import VisionOnlyEstimator
from nocgym.geometry import matrix_to_quat
from nocgym.sim import ObsLayout
from nocgym.specs import MOCAP_HEAD_BLOCKS
from nocgym.tags import decode_detections

NO_ESTIMATE = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])


def make_ekf(env: gym.Env, config: EKFConfig | None = None, **overrides: Any) -> FiducialEKF:
    """The Paper VII EKF for an env with a fiducial rig, built from its spec sheet (the
    ``rig`` part of a vehicle's spec sheet)."""
    m = env.unwrapped.nominal_model()
    m = getattr(m, "rig", None) or m
    return FiducialEKF(
        m.camera_matrix,
        m.width,
        m.height,
        m.tag_size,
        np.asarray(m.camera_position),
        m.camera_rotation,
        m.reference_tag,
        config or EKFConfig.from_nominal(m, **overrides),
    )


class ImuCameraStream:
    """Feeds an EKF from observations with ``accel``, ``gyro``, ``time`` and detection
    blocks: initialization at the first step (and after a reset of ``time``), one
    prediction per step, one update per camera frame."""

    def __init__(self, env: gym.Env, ekf: FiducialEKF) -> None:
        self.layout = layout = env.unwrapped.obs_layout
        self.ekf = ekf
        self._s = {b.name: b.slice for b in layout}
        self._t: float | None = None
        self._gyro = np.zeros(3)
        self.last_report: dict[str, Any] | None = None

    def reset(self) -> None:
        self.ekf.reset()
        self._t = None

    def __call__(self, obs: np.ndarray) -> FiducialEKF:
        s = self._s
        t = float(obs[s["time"]][0])
        f, w = obs[s["accel"]], obs[s["gyro"]]
        if self._t is None or t < self._t:
            self.ekf.reset()
            self.ekf.initialize(f, t)
        else:
            # The accelerometer holds the specific force of the step just taken (the
            # simulator's force is constant over a policy step); the rate changes within
            # it: the trapezoid of the samples at its ends.
            self.ekf.predict(f, 0.5 * (w + self._gyro), t - self._t)
        self._t, self._gyro = t, np.array(w)
        self.last_report = None
        if obs[s["frame_new"]][0] > 0.5:
            self.last_report = self.ekf.update(decode_detections(self.layout, obs))
        return self.ekf


class FiducialEKFPolicy:
    """The Paper VII EKF as the policy of ``nocgym/Fiducial-Localization-v0``.

    ``FiducialEKFPolicy(env, config=None, **overrides)``; ``act(obs)`` returns the
    estimate action (position, quat, velocity, valid). ``ekf`` is the filter.
    """

    def __init__(self, env: gym.Env, config: EKFConfig | None = None, **overrides: Any) -> None:
        self.ekf = make_ekf(env, config, **overrides)
        self.stream = ImuCameraStream(env, self.ekf)
        self._scaling = env.unwrapped.action_scaling

    def reset(self) -> None:
        self.stream.reset()

    def act(self, obs: np.ndarray) -> np.ndarray:
        est = self.stream(np.asarray(obs, dtype=np.float64)).estimate()
        if est is None:
            return self._scaling.to_env(NO_ESTIMATE)
        return self._scaling.to_env(
            np.concatenate(
                [est["position"], matrix_to_quat(est["rotation"]), est["velocity"], [1.0]]
            )
        )


class VisionOnlyPolicy:
    """The vision-only baseline as a policy of the localization env: per-frame PnP,
    finite-differenced velocity, no estimate while no mapped tag is in view."""

    def __init__(self, env: gym.Env) -> None:
        u = env.unwrapped
        m = u.nominal_model()
        self.layout = u.obs_layout
        self._s = {b.name: b.slice for b in self.layout}
        self.estimator = VisionOnlyEstimator(
            m.camera_matrix, m.tag_size, np.asarray(m.camera_position), m.camera_rotation,
            m.reference_tag,
        )  # fmt: skip
        self._t: float | None = None
        self._scaling = u.action_scaling

    def reset(self) -> None:
        self.estimator.reset()
        self._t = None

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        t = float(obs[self._s["time"]][0])
        if self._t is None or t < self._t:
            self.estimator.reset()
        self._t = t
        e = self.estimator
        if obs[self._s["frame_new"]][0] > 0.5:
            e.update(decode_detections(self.layout, obs), t)
        if not e.valid or e.pose is None:
            return self._scaling.to_env(NO_ESTIMATE)
        R, p = e.pose
        return self._scaling.to_env(np.concatenate([p, matrix_to_quat(R), e.velocity, [1.0]]))


class MocapView:
    """An env as a motion-capture controller sees it: the head blocks it expects
    (``head``, by default the hexrotor's position, quat, gyro, time), then the env's task
    blocks; the env's actions and spec sheet. Controllers (the cascade, ``MPCPolicy``)
    are built on it as on an env."""

    def __init__(self, env: gym.Env, head: list[tuple] | None = None) -> None:
        u = env.unwrapped
        self._env = u
        self.unwrapped = self
        own = {"accel", "gyro", "time", "frame_new", "tag_count", "tag_valid", "tag_id"}
        own.add("tag_corners")
        self.task_blocks = [b for b in u.obs_layout if b.name not in own]
        blocks = [*(head or MOCAP_HEAD_BLOCKS)]
        blocks += [(b.name, b.size, b.unit, b.frame, b.description) for b in self.task_blocks]
        self.obs_layout = ObsLayout(blocks)
        self.action_space = u.action_space
        self.action_scaling = u.action_scaling
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (self.obs_layout.size,))
        self.action_mode = u.action_mode
        self.dt = u.dt

    def nominal_model(self) -> Any:
        return self._env.nominal_model()


class EstimatorController:
    """A composed policy: the Paper VII EKF estimates the state from the IMU and the tag
    detections, and a controller built for motion capture flies on the estimate.

    ``EstimatorController(env, controller_factory)``: ``controller_factory(view)`` builds
    any policy with ``reset()`` and ``act(obs)`` on a ``MocapView`` of ``env`` (the
    cascade reference controller, an MPC policy). Each step the estimate becomes the
    view's position, attitude and rate blocks; the task blocks pass through. Until the
    filter has a workspace estimate the rotors hold the nominal hover speed.
    """

    def __init__(
        self, env: gym.Env, controller_factory: Any, config: EKFConfig | None = None
    ) -> None:
        self.view = MocapView(env)
        self.ekf = make_ekf(env, config)
        self.stream = ImuCameraStream(env, self.ekf)
        self.controller = controller_factory(self.view)
        lay, own = self.view.obs_layout, env.unwrapped.obs_layout
        self._out = np.zeros(lay.size)
        self._pos, self._quat = lay["position"].slice, lay["quat"].slice
        self._gyro, self._time = lay["gyro"].slice, lay["time"].slice
        self._copy = [(lay[b.name].slice, own[b.name].slice) for b in self.view.task_blocks]
        self._time_in = own["time"].slice
        hover = np.full(env.action_space.shape, self.view.nominal_model().hover_speed)
        self._hover = env.unwrapped.action_scaling.to_env(hover)
        self.estimates: list[dict[str, np.ndarray]] = []

    def reset(self) -> None:
        self.stream.reset()
        self.controller.reset()

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        est = self.stream(obs).estimate()
        if est is None:
            return self._hover.copy()
        o = self._out
        o[self._pos], o[self._quat] = est["position"], matrix_to_quat(est["rotation"])
        o[self._gyro], o[self._time] = est["angular_velocity"], obs[self._time_in]
        for dst, src in self._copy:
            o[dst] = obs[src]
        return self.controller.act(o.copy())


class FiducialCascade(EstimatorController):
    """The EKF feeding the hexrotor's cascaded reference controller (``HexrotorCascade``)."""

    def __init__(self, env: gym.Env, config: EKFConfig | None = None) -> None:
        from nocgym.controllers.hexrotor import HexrotorCascade

        super().__init__(env, HexrotorCascade, config)
