"""Cascaded PD flight control: the reference policy of the hexrotor envs (thesis Paper I).

Position PID -> desired acceleration -> collective thrust and attitude -> attitude PD
(body moments) -> allocation pseudo-inverse -> rotor speeds, with a small estimator in
front that turns the late, noisy and sometimes missing motion-capture frames and the
gyro into a current pose and velocity, as the onboard computer of a real vehicle must.
"""

from __future__ import annotations

import itertools
import math
from collections import deque

import numpy as np
from scipy.linalg import solve_discrete_are

from nocgym.controllers.base import Controller
from nocgym.geometry import (
    cross,
    euler_to_matrix,
    quat_to_matrix,
    quat_yaw,
    so3_exp,
    so3_log,
    wrap_angle,
)
from nocgym.sim.actions import ActionScaling
from nocgym.sim.layout import ObsLayout
from nocgym.specs import HexrotorNominalModel

Knot = tuple[float, np.ndarray, np.ndarray, np.ndarray]  # time, position, velocity, accel


class Spline:
    """Quintic pieces through knots (t, position, velocity, acceleration), per axis; after
    the last knot an exponential stop from its velocity with time constant ``stop`` s."""

    # Boundary conditions on p(s T) = sum c_k s^k, s in [0, 1]: p, T v, T^2 a at both ends.
    _M = np.array(
        [
            [1, 0, 0, 0, 0, 0],
            [0, 1, 0, 0, 0, 0],
            [0, 0, 2, 0, 0, 0],
            [1, 1, 1, 1, 1, 1],
            [0, 1, 2, 3, 4, 5],
            [0, 0, 2, 6, 12, 20],
        ],
        dtype=np.float64,
    )

    def __init__(self, knots: list[Knot], stop: float = 0.5) -> None:
        self.pieces = []
        for (t0, p0, v0, a0), (t1, p1, v1, a1) in itertools.pairwise(knots):
            T = t1 - t0
            if T > 1e-6:
                rhs = np.array([p0, v0 * T, a0 * T * T, p1, v1 * T, a1 * T * T])
                self.pieces.append((t0, T, np.linalg.solve(self._M, rhs)))
        self.t_end, self.p_end, self.v_end, _ = knots[-1]
        self.stop = stop

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration at time t."""
        for t0, T, c in self.pieces:
            if t < t0 + T:
                s = max(0.0, (t - t0) / T)
                p = c[0] + s * (c[1] + s * (c[2] + s * (c[3] + s * (c[4] + s * c[5]))))
                v = c[1] + s * (2 * c[2] + s * (3 * c[3] + s * (4 * c[4] + s * 5 * c[5])))
                a = 2 * c[2] + s * (6 * c[3] + s * (12 * c[4] + s * 20 * c[5]))
                return p, v / T, a / (T * T)
        e = math.exp(-(t - self.t_end) / self.stop)
        v = self.v_end
        return self.p_end + v * self.stop * (1 - e), v * e, -v / self.stop * e


def task_of(layout) -> str | None:
    """The hexrotor task an observation layout carries: ``"hover"``, ``"goto"``,
    ``"window"``, ``"two-window"``, or None."""
    names = set(layout.names())
    for block, kind in (
        ("target_index", "two-window"),
        ("window_position", "window"),
        ("waypoint_position", "goto"),
        ("target_position", "hover"),
    ):
        if block in names:
            return kind
    return None


class MocapEstimator:
    """Current pose and velocity of the Firefly from late, noisy, lossy motion capture.

    - attitude: the gyro is integrated every step; a motion-capture attitude corrects
      the estimate that was current ``mocap_latency`` ago, and the correction is carried
      to now (a complementary filter with latency compensation);
    - position and velocity: a steady-state Kalman filter (constant acceleration input:
      the commanded thrust along the estimated body z, minus gravity, reported with
      ``command``) runs at the time of the measurements and is predicted over the
      latency with the commands sent since;
    - a frame that repeats the previous one exactly was lost: only the predictions run.

    A layout with a ``velocity`` block (``ESTIMATE_HEAD_BLOCKS``: a state estimator such
    as the fiducial EKF in front) holds a current estimate: its position, attitude and
    velocity are taken as they are. Filtered again as if they were 1 mm motion-capture
    frames, a correction of the estimate by a few centimetres became a velocity of up to
    1 m/s that the estimate did not have.
    """

    def __init__(
        self,
        layout: ObsLayout,
        spec: HexrotorNominalModel,
        acceleration_noise: float = 2.0,
        position_noise: float = 0.001,
        attitude_correction: float = 0.3,
    ) -> None:
        self.model = m = spec
        self._slices = {b.name: b.slice for b in layout}
        self.estimated = "velocity" in self._slices  # a state estimator's output
        self.k_att = attitude_correction
        self.dt = dt = m.control_dt
        self.g = np.array([0.0, 0.0, m.gravity])
        self.lag = max(0, round(m.mocap_latency / dt))
        # Steady-state Kalman gain of the per-axis (position, velocity) filter.
        f = np.array([[1.0, dt], [0.0, 1.0]])
        h = np.array([[1.0, 0.0]])
        q = acceleration_noise**2 * np.array([[dt**4 / 4, dt**3 / 2], [dt**3 / 2, dt**2]])
        r = np.array([[position_noise**2]])
        p = solve_discrete_are(f.T, h.T, q, r)
        self.gain = (p @ h.T / (h @ p @ h.T + r)).ravel()

    def start(self, obs: np.ndarray) -> None:
        """At rest at the first frame."""
        s = self._slices
        self.R = quat_to_matrix(obs[s["quat"]])
        self.x = np.array(obs[s["position"]], dtype=np.float64)  # at the measurement time
        self.v = np.zeros(3)
        self._history: deque[np.ndarray] = deque([self.R.copy()], maxlen=self.lag + 1)
        self._accel: deque[np.ndarray] = deque([np.zeros(3)] * (self.lag + 1), maxlen=self.lag + 1)
        self._last_frame = np.array(obs[s["position"].start : s["quat"].stop])

    def update(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Current position and velocity estimates; updates the attitude estimate ``R``."""
        s, dt = self._slices, self.dt
        if self.estimated:  # a current estimate: nothing to filter or to carry over latency
            self.R = quat_to_matrix(obs[s["quat"]])
            return np.array(obs[s["position"]], dtype=np.float64), np.array(obs[s["velocity"]])
        gyro = obs[s["gyro"]]
        self.R = self.R @ so3_exp(gyro * dt)
        self._history.append(self.R.copy())
        frame = obs[s["position"].start : s["quat"].stop]
        fresh = not np.array_equal(frame, self._last_frame)
        self._last_frame = np.array(frame)
        # The filter state belongs to the measurement time; predict it with the command
        # that was acting then.
        a_then = self._accel[0]
        self.x = self.x + self.v * dt + 0.5 * a_then * dt * dt
        self.v = self.v + a_then * dt
        if fresh:
            then = self._history[0]
            err = so3_log(quat_to_matrix(obs[s["quat"]]) @ then.T)
            self.R = so3_exp(self.k_att * err) @ self.R
            innovation = obs[s["position"]] - self.x
            self.x = self.x + self.gain[0] * innovation
            self.v = self.v + self.gain[1] * innovation
        p, v = self.x.copy(), self.v.copy()
        for a in list(self._accel)[1:]:  # carry the estimate over the latency
            p += v * dt + 0.5 * a * dt * dt
            v += a * dt
        return p, v

    def command(self, thrusts: np.ndarray, disturbance: np.ndarray | None = None) -> None:
        """Reports the rotor thrusts [N] just commanded (the filter's acceleration input),
        and optionally an estimated world-frame disturbance acceleration [m/s^2]."""
        a = self.R[:, 2] * (float(np.sum(thrusts)) / self.model.mass) - self.g
        self._accel.append(a if disturbance is None else a + disturbance)


