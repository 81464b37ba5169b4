"""The nominal ballbot model's parameters and states, from the env's spec and observation.

The model (``ballbot_codegen``, C++ in ``cpp/ballbot_model.hpp``) has the state
``x = [px, py, roll, pitch, yaw, vx, vy, roll_rate, pitch_rate, yaw_rate]``: ball centre
position and velocity in the world, body Z-Y-X Euler angles (``R = Rz(yaw) Ry(pitch)
Rx(roll)``, the env's ``attitude``) and their time derivatives, and the input ``u`` =
wheel torques [N m]. The robot measures body-frame angular rates (the IMU gyro,
``omega = E(roll, pitch) @ euler_rates``), so states and observations differ in the
rates (``nocgym.geometry.euler_rates`` and ``body_rates`` convert); the helpers here
convert between model states and observations, and MuJoCo's ``qpos``/``qvel`` of the
env's MJCF (ball free joint, body ``ball`` joint).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from nocgym.controllers.models.ballbot_codegen import NQ, PARAMETERS
from nocgym.geometry import (
    body_rates,
    euler_rate_matrix,
    euler_rates,
    euler_to_matrix,
    euler_to_quat,
    quat_multiply,
    quat_to_euler,
    quat_to_matrix,
    wrap_angle,
)

if TYPE_CHECKING:
    from nocgym.sim import ObsLayout
    from nocgym.specs import BallbotNominalModel

NX, NU, NP = 2 * NQ, 3, len(PARAMETERS)


def ballbot_parameters(spec: BallbotNominalModel) -> np.ndarray:
    """The model's parameter vector ``p`` (order of ``ballbot_codegen.PARAMETERS``)."""
    p = np.array(
        [
            spec.ball_radius,
            spec.ball_mass,
            spec.ball_inertia,
            spec.body_mass,
            *spec.body_inertia,
            spec.body_com_height,
            spec.gravity,
            *np.asarray(spec.torque_map, dtype=float).ravel(),  # row-major
        ],
        dtype=float,
    )
    assert p.size == NP
    return p


def body_angular_acceleration(x: np.ndarray, xdot: np.ndarray) -> np.ndarray:
    """Body-frame angular acceleration ``d/dt (E qd) = E qdd + (dE/dt) qd`` [rad/s^2]."""
    roll, pitch = x[2], x[3]
    dr, dp = x[7], x[8]
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    e_dot = np.array(
        [
            [0.0, 0.0, -cp * dp],
            [0.0, -sr * dr, cr * cp * dr - sr * sp * dp],
            [0.0, -cr * dr, -sr * cp * dr - cr * sp * dp],
        ]
    )
    return euler_rate_matrix(roll, pitch) @ xdot[7:10] + e_dot @ x[7:10]


# -- observation <-> state ------------------------------------------------------------
def state_from_observation(
    obs: np.ndarray, layout: ObsLayout, yaw_near: float | None = None
) -> np.ndarray:
    """The model state from a ballbot env observation (``env.unwrapped.obs_layout``).

    Positions from ``ball_position`` and ``attitude``, velocities from ``ball_velocity``
    and ``E^-1 gyro``. The observed yaw lies in [-pi, pi); pass the previous state's yaw
    as ``yaw_near`` to keep the model's yaw continuous across the wrap.
    """
    attitude = np.array(obs[layout["attitude"].slice], dtype=float)
    if yaw_near is not None:
        attitude[2] = wrap_angle(attitude[2], yaw_near)
    return np.concatenate(
        [
            obs[layout["ball_position"].slice],
            attitude,
            obs[layout["ball_velocity"].slice],
            euler_rates(attitude, obs[layout["gyro"].slice]),
        ]
    ).astype(float)


