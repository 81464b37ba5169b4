"""Estimators as policies: the localization env's estimate action, and estimators that
feed a controller (composed policies for closed-loop flight without motion capture).

Like the controllers they are built from an observation layout, a spec sheet and the
env's action scaling (``Cls.from_env(env)`` takes them from an env).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from nocgym.controllers.base import Controller
from nocgym.estimation.ekf import EKFConfig, FiducialEKF
from nocgym.estimation.vision import VisionOnlyEstimator
from nocgym.geometry import matrix_to_quat
from nocgym.sim import ObsLayout
from nocgym.sim.actions import ActionScaling
from nocgym.specs import ESTIMATE_HEAD_BLOCKS, MOCAP_HEAD_BLOCKS, FiducialNominalModel
from nocgym.tags import decode_detections

NO_ESTIMATE = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
# The blocks of a fiducial rig's own sensors; the others are a task's.
RIG_BLOCKS = frozenset(
    {"accel", "gyro", "time", "frame_new", "tag_count", "tag_valid", "tag_id", "tag_corners"}
)


def rig_of(spec: Any) -> FiducialNominalModel:
    """The fiducial rig's spec sheet: the sheet itself, or a vehicle's ``rig`` part."""
    return getattr(spec, "rig", None) or spec


def make_ekf(spec: Any, config: EKFConfig | None = None, **overrides: Any) -> FiducialEKF:
    """The Paper VII EKF for a spec sheet with a fiducial rig (or a vehicle's with one)."""
    m = rig_of(spec)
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

    def __init__(self, obs_layout: ObsLayout, ekf: FiducialEKF) -> None:
        self.layout = layout = obs_layout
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


class FiducialEKFPolicy(Controller):
    """The Paper VII EKF as the policy of ``nocgym/Fiducial-Localization-v0``.

    ``FiducialEKFPolicy.from_env(env, config=None, **overrides)``; ``act(obs)`` returns
    the estimate action (position, quat, velocity, valid). ``ekf`` is the filter.
    """

    def __init__(
        self,
        obs_layout: ObsLayout,
        spec: FiducialNominalModel,
        action_scaling: ActionScaling | None = None,
        config: EKFConfig | None = None,
        **overrides: Any,
    ) -> None:
        super().__init__(obs_layout, spec, action_scaling)
        self.ekf = make_ekf(spec, config, **overrides)
        self.stream = ImuCameraStream(obs_layout, self.ekf)

    def reset(self) -> None:
        self.stream.reset()

    def act(self, obs: np.ndarray) -> np.ndarray:
        est = self.stream(np.asarray(obs, dtype=np.float64)).estimate()
        if est is None:
            return self.to_env(NO_ESTIMATE)
        return self.to_env(
            np.concatenate(
                [est["position"], matrix_to_quat(est["rotation"]), est["velocity"], [1.0]]
            )
        )


class VisionOnlyPolicy(Controller):
    """The vision-only baseline as a policy of the localization env: per-frame PnP,
    finite-differenced velocity, no estimate while no mapped tag is in view."""

    def __init__(
        self,
        obs_layout: ObsLayout,
        spec: FiducialNominalModel,
        action_scaling: ActionScaling | None = None,
    ) -> None:
        super().__init__(obs_layout, spec, action_scaling)
        m = spec
        self._s = {b.name: b.slice for b in self.layout}
        self.estimator = VisionOnlyEstimator(
            m.camera_matrix, m.tag_size, np.asarray(m.camera_position), m.camera_rotation,
            m.reference_tag,
        )  # fmt: skip
        self._t: float | None = None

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
            return self.to_env(NO_ESTIMATE)
        R, p = e.pose
        return self.to_env(np.concatenate([p, matrix_to_quat(R), e.velocity, [1.0]]))


def mocap_layout(obs_layout: ObsLayout, head: list[tuple] | None = None) -> ObsLayout:
    """The layout a motion-capture controller expects of a rig's env: the head blocks
    (``head``, by default the hexrotor's position, quat, gyro, time), then the env's task
    blocks (those that are not the rig's sensors)."""
    blocks = [*(head or MOCAP_HEAD_BLOCKS)]
    blocks += [
        (b.name, b.size, b.unit, b.frame, b.description)
        for b in obs_layout
        if b.name not in RIG_BLOCKS
    ]
    return ObsLayout(blocks)


class EstimatorController(Controller):
    """A composed policy: the Paper VII EKF estimates the state from the IMU and the tag
    detections, and a controller built for motion capture flies on the estimate.

    ``EstimatorController.from_env(env, controller_factory)``:
    ``controller_factory(layout, spec, action_scaling)`` builds any policy with
    ``reset()`` and ``act(obs)`` for the motion-capture layout (``mocap_layout`` with
    ``ESTIMATE_HEAD_BLOCKS``) of the env (a controller class such as the cascade,
    ``MPCPolicy.from_spec``). Each step the estimate becomes that layout's position,
    attitude, rate and velocity blocks (the velocity block tells the controllers'
    ``MocapEstimator`` to take the estimate as it is); the task blocks pass through.
    Until the filter has a workspace estimate the rotors hold the nominal hover speed.
    """

    def __init__(
        self,
        obs_layout: ObsLayout,
        spec: Any,
        action_scaling: ActionScaling | None,
        controller_factory: Any,
        config: EKFConfig | None = None,
    ) -> None:
        super().__init__(obs_layout, spec, action_scaling)
        self.view_layout = lay = mocap_layout(obs_layout, ESTIMATE_HEAD_BLOCKS)
        self.ekf = make_ekf(spec, config)
        self.stream = ImuCameraStream(obs_layout, self.ekf)
        self.controller = controller_factory(lay, spec, action_scaling)
        own = obs_layout
        self._out = np.zeros(lay.size)
        self._pos, self._quat = lay["position"].slice, lay["quat"].slice
        self._gyro, self._time = lay["gyro"].slice, lay["time"].slice
        self._vel = lay["velocity"].slice
        self._copy = [
            (lay[b.name].slice, own[b.name].slice) for b in own if b.name not in RIG_BLOCKS
        ]
        self._time_in = own["time"].slice
        self._hover = self.to_env(np.full(np.shape(spec.allocation)[1], spec.hover_speed))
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
        o[self._vel] = est["velocity"]
        for dst, src in self._copy:
            o[dst] = obs[src]
        return self.controller.act(o.copy())

    def set_latency(self, latency: str | float) -> bool:
        """The runner's latency mode, for the controller (an asynchronous MPC charges its
        compute time itself: True)."""
        from nocgym.bench.policy import tell_latency

        return tell_latency(self.controller, latency)

    def stats(self) -> dict[str, Any]:
        """The controller's own statistics (an MPC's solve times), if it keeps any."""
        get = getattr(self.controller, "stats", None)
        return dict(get()) if callable(get) else {}


class FiducialCascade(EstimatorController):
    """The EKF feeding the hexrotor's cascaded reference controller (``HexrotorCascade``)."""

    def __init__(
        self,
        obs_layout: ObsLayout,
        spec: Any,
        action_scaling: ActionScaling | None = None,
        config: EKFConfig | None = None,
    ) -> None:
        from nocgym.controllers.hexrotor import HexrotorCascade

        super().__init__(obs_layout, spec, action_scaling, HexrotorCascade, config)


class FiducialMPC(EstimatorController):
    """The EKF feeding the hexrotor NMPC: ``MPCPolicy`` with its published hexrotor cost
    (or ``options`` as for ``MPCPolicy``: ``cost``, ``method``, ``asynchronous``, ...)
    flies on the estimate. ``FiducialMPC.from_env(env, **options)``; in a suite file,
    ``kind = "class"``, ``target = "nocgym.estimation.policy:FiducialMPC"``.

    The published hexrotor cost re-solves every 10 ms, its node spacing; the fiducial
    hexrotor acts every 5 ms, so the default ``cost`` is the override ``{"solver":
    {"resolve_every": 2}}`` (a ``cost`` of your own replaces it).
    """

    def __init__(
        self,
        obs_layout: ObsLayout,
        spec: Any,
        action_scaling: ActionScaling | None = None,
        config: EKFConfig | None = None,
        **options: Any,
    ) -> None:
        from nocgym.controllers.mpc.policy import MPCPolicy

        options.setdefault("cost", {"solver": {"resolve_every": 2}})

        def mpc(layout: ObsLayout, spec: Any, scaling: ActionScaling | None) -> MPCPolicy:
            return MPCPolicy.from_spec(layout, spec, scaling, **options)

        super().__init__(obs_layout, spec, action_scaling, mpc, config)
