"""Standing reference policy of the quadrupeds: joint PD plus gravity compensation.

The gravity compensation is computed with pinocchio on the nominal model (the URDF the
env names in ``nominal_model()``), from the robot's own measurements: the joint
encoders and the base attitude estimate.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from nocgym.assets.quadrupeds import gravity_compensation
from nocgym.controllers.base import Controller
from nocgym.sim.actions import ActionScaling
from nocgym.sim.layout import ObsLayout
from nocgym.specs import QuadrupedNominalModel


class StandingController(Controller):
    """Holds the nominal standing pose: ``tau = kp (q* - q) - kd dq + tau_g(q)``.

    ``tau_g`` is ``gravity_compensation`` on the four feet at the measured joint angles
    and the estimated base attitude. What it sends depends on the env's action mode:

    - ``pd_ff``: the standing pose as targets and ``tau_g`` as feedforward, so the
      robot's own PD (at the physics rate, the env's gains) does the feedback;
    - ``position``: targets offset by ``tau_g / kp``, so that the robot's PD alone
      delivers the gravity torques at the standing pose;
    - ``torque``: the whole law at the control rate with gains ``scale * (kp, kd)``
      (the env's PD gains by default).

    ``scale`` multiplies the gains of the torque mode, as in Paper VI's experiment.
    """

    def __init__(
        self,
        obs_layout: ObsLayout,
        spec: QuadrupedNominalModel,
        action_scaling: ActionScaling | None = None,
        scale: float = 1.0,
        kp: float | None = None,
        kd: float | None = None,
    ) -> None:
        super().__init__(obs_layout, spec, action_scaling)
        if not np.isfinite(scale) or scale < 0:
            raise ValueError(f"scale must be finite and >= 0, got {scale!r}")
        self.mode = spec.action_mode
        self.model = pin.buildModelFromUrdf(spec.urdf, pin.JointModelFreeFlyer())
        self.data = self.model.createData()
        self.feet = spec.foot_frames
        self.pose = np.array(spec.standing_pose)
        self.kp = scale * (spec.kp if kp is None else kp)
        self.kd = scale * (spec.kd if kd is None else kd)
        self.env_kp = spec.kp
        if self.mode == "position" and self.env_kp <= 0:
            raise ValueError("the position mode needs the env's joint_kp > 0")
        # The env's bounds, else the torque limit (the targets unbounded).
        if action_scaling is not None:
            self.low, self.high = action_scaling.low, action_scaling.high
        else:
            self.high = np.full(len(self.pose) * (2 if self.mode == "pd_ff" else 1), np.inf)
            if self.mode != "position":
                self.high[-len(self.pose) :] = spec.torque_limit
            self.low = -self.high
        layout = obs_layout
        self._q = layout["joint_position"].slice
        self._dq = layout["joint_velocity"].slice
        self._quat = layout["base_quat"].slice
        self._pos = layout["base_position"].slice
        self._config = np.zeros(self.model.nq)

    def gravity_torques(self, obs: np.ndarray) -> np.ndarray:
        """``tau_g`` at the measured joint angles and estimated base pose [N m]."""
        c = self._config
        c[0:3] = obs[self._pos]
        w, x, y, z = obs[self._quat]
        c[3:7] = (x, y, z, w)
        c[7:] = obs[self._q]
        return gravity_compensation(self.model, self.data, c, self.feet)

    def act(self, obs: np.ndarray) -> np.ndarray:
        tau_g = self.gravity_torques(obs)
        if self.mode == "pd_ff":
            action = np.r_[self.pose, tau_g]
        elif self.mode == "position":
            action = self.pose + tau_g / self.env_kp
        else:
            q, dq = obs[self._q], obs[self._dq]
            action = self.kp * (self.pose - q) - self.kd * dq + tau_g
        return self.to_env(np.clip(action, self.low, self.high))