def observation_from_state(
    spec: BallbotNominalModel, x: np.ndarray, xdot: np.ndarray | None = None
) -> dict[str, np.ndarray]:
    """What the robot's sensors and estimator would show in state ``x``, by block.

    ``attitude`` (yaw wrapped to [-pi, pi)), ``gyro`` (body rates), ``ball_position``,
    ``ball_velocity`` and ``wheel_speed`` (``torque_map.T @ (w_body - w_ball)``, body
    frame, rolling ball); with the model's ``xdot`` also ``accel``, the specific force
    at the IMU in the body frame. Noise-free and without estimator lag.
    """
    x = np.asarray(x, dtype=float)
    attitude = x[2:5].copy()
    attitude[2] = wrap_angle(attitude[2])
    rot = euler_to_matrix(*x[2:5])
    omega = body_rates(x[2:5], x[7:10])
    r_b = spec.ball_radius
    ball_omega = np.array([-x[6], x[5], 0.0]) / r_b  # world, rolling without spin
    out = {
        "attitude": attitude,
        "gyro": omega,
        "ball_position": x[0:2].copy(),
        "ball_velocity": x[5:7].copy(),
        "wheel_speed": np.asarray(spec.torque_map).T @ (omega - rot.T @ ball_omega),
    }
    if xdot is not None:
        alpha = body_angular_acceleration(x, np.asarray(xdot, dtype=float))
        r = np.asarray(spec.imu_position, dtype=float)
        # IMU acceleration in the body frame: the ball centre's plus the rigid-body terms.
        a_ball = rot.T @ np.array([xdot[5], xdot[6], 0.0])
        a_imu = a_ball + np.cross(alpha, r) + np.cross(omega, np.cross(omega, r))
        out["accel"] = a_imu + rot.T @ np.array([0.0, 0.0, spec.gravity])
    return out


# -- MuJoCo <-> state -----------------------------------------------------------------
def state_from_mujoco(qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """The model state of the env's MuJoCo state (yaw in [-pi, pi]).

    ``qpos = [ball position, ball quat, body-on-ball quat]``, ``qvel = [ball velocity
    (world), ball angular velocity (ball frame), body-on-ball angular velocity (body
    frame)]``. The ball's spin and any slip are dropped: the model has neither.
    """
    ball_quat, rel_quat = qpos[3:7], qpos[7:11]
    body_quat = quat_multiply(ball_quat, rel_quat)
    ball_quat = ball_quat / np.linalg.norm(ball_quat)
    body_quat = body_quat / np.linalg.norm(body_quat)
    attitude = np.array(quat_to_euler(body_quat))
    w_ball = quat_to_matrix(ball_quat) @ qvel[3:6]
    omega = quat_to_matrix(body_quat).T @ w_ball + qvel[6:9]
    return np.concatenate([qpos[0:2], attitude, qvel[0:2], euler_rates(attitude, omega)])


def mujoco_from_state(
    spec: BallbotNominalModel,
    x: np.ndarray,
    ball_height: float,
    ball_quat: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """``(qpos, qvel)`` of the env's MJCF in model state ``x``, the ball rolling.

    ``ball_height`` is the ball centre's height (a little under ``ball_radius`` on the
    soft floor contact); the ball's own orientation does not enter the model and is
    ``ball_quat`` (identity by default).
    """
    x = np.asarray(x, dtype=float)
    ball_quat = np.array([1.0, 0.0, 0.0, 0.0]) if ball_quat is None else np.asarray(ball_quat)
    ball_quat = ball_quat / np.linalg.norm(ball_quat)
    body_quat = euler_to_quat(*x[2:5])
    inv = ball_quat * np.array([1.0, -1.0, -1.0, -1.0])
    rel_quat = quat_multiply(inv, body_quat)
    w_ball = np.array([-x[6], x[5], 0.0]) / spec.ball_radius
    omega = body_rates(x[2:5], x[7:10])
    qpos = np.concatenate([[x[0], x[1], ball_height], ball_quat, rel_quat])
    qvel = np.concatenate(
        [
            [x[5], x[6], 0.0],
            quat_to_matrix(ball_quat).T @ w_ball,
            omega - euler_to_matrix(*x[2:5]).T @ w_ball,
        ]
    )
    return qpos, qvel
