"""LQR about upright: the reference balance and go-to controller of the ballbot (Paper I).

The design uses only the spec sheet (``nominal_model()``) and the observation:

1. build the nominal MJCF model without rolling friction (the thesis model neglects it),
   let the ball settle on the floor contact and linearize one physics step at rest with
   ``mujoco.mjd_transitionFD``; hold the input over one control period (ZOH);
2. change coordinates from MuJoCo's (ball position, ball rotation, body-on-ball rotation,
   their rates) to (ball position, body rotation, ball rotation, rates) and drop the ball
   rotation: a sphere's dynamics do not depend on it, and its neutral modes would break
   the Riccati equation. 15 states remain;
3. solve the discrete Riccati equation with costs on the thesis states (eq. 3.6: body
   angles and rates, ball position and velocity) for the 15-state model;
4. restrict the gain to rolling without slip, where the 15 states follow from the 10 the
   robot estimates (the ball's rotation rate is its velocity over r_b), giving a 3x10
   gain on ``[e_x, e_y, roll, pitch, e_yaw, e_vx, e_vy, gyro_x, gyro_y, gyro_z - r_yaw]``
   in the heading frame. By the robot's symmetry about the vertical, the gain designed at
   yaw 0 holds at any yaw once errors are turned into the heading frame.

Goals are tracked through a reference that moves toward the goal with limited speed,
acceleration, jerk and yaw rate, plus the goal's own rate (the joystick command), and
never runs more than ``max_lag`` ahead of the robot. While the reference accelerates,
the controller asks for the lean and the wheel torques that steady acceleration takes
(moment balances of body and ball), so that the robot leans in time.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import mujoco
import numpy as np
import scipy.linalg

from nocgym.controllers.base import Controller
from nocgym.geometry import wrap_angle
from nocgym.sim.actions import ActionScaling
from nocgym.sim.layout import ObsLayout

if TYPE_CHECKING:
    from nocgym.specs import BallbotNominalModel


def linearize_upright(spec: BallbotNominalModel) -> tuple[np.ndarray, np.ndarray]:
    """The 15-state discrete model (A, B) of the ballbot at rest, over one control period.

    State: ball position (3), body rotation (3), ball velocity (3), ball angular velocity
    (3), body-relative-to-ball angular velocity (3), world frame at yaw 0; input: wheel
    torques [N m].
    """
    m = mujoco.MjModel.from_xml_string(spec.mjcf)
    m.geom_friction[:, 2] = 0.0  # no rolling friction in the thesis model
    m.opt.timestep = spec.physics_dt
    d = mujoco.MjData(m)
    mujoco.mj_step(m, d, nstep=300)  # settle on the contact; upright is an equilibrium
    d.qvel[:] = 0.0
    nv, nu = m.nv, m.nu
    a, b = np.zeros((2 * nv, 2 * nv)), np.zeros((2 * nv, nu))
    mujoco.mjd_transitionFD(m, d, 1e-6, True, a, b, None, None)
    n = round(spec.control_dt / spec.physics_dt)
    a_n = np.linalg.matrix_power(a, n)
    b_n = sum(np.linalg.matrix_power(a, k) for k in range(n)) @ b
    # MuJoCo tangent state: ball position, ball rotation, body-on-ball rotation, rates.
    s = np.eye(2 * nv)
    s[3:6, 3:9] = np.hstack([np.eye(3), np.eye(3)])  # body rotation = ball + relative
    s[6:9, 3:9] = np.hstack([np.eye(3), np.zeros((3, 3))])  # ball rotation
    a_s, b_s = s @ a_n @ np.linalg.inv(s), s @ b_n
    keep = [*range(6), *range(9, 2 * nv)]
    return a_s[np.ix_(keep, keep)], b_s[keep]


class BallbotLQR(Controller):
    """Balance and goal tracking by LQR on the ballbot env's estimates.

    ``u = u_ff - K [e_p, tilt - lean_ff, e_yaw, e_v, rates]`` with the errors to the
    reference in the heading frame. Weights are Bryson-style: ``position`` [m], ``tilt``
    [rad], ``yaw`` [rad], ``velocity`` [m/s], ``rate`` [rad/s] are the errors that cost
    as much as the full torque ``torque`` [N m] on a wheel. The reference moves at up to
    ``max_speed`` [m/s], ``max_accel`` [m/s^2], ``max_jerk`` [m/s^3] and
    ``max_yaw_rate`` [rad/s], approaches its desired velocity with time constant
    ``velocity_time`` [s] and stays within ``max_lag`` [m] of the robot.
    """

    def __init__(
        self,
        obs_layout: ObsLayout,
        spec: BallbotNominalModel,
        action_scaling: ActionScaling | None = None,
        position: float = 0.3,
        tilt: float = 0.05,
        yaw: float = 0.3,
        velocity: float = 0.5,
        rate: float = 1.0,
        torque: float = 5.0,
        max_speed: float = 1.0,
        max_accel: float = 1.0,
        max_jerk: float = 3.0,
        velocity_time: float = 0.15,
        max_yaw_rate: float = 1.0,
        max_lag: float = 0.5,
    ) -> None:
        super().__init__(obs_layout, spec, action_scaling)
        if spec.action_mode != "torque":
            raise ValueError("BallbotLQR commands wheel torques: use action_mode='torque'")
        layout = obs_layout
        self.dt = spec.control_dt
        self.limit = spec.torque_limit
        self.max_speed, self.max_accel, self.max_jerk = max_speed, max_accel, max_jerk
        self.velocity_time = velocity_time
        self.max_yaw_rate, self.max_lag = max_yaw_rate, max_lag
        self._blocks = {
            name: layout[name].slice
            for name in ("attitude", "gyro", "ball_position", "ball_velocity", "goal")
        }
        self._goal_rate = layout["goal_velocity"].slice

        a, b = linearize_upright(spec)
        r_b = spec.ball_radius
        # Costed outputs: p_x, p_y, tilt x/y, yaw, v_x, v_y, body rates x/y/z.
        c = np.zeros((10, 15))
        c[0, 0] = c[1, 1] = 1.0
        c[2, 3] = c[3, 4] = c[4, 5] = 1.0
        c[5, 6] = c[6, 7] = 1.0
        c[7:10, 9:12] = np.eye(3)
        c[7:10, 12:15] = np.eye(3)
        scale = np.array([position] * 2 + [tilt] * 2 + [yaw] + [velocity] * 2 + [rate] * 3)
        q = c.T @ np.diag(1.0 / scale**2) @ c
        r = np.eye(3) / torque**2
        p = scipy.linalg.solve_discrete_are(a, b, q, r)
        k15 = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)
        # Full state from the estimated errors, rolling without slip.
        t = np.zeros((15, 10))
        t[0, 0] = t[1, 1] = 1.0
        t[3, 2] = t[4, 3] = t[5, 4] = 1.0
        t[6, 5] = t[7, 6] = 1.0
        t[9, 6], t[10, 5] = -1.0 / r_b, 1.0 / r_b  # ball rotation rate from velocity
        t[12:15, 7:10] = np.eye(3)  # relative rate = body rate - ball rate
        t[12, 6], t[13, 5] = 1.0 / r_b, -1.0 / r_b
        self.gain = k15 @ t
        # Accelerating at a (heading frame) with the body still takes a lean of
        # lean * a and a body torque c_t (a_y, -a_x, 0) about the ball centre: the body's
        # moment balance about its CoM and the ball's about its centre, rolling.
        m_b, l_com = spec.body_mass, spec.body_com_height
        c_t = spec.ball_inertia / r_b + r_b * (spec.ball_mass + m_b)
        self.lean = (m_b * l_com + c_t) / (m_b * l_com * spec.gravity)
        to_wheels = np.linalg.pinv(np.array(spec.torque_map))
        self.accel_torque = to_wheels @ (c_t * np.array([[0.0, 1.0], [-1.0, 0.0], [0.0, 0.0]]))
        self.closed_loop = a - b @ k15
        self.reset()

    def reset(self) -> None:
        """Forgets the reference; the next observation starts it where the robot is."""
        self._ref: list[float] | None = None

    def _reference(self, obs: np.ndarray) -> list[float]:
        """Advances the reference (position, velocity, acceleration, yaw, yaw rate)."""
        blk = self._blocks
        px, py = obs[blk["ball_position"]].tolist()
        gx, gy, gyaw = obs[blk["goal"]].tolist()
        gvx, gvy, gvyaw = obs[self._goal_rate].tolist()
        if self._ref is None:
            self._ref = [px, py, 0.0, 0.0, 0.0, 0.0, float(obs[blk["attitude"]][2]), 0.0]
        rx, ry, rvx, rvy, rax, ray, ryaw, _ = self._ref
        dt, a_max = self.dt, self.max_accel
        # Desired velocity: the goal's own plus a speed-limited approach that can brake.
        dx, dy = gx - rx, gy - ry
        dist = math.hypot(dx, dy)
        speed = min(self.max_speed, math.sqrt(a_max * dist), 2.0 * dist)
        wx = gvx + (speed * dx / dist if dist > 0 else 0.0)
        wy = gvy + (speed * dy / dist if dist > 0 else 0.0)
        # Acceleration toward it, limited, and reached with limited jerk so that the
        # lean it asks for changes smoothly.
        ax, ay = (wx - rvx) / self.velocity_time, (wy - rvy) / self.velocity_time
        acc = math.hypot(ax, ay)
        if acc > a_max:
            ax, ay = ax * a_max / acc, ay * a_max / acc
        jx, jy = (ax - rax) / dt, (ay - ray) / dt
        jerk = math.hypot(jx, jy)
        if jerk > self.max_jerk:
            jx, jy = jx * self.max_jerk / jerk, jy * self.max_jerk / jerk
        rax, ray = rax + jx * dt, ray + jy * dt
        rvx, rvy = rvx + rax * dt, rvy + ray * dt
        rx, ry = rx + rvx * dt, ry + rvy * dt
        lag = math.hypot(rx - px, ry - py)
        if lag > self.max_lag:  # wait for a robot that falls behind
            f = self.max_lag / lag
            rx, ry = px + f * (rx - px), py + f * (ry - py)
        yaw_rate = gvyaw + 2.0 * wrap_angle(gyaw - ryaw)
        yaw_rate = max(-self.max_yaw_rate, min(self.max_yaw_rate, yaw_rate))
        ryaw = wrap_angle(ryaw + yaw_rate * dt)
        self._ref = [rx, ry, rvx, rvy, rax, ray, ryaw, yaw_rate]
        return self._ref

    def act(self, obs: np.ndarray) -> np.ndarray:
        blk = self._blocks
        rx, ry, rvx, rvy, rax, ray, ryaw, yaw_rate = self._reference(obs)
        roll, pitch, yaw = obs[blk["attitude"]].tolist()
        px, py = obs[blk["ball_position"]].tolist()
        vx, vy = obs[blk["ball_velocity"]].tolist()
        wx, wy, wz = obs[blk["gyro"]].tolist()
        # Errors in the heading frame; accelerating asks for a lean and a wheel torque.
        c, s = math.cos(yaw), math.sin(yaw)
        ex, ey, evx, evy = px - rx, py - ry, vx - rvx, vy - rvy
        ahx, ahy = c * rax + s * ray, -s * rax + c * ray
        err = np.array(
            [
                c * ex + s * ey,
                -s * ex + c * ey,
                roll + self.lean * ahy,
                pitch - self.lean * ahx,
                wrap_angle(yaw - ryaw),
                c * evx + s * evy,
                -s * evx + c * evy,
                wx,
                wy,
                wz - yaw_rate,
            ]
        )
        u = self.accel_torque @ (ahx, ahy) - self.gain @ err
        return self.to_env(np.clip(u, -self.limit, self.limit))