class HexrotorCascade(Controller):
    """Cascaded PD control of the Firefly from its observations: the hexrotor reference.

    Built from a layout and spec sheet, or ``HexrotorCascade.from_env(env)``; ``reset()``
    between episodes (a new episode is also detected from the ``time`` block),
    ``act(obs)`` returns six rotor speeds.

    Estimation: ``MocapEstimator`` (only the observation and ``nominal_model()``).

    Control: ``a = a_ref + kp e_p + kd e_v + ki int(e_p) + g e_z`` (tilt limited to
    ``max_tilt``), thrust ``T = m a . b_z``, desired attitude from ``a`` and the
    reference heading; moments ``M = J (-k_R e_R - k_w omega) + omega x J omega`` with
    the geometric attitude error ``e_R = vee(R_d' R - R' R_d) / 2``; rotor thrusts from
    the allocation pseudo-inverse, the yaw moment scaled down first when a rotor would
    saturate.

    References: hover holds the target; go-to flies a quintic to the waypoint's position
    and velocity at its time, then stops. Window tasks fly quintics to the window centre
    at ``pass_time``, crossing the wall plane along +x at ``cruise_speed`` on a short
    parabola (``swing_time``) whose acceleration rolls the rotor plane with the window
    (``roll_through=False``: a level pass), then stop behind the wall. The acceleration
    feedforward runs ``feedforward_lead`` s ahead to make up for the attitude loop's lag.
    A changed target (the two-window switch) replans from the current estimate.
    """

    def __init__(
        self,
        obs_layout: ObsLayout,
        spec: HexrotorNominalModel,
        action_scaling: ActionScaling | None = None,
        *,
        position_gains: tuple[float, float, float] = (16.0, 7.0, 8.0),
        attitude_frequency: float = 14.0,
        attitude_damping: float = 0.8,
        yaw_frequency: float = 3.0,
        max_tilt: float = 0.6,
        cruise_speed: float = 1.5,
        roll_through: bool = True,
        swing_time: float = 0.4,
        feedforward_lead: float = 0.06,
        acceleration_noise: float = 2.0,
        position_noise: float = 0.001,
        attitude_correction: float = 0.3,
    ) -> None:
        super().__init__(obs_layout, spec, action_scaling)
        if spec.action_mode != "rotor_speed":
            raise ValueError("HexrotorCascade commands rotor speeds: use action_mode='rotor_speed'")
        self.model = m = spec
        layout = obs_layout
        self.kp, self.kd, self.ki = position_gains
        self.attitude = AttitudeLoop(m, attitude_frequency, attitude_damping, yaw_frequency)
        self.max_tilt, self.cruise_speed = max_tilt, cruise_speed
        self.roll_through, self.swing_time, self.lead = roll_through, swing_time, feedforward_lead
        self.estimator = MocapEstimator(
            layout, m, acceleration_noise, position_noise, attitude_correction
        )
        self.dt = m.control_dt
        self.g = np.array([0.0, 0.0, m.gravity])
        self._slices = {b.name: b.slice for b in layout}
        kind = task_of(layout)
        self.task = "window" if kind == "two-window" else kind
        if self.task is None:
            raise ValueError(f"HexrotorCascade knows no task with the blocks {layout.names()}")
        # Task blocks follow the common head; a change in them means a new plan.
        self._task_slice = slice(layout["time"].start + 1, layout.size)
        self.reset()

    def reset(self) -> None:
        """Forgets the episode: estimator, integrator and plan restart on the next act."""
        self._started = False
        self._t_last = -math.inf

    # -- estimation ---------------------------------------------------------------------
    def _start(self, obs: np.ndarray) -> None:
        s = self._slices
        self.estimator.start(obs)
        self._integral = np.zeros(3)
        self._yaw0 = quat_yaw(obs[s["quat"]])
        self._task = None
        self._started = True

    # -- references ---------------------------------------------------------------------
    def _plan(self, obs: np.ndarray, t: float, p: np.ndarray, v: np.ndarray) -> None:
        s = self._slices
        zero = np.zeros(3)
        yaw0 = quat_yaw(obs[s["quat"]])
        if self.task == "hover":
            self.path = Spline([(t, obs[s["target_position"]].copy(), zero, zero)])
            self.yaw = quat_yaw(obs[s["target_quat"]])
        elif self.task == "goto":
            t1 = max(float(obs[s["waypoint_time"]][0]), t + 0.3)
            end = (t1, obs[s["waypoint_position"]].copy(), obs[s["waypoint_velocity"]].copy(), zero)
            self.path = Spline([(t, p, v, zero), end])
            self.yaw = quat_yaw(obs[s["waypoint_quat"]])
        else:
            self.path = Spline(self._window_knots(obs, t, p, v))
            self.yaw = self._yaw0  # a disc-shaped vehicle: keep the heading it started with
        self.yaw = wrap_angle(self.yaw, yaw0)

    def _window_knots(self, obs: np.ndarray, t: float, p: np.ndarray, v: np.ndarray) -> list[Knot]:
        """Through the window centre at the pass time, along +x, on a parabola whose
        acceleration tilts the rotor plane to the window's roll.

        The acceleration is gravity's part along the window's long side: nothing moves the
        vehicle along the short side, where its 0.2 m height leaves 0.1 m of room; it only
        drifts along the long side, where the window has more.
        """
        s, zero = self._slices, np.zeros(3)
        t_pass = max(float(obs[s["pass_time"]][0]), t + 1.0)
        centre = obs[s["window_position"]].copy()
        qw, qx = obs[s["window_quat"]][:2]
        roll = 2 * math.atan2(qx, qw)
        short = np.array([0.0, -math.sin(roll), math.cos(roll)])
        g = self.model.gravity
        a = g * (short[2] * short - [0.0, 0.0, 1.0]) if self.roll_through else zero
        h = self.swing_time / 2
        ahead = np.array([self.cruise_speed, 0.0, 0.0])
        before = (t_pass - h, centre - ahead * h + a * h * h / 2, ahead - a * h, a)
        after = (t_pass + h, centre + ahead * h + a * h * h / 2, ahead + a * h, a)
        rest = after[1] + after[2] * 0.5
        rest[2] = centre[2]  # the swing leaves downwards: stop at the window's height
        knots = [(t, p, v, zero), before, after, (t_pass + h + 1.0, rest, zero, zero)]
        return [k for k in knots if k[0] >= t]

    # -- control ------------------------------------------------------------------------
    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        s, m, dt = self._slices, self.model, self.dt
        t = float(obs[s["time"]][0])
        if not self._started or t < self._t_last:
            self._start(obs)
        self._t_last = t
        p, v = self.estimator.update(obs)
        task = obs[self._task_slice]
        if self._task is None or not np.array_equal(task, self._task):
            self._task = task.copy()
            self._plan(obs, t, p, v)
        p_ref, v_ref, _ = self.path(t)
        a_ref = self.path(t + self.lead)[2]  # ahead by the attitude loop's lag

        e_p, e_v = p_ref - p, v_ref - v
        self._integral = np.clip(self._integral + e_p * dt, -0.5, 0.5)
        a = a_ref + self.kp * e_p + self.kd * e_v + self.ki * self._integral + self.g
        a[2] = max(a[2], 0.3 * m.gravity)
        horizontal = math.hypot(a[0], a[1])
        limit = a[2] * math.tan(self.max_tilt)
        if horizontal > limit:
            a[:2] *= limit / horizontal
        R = self.estimator.R
        z_d = a / math.sqrt(float(a @ a))
        thrust = m.mass * float(a @ R[:, 2])
        heading = np.array([math.cos(self.yaw), math.sin(self.yaw), 0.0])
        y_d = cross(z_d, heading)
        y_d /= math.sqrt(float(y_d @ y_d))
        R_d = np.column_stack([cross(y_d, z_d), y_d, z_d])
        f = self.attitude.thrusts(thrust, R_d, R, obs[s["gyro"]])
        self.estimator.command(f)
        return self.to_env(np.sqrt(f / m.k_n))


