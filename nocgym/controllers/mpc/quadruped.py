"""HyQ and ANYmal tasks of ``MPCPolicy``: whole-body NMPC through contacts (thesis Paper IV).

The model is ``QuadrupedModel`` (pinocchio dynamics of the env's URDF with the smooth
contact model of eq. 3.34); no contact schedule is given to the solver. The tasks differ
only in their cost:

- ``stand``: hold the standing pose, base level at standing height above the ground;
- ``trot``: the same, plus periodically activated swing-apex costs on the joints of the
  diagonal pairs (timed by the observed gait clock), and the joystick command as a base
  velocity and yaw-rate reference;
- ``squat_jump``: a vertical-velocity waypoint at each commanded take-off;
- ``walk_to``: trot with a velocity command toward the observed goal.

The state comes from the observation (base estimate, encoders). The ground the contact
model sees is estimated from the feet that report contact: the height under each foot,
low-pass filtered (the thesis fits a plane through the stance feet; one height per foot
also keeps a plank under one foot). The action is ``pd_ff``: the optimized torques as
feedforward and the optimized joint trajectory as the PD targets, as on the robots.

What the MPC knows: the URDF's rigid-body model, the smooth contact model of its cost
file, the standing pose and the torque limit of ``nominal_model()``, and the drive's PD
gains. What it does not know: the drive loop and its delay (``actuator``) beyond what
the ``[hardware]`` table does with them, the sensors' noise and delays, pushes, the true
masses and the ground's friction. The ``[hardware]`` table:

- ``drive_pd = false`` sets the PD targets so that the drive's PD adds nothing at the
  measured state (``q* = q + kd/kp dq``): the MPC's own Riccati feedback is then the
  only feedback. Behind a slow drive loop and a few milliseconds of delay (``harsh``:
  w_n 110 rad/s, 5 ms) the stiff embedded PD rings and the robot collapses; without it
  HyQ's trot holds in 8 of 10 ``harsh`` episodes (ANYmal's still falls, later). Off in
  the published costs: under ``nominal`` it costs ANYmal's trot accuracy, and HyQ's
  trot falls in 1 of 10 episodes (seed 0, which the published cost trots).
- ``velocity_filter`` [s] low-passes the base velocity estimate before the solver and
  the feedback see it (0: the estimate as it is), against a noisy estimate.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from nocgym.assets.quadrupeds import gravity_compensation
from nocgym.controllers.models.quadruped import (
    NQ,
    YAW,
    contact_model,
    quadruped_model,
    state_of,
)
from nocgym.controllers.mpc.adapter import Plan
from nocgym.controllers.ocp import Waypoint
from nocgym.geometry import wrap_angle
from nocgym.sim.layout import ObsLayout
from nocgym.specs import QuadrupedNominalModel

# Trot pairs (pinocchio's foot order LF, LH, RF, RH): the env's gait clock has LF and RH
# in stance while cos(phase) > 0, so they swing around phase pi, LH and RF around 0.
PAIRS = ((0, 3), (1, 2))
APEX_PHASE = (math.pi, 0.0)


def standing_torques(spec: Any, model: pin.Model | None = None) -> np.ndarray:
    """Joint torques that hold the standing pose on four feet (the nominal input)."""
    if model is None:
        model = pin.buildModelFromUrdf(spec.urdf, pin.JointModelFreeFlyer())
    q = np.r_[0.0, 0.0, spec.standing_height, 0.0, 0.0, 0.0, 1.0, spec.standing_pose]
    return gravity_compensation(model, model.createData(), q, spec.foot_frames)


class QuadrupedTask:
    """``MPCPolicy`` adapter of the quadruped envs (``pd_ff`` action mode)."""

    angles = (YAW,)

    feedback = True  # the cost file's ``feedback`` may turn it off

    def __init__(self, layout: ObsLayout, spec: QuadrupedNominalModel) -> None:
        if spec.action_mode != "pd_ff":
            raise ValueError(
                "the quadruped MPC sends torques and joint targets: make the env with "
                "action_mode='pd_ff'"
            )
        self.spec = spec
        self.kind = spec.task
        self.cost_name = f"{spec.robot}-{self.kind.replace('_', '-')}"
        self.slices = {b.name: b.slice for b in layout}
        self.dt = spec.control_dt
        self.pose = np.array(spec.standing_pose)
        self._pin = pin.buildModelFromUrdf(spec.urdf, pin.JointModelFreeFlyer())
        self.nominal_input = standing_torques(spec, self._pin)
        limit = np.full(12, spec.torque_limit)
        self.input_limits = (-limit, limit)
        self.model = None

    def configure(self, config: dict[str, Any]) -> None:
        """Builds the model with the cost file's contact parameters."""
        self.model = quadruped_model(self.spec, contact_model(config["contact"]))
        c = config["task"]
        self.feedback = bool(c["feedback"])
        hw = config["hardware"]
        self.drive_pd = bool(hw["drive_pd"])
        self.velocity_time = float(hw["velocity_filter"])
        self.ground_time = float(c["ground_filter"])
        self.torque_share = float(c["torque_share"])
        if self.kind in ("trot", "walk_to"):
            self.apex = self._apex_pose(float(c["swing_height"]))
            # Each swing pair's waypoint: its legs' joints at the apex, weighted.
            self._swing = []
            for pair in PAIRS:
                joints = np.concatenate([np.arange(6 + 3 * leg, 9 + 3 * leg) for leg in pair])
                weight = np.zeros(2 * NQ)
                weight[joints] = c["apex_weight"]
                self._swing.append((joints, self.apex[joints - 6], weight))

    def _apex_pose(self, lift: float) -> np.ndarray:
        """Joint angles that lift each foot by ``lift`` (base frame) from the standing
        pose, by Newton steps on the leg's point Jacobian."""
        m, d = self._pin, self._pin.createData()
        q = np.r_[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, self.pose]
        ids = [m.getFrameId(f) for f in self.spec.foot_frames]
        pin.framesForwardKinematics(m, d, q)
        targets = [d.oMf[i].translation + np.array([0.0, 0.0, lift]) for i in ids]
        for _ in range(20):
            pin.computeJointJacobians(m, d, q)
            pin.framesForwardKinematics(m, d, q)
            dq = np.zeros(m.nv)
            for leg, (i, target) in enumerate(zip(ids, targets, strict=True)):
                cols = slice(6 + 3 * leg, 9 + 3 * leg)
                J = pin.getFrameJacobian(m, d, i, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
                dq[cols] = np.linalg.solve(J[:, cols], target - d.oMf[i].translation)
            q = pin.integrate(m, q, dq)
        return np.asarray(q[7:])

    # -- episode -----------------------------------------------------------------------
    def reset(self) -> None:
        self._steps = 0
        self._yaw: float | None = None
        self._ground: np.ndarray | None = None
        # Reference x, y, yaw at the time of the latest observation: plans for a later
        # time (GNMS prepares the next update's) advance it without moving it.
        self._anchor: np.ndarray | None = None
        self._t_obs = 0.0
        self._command = np.zeros(3)
        self._velocity: np.ndarray | None = None  # the filtered base velocity
        # The measured state the action's PD bound is taken at: standing until measured.
        self._last_state = self.model_state_reference()
        self._last_state[2] = self.spec.standing_height

    def skip(self) -> None:
        """A control step without a (valid) measurement: only the clock advances."""
        self._advance_anchor(self._steps * self.dt)
        self._steps += 1

    def state(self, obs: np.ndarray) -> tuple[np.ndarray, float]:
        s = self.slices
        t = self._steps * self.dt
        self._steps += 1
        self._advance_anchor(t)
        x = state_of(
            obs[s["base_position"]],
            obs[s["base_quat"]],
            obs[s["joint_position"]],
            obs[s["base_linear_velocity"]],
            obs[s["base_angular_velocity"]],
            obs[s["joint_velocity"]],
        )
        if not np.isfinite(x).all():  # rejected by the policy: keep the estimates
            return x, t
        if self._yaw is None:
            self._yaw = float(x[YAW])
        self._yaw = x[YAW] = wrap_angle(float(x[YAW]), self._yaw)
        if self.velocity_time > 0:
            self._filter_velocity(x)
        self._estimate_ground(x, obs[s["contact"]] > 0.5)
        self._last_state = x
        return x, t

    def _filter_velocity(self, x: np.ndarray) -> None:
        """Replaces the base velocity of ``x`` by its first-order low-pass."""
        v = x[NQ : NQ + 3]
        if self._velocity is None:
            self._velocity = v.copy()
        else:
            self._velocity += min(1.0, self.dt / self.velocity_time) * (v - self._velocity)
        x[NQ : NQ + 3] = self._velocity

    def _estimate_ground(self, x: np.ndarray, stance: np.ndarray) -> None:
        height = self.model.foot_positions(x)[:, 2] - self.spec.foot_radius
        if self._ground is None:
            self._ground = np.full(4, float(np.mean(height)))
        else:
            beta = min(1.0, self.dt / self.ground_time)
            self._ground[stance] += beta * (height[stance] - self._ground[stance])
        self.model.set_ground(np.array([0.0, 0.0, 1.0]), self._ground)

    def replan(self, obs: np.ndarray) -> bool:
        return False  # the references move smoothly; the solve rate is the cost file's

    # -- cost --------------------------------------------------------------------------
    def plan(
        self, obs: np.ndarray, t: float, horizon: int, dt: float, config: dict[str, Any]
    ) -> Plan:
        s, c = self.slices, config["task"]
        x = self.model_state_reference()
        if self._anchor is None:
            p = obs[s["base_position"]]
            self._anchor = np.array([p[0], p[1], self._yaw])
        z = float(np.mean(self._ground)) + self.spec.standing_height
        command = np.zeros(3)
        if self.kind == "trot":
            command = obs[s["command"]].astype(float)
        elif self.kind == "walk_to":
            # The reference leads the robot at the commanded velocity (from where it is).
            self._anchor[:2] = obs[s["base_position"]][:2]
            command = self._walk_command(obs[s["goal"]], c)
        self._command = command
        # The reference pose moves with the command (heading frame), from the anchor at
        # the observation's time to the plan's.
        start = self._advance(self._anchor, command, t - self._t_obs)
        poses = self._trajectory(start, command, dt, horizon + 1)
        refs = np.tile(x, (horizon + 1, 1))
        refs[:, 0:2] = poses[:, :2]
        refs[:, 2] = z
        refs[:, YAW] = wrap_angle(poses[:, 2], self._yaw)
        refs[:, NQ : NQ + 2] = command[:2]
        refs[:, NQ + 5] = command[2]
        u = self.nominal_input
        waypoints: list[Waypoint] = []
        if self.kind in ("trot", "walk_to"):
            waypoints = self._swing_waypoints(obs, t, horizon * dt, refs[0], c)
        elif self.kind == "squat_jump":
            velocity, time_to = (float(v) for v in obs[s["jump_command"]])
            if -0.05 < time_to < horizon * dt + 0.05:
                target = refs[0].copy()
                target[NQ + 2] = velocity
                target[2] += c["jump_height"]
                # At standing height: met in the squat, the velocity would not lift off.
                w = np.zeros(refs.shape[1])
                w[NQ + 2] = c["jump_weight"]
                w[2] = c["jump_height_weight"]
                waypoints = [Waypoint(target, w, time_to, c["jump_spread"])]
        return Plan(refs, u, refs[-1], u, waypoints, False)

    def model_state_reference(self) -> np.ndarray:
        """The standing state at the origin: the template every reference starts from."""
        x = np.zeros(2 * NQ)
        x[6:NQ] = self.pose
        return x

    def _advance_anchor(self, t: float) -> None:
        """Moves the reference anchor to the observation time ``t`` with the last command."""
        if self._anchor is not None:
            self._anchor = self._advance(self._anchor, self._command, t - self._t_obs)
        self._t_obs = t

    @staticmethod
    def _advance(pose: np.ndarray, command: np.ndarray, dt: float) -> np.ndarray:
        c, s = math.cos(pose[2]), math.sin(pose[2])
        vx, vy, wz = command
        return pose + dt * np.array([c * vx - s * vy, s * vx + c * vy, wz])

    @staticmethod
    def _trajectory(pose: np.ndarray, command: np.ndarray, dt: float, n: int) -> np.ndarray:
        """``n`` poses ``dt`` apart from ``pose``: ``_advance`` repeated, in one pass."""
        vx, vy, wz = command
        yaw = pose[2] + np.concatenate([[0.0], np.cumsum(np.full(n - 1, dt * wz))])
        c, s = np.cos(yaw[:-1]), np.sin(yaw[:-1])
        steps = dt * np.column_stack([c * vx - s * vy, s * vx + c * vy])
        xy = pose[:2] + np.concatenate([np.zeros((1, 2)), np.cumsum(steps, axis=0)])
        return np.column_stack([xy, yaw])

    def _walk_command(self, goal: np.ndarray, c: dict[str, Any]) -> np.ndarray:
        """A heading-frame velocity and yaw rate toward the goal, within the limits."""
        gx, gy, gyaw = (float(v) for v in goal)
        x, y, yaw = self._anchor
        dx, dy = gx - x, gy - y
        cy, sy = math.cos(yaw), math.sin(yaw)
        v = c["walk_gain"] * np.array([cy * dx + sy * dy, -sy * dx + cy * dy])
        speed = float(np.hypot(*v))
        if speed > c["walk_speed"]:
            v *= c["walk_speed"] / speed
        wz = float(np.clip(c["walk_gain"] * (wrap_angle(gyaw, yaw) - yaw), -0.5, 0.5))
        return np.array([v[0], v[1], wz])

    def _swing_waypoints(
        self, obs: np.ndarray, t: float, span: float, ref: np.ndarray, c: dict[str, Any]
    ) -> list[Waypoint]:
        """Apex costs of the swing pairs whose apex falls in (-0.1 s, span + 0.1 s)."""
        s = self.slices
        omega = 2 * math.pi * (c["gait_frequency"] or self.spec.trot_frequency)
        # The env's clock runs at the robot's trot frequency: another one needs its own.
        if "gait_clock" in s and not c["gait_frequency"]:
            # observed at the observation's time, moved on to the plan's
            sin, cos = obs[s["gait_clock"]]
            phase = math.atan2(sin, cos) + omega * (t - self._t_obs)
        else:
            phase = math.atan2(*self._own_clock(t, c))
        out = []
        period = 2 * math.pi / omega
        for (joints, angles, weight), apex in zip(self._swing, APEX_PHASE, strict=True):
            lag = (apex - phase) % (2 * math.pi) / omega  # s until this pair's next apex
            for tw in (lag - period, lag, lag + period):
                if -0.1 < tw < span + 0.1:
                    target = ref.copy()
                    target[joints] = angles
                    out.append(Waypoint(target, weight, tw, c["apex_spread"]))
        return out

    def _own_clock(self, t: float, c: dict[str, Any]) -> tuple[float, float]:
        phase = 2 * math.pi * (c["gait_frequency"] or self.spec.trot_frequency) * t
        return math.sin(phase), math.cos(phase)

    # -- action ------------------------------------------------------------------------
    def command(self, u: np.ndarray) -> None:
        pass

    def action(self, u: np.ndarray, planned: np.ndarray | None = None) -> np.ndarray:
        x, spec = self._last_state, self.spec
        targets = self.pose
        if not self.drive_pd and spec.kp > 0:  # the drive's PD adds nothing at x
            targets = x[6:NQ] + spec.kd / spec.kp * x[NQ + 6 :]
        elif planned is not None and np.isfinite(planned[6:NQ]).all():
            targets = planned[6:NQ]
        targets = np.clip(targets, spec.position_lower, spec.position_upper)
        # The robot adds its PD to the feedforward: keep the sum, at the measured joint
        # state, inside the torque limit.
        pd = spec.kp * (targets - x[6:NQ]) - spec.kd * x[NQ + 6 :]
        limit = self.torque_share * spec.torque_limit
        u = np.clip(u, -limit - pd, limit - pd).clip(-limit, limit)
        return np.concatenate([targets, u]).astype(np.float32)