class AttitudeLoop:
    """The Firefly's attitude control: a collective thrust and an attitude to hold, to
    rotor thrusts.

    Moments ``M = J (-k_R e_R - k_w omega) + omega x J omega`` with the geometric attitude
    error ``e_R = vee(R_d' R - R' R_d) / 2`` (its yaw part clipped to 0.5: the yaw
    authority is small); rotor thrusts from the allocation pseudo-inverse, the yaw moment
    scaled down first when a rotor would saturate.
    """

    def __init__(
        self,
        spec: HexrotorNominalModel,
        attitude_frequency: float = 14.0,
        attitude_damping: float = 0.8,
        yaw_frequency: float = 3.0,
    ) -> None:
        wn, z = attitude_frequency, attitude_damping
        self.k_r = np.array([wn * wn, wn * wn, yaw_frequency**2])
        self.k_w = np.array([2 * z * wn, 2 * z * wn, 2 * yaw_frequency])
        self.J = np.array(spec.inertia)
        self.f_max = spec.k_n * spec.speed_limits[1] ** 2
        self.pinv = spec.allocation_pinv

    def thrusts(
        self, thrust: float, R_d: np.ndarray, R: np.ndarray, gyro: np.ndarray
    ) -> np.ndarray:
        """Rotor thrusts [N] for ``thrust`` [N] and attitude ``R_d`` from attitude ``R``
        and body rate ``gyro`` [rad/s]."""
        e = 0.5 * (R_d.T @ R - R.T @ R_d)
        e_r = np.array([e[2, 1], e[0, 2], e[1, 0]])
        e_r[2] = np.clip(e_r[2], -0.5, 0.5)  # yaw authority is small: ask for little
        w, J = gyro, self.J
        moments = J * (-self.k_r * e_r - self.k_w * w) + cross(w, J * w)

        # Thrust, roll and pitch first; the yaw moment takes what the rotors have left.
        f0 = self.pinv[:, :3] @ np.array([thrust, moments[0], moments[1]])
        fz = self.pinv[:, 3] * moments[2]
        room = np.where(fz > 0, self.f_max - f0, -f0)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(np.abs(fz) > 1e-12, room / fz, np.inf)
        scale = float(np.clip(ratio.min(initial=1.0), 0.0, 1.0))
        return np.clip(f0 + scale * fz, 0.0, self.f_max)


class Autopilot:
    """The Firefly's attitude interface: collective thrust, roll, pitch and yaw rate.

    What the vehicle's onboard autopilot offers a high-level controller (AscTec's
    roll-pitch-yaw-rate-thrust command): the command holds roll and pitch (Z-Y-X Euler
    angles about the heading setpoint) and turns the heading setpoint at the commanded
    rate, and ``AttitudeLoop`` turns it into rotor speeds at the control rate. The
    attitude it holds is an estimate: the caller passes ``MocapEstimator``'s
    latency-compensated attitude and the gyro, where a real autopilot would fuse its IMU.

    ``scaling`` maps actions in ``[-1, 1]`` to commands: thrust in [0, 2 m g] N around
    ``m g``, roll and pitch in ``+-max_tilt`` rad, yaw rate in ``+-max_yaw_rate`` rad/s,
    each 0 at the nominal (hover) command.
    """

    COMMANDS = ("thrust", "roll", "pitch", "yaw_rate")

    def __init__(
        self, spec: HexrotorNominalModel, max_tilt: float = 0.6, max_yaw_rate: float = 2.0
    ) -> None:
        weight = spec.mass * spec.gravity
        self.scaling = ActionScaling(
            np.array([0.0, -max_tilt, -max_tilt, -max_yaw_rate]),
            np.array([2 * weight, max_tilt, max_tilt, max_yaw_rate]),
            np.array([weight, 0.0, 0.0, 0.0]),
        )
        self.loop = AttitudeLoop(spec)
        self.dt, self.k_n = spec.control_dt, spec.k_n
        self.yaw = 0.0

    def start(self, yaw: float) -> None:
        """A new episode: the heading setpoint starts at the current heading ``yaw``."""
        self.yaw = float(yaw)

    def rotor_speeds(self, action: np.ndarray, R: np.ndarray, gyro: np.ndarray) -> np.ndarray:
        """Rotor speed commands [rad/s] for ``action`` (normalized) from attitude ``R``."""
        thrust, roll, pitch, rate = self.scaling.to_physical(np.clip(action, -1.0, 1.0))
        self.yaw = wrap_angle(self.yaw + rate * self.dt)
        R_d = euler_to_matrix(roll, pitch, self.yaw)
        return np.sqrt(self.loop.thrusts(max(thrust, 0.0), R_d, R, gyro) / self.k_n)
