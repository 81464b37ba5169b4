"""The joint loop exactly as the env closes it: sampled, held and integrated step by step.

``JointLoop`` is the continuous-time loop of Paper VI. The simulated loop differs in
ways that matter near a stability limit: the policy samples at the control rate and
holds its command, the actuator and the body advance in physics steps (exact ZOH for
the second-order actuator, MuJoCo's semi-implicit Euler for the body), delays are whole
physics steps and velocities may be backward differences. ``SampledJointLoop`` models
all of that as one linear system lifted to the control rate, so its margins predict the
simulation to within the bisection's resolution; without actuator dynamics it shows the
finite margin that sampling alone leaves (the thesis: "this results from the discrete
implementation of our controllers and system dynamics").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from nocgym.sim.hardware import second_order_zoh


@dataclass(frozen=True)
class SampledJointLoop:
    """PD at the control rate on a mass driven through an actuator at the physics rate.

    Attributes:
        mass: moved mass [kg]; kp [N/m], kd [N s/m]: PD gains.
        physics_dt: physics step [s]; decimation: physics steps per control step.
        wn, zeta: second-order actuator (``wn=None``: force = command).
        input_delay: physics steps between command and actuator input (setpoint and
            actuator delays add up here).
        position_delay, velocity_delay: measurement delays [physics steps].
        finite_difference: velocity is the backward difference of the sampled position
            over one control period, instead of the true velocity.
    """

    mass: float = 0.7
    kp: float = 400.0
    kd: float = 20.0
    physics_dt: float = 1e-4
    decimation: int = 10
    wn: float | None = None
    zeta: float = 1.0
    input_delay: int = 0
    position_delay: int = 0
    velocity_delay: int = 0
    finite_difference: bool = False

    def __post_init__(self) -> None:
        if not (self.mass > 0 and self.physics_dt > 0 and self.decimation >= 1):
            raise ValueError("mass and physics_dt must be > 0 and decimation >= 1")
        for name in ("input_delay", "position_delay", "velocity_delay"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0 physics steps")
        if self.wn is not None and not (self.wn > 0 and self.zeta > 0):
            raise ValueError("wn and zeta must be > 0")

    @property
    def control_dt(self) -> float:
        return self.physics_dt * self.decimation

    @property
    def nyquist(self) -> float:
        """Highest frequency the control-rate loop resolves [rad/s]."""
        return math.pi / self.control_dt

    def with_gain_scale(self, k: float) -> SampledJointLoop:
        return replace(self, kp=self.kp * k, kd=self.kd * k)

    @cached_property
    def _lifted(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Control-rate system z+ = Phi z + Gamma u with position and velocity read-outs.

        Physics-rate state: x, v, actuator (y, y'), input delay buffer, and histories
        of x and v for the measurement delays.
        """
        h, m = self.physics_dt, self.mass
        d = self.input_delay
        hist = max(self.position_delay, self.velocity_delay)
        n_act = 0 if self.wn is None else 2
        n = 2 + n_act + d + 2 * hist
        ia, ib, ix, iv = 2, 2 + n_act, 2 + n_act + d, 2 + n_act + d + hist
        mat = np.zeros((n, n))
        g = np.zeros(n)
        # Actuator input this step: the oldest buffered command, or the command itself.
        ud = np.zeros(n)
        ud_u = 0.0
        if d:
            ud[ib + d - 1] = 1.0
            g[ib] = 1.0
            for i in range(1, d):
                mat[ib + i, ib + i - 1] = 1.0
        else:
            ud_u = 1.0
        # Force during the step: the actuator output after its update (as the kernel).
        force, force_u = ud.copy(), ud_u
        if n_act:
            a, b = second_order_zoh(self.wn, self.zeta, h)
            mat[ia : ia + 2, ia : ia + 2] = a
            mat[ia : ia + 2, :] += np.outer(b, ud)
            g[ia : ia + 2] += b * ud_u
            force = a[0, 0] * np.eye(n)[ia] + a[0, 1] * np.eye(n)[ia + 1] + b[0] * ud
            force_u = b[0] * ud_u
        # Semi-implicit Euler: v+ = v + h f / m, x+ = x + h v+.
        mat[1, 1] = 1.0
        mat[1, :] += h / m * force
        g[1] += h / m * force_u
        mat[0, 0] = 1.0
        mat[0, :] += h * mat[1, :]
        g[0] += h * g[1]
        for base, src in ((ix, 0), (iv, 1)):
            if hist:
                mat[base, src] = 1.0
                for i in range(1, hist):
                    mat[base + i, base + i - 1] = 1.0
        phi = np.linalg.matrix_power(mat, self.decimation)
        gamma = np.zeros(n)
        power = np.eye(n)
        for _ in range(self.decimation):
            gamma += power @ g
            power = mat @ power
        cx = np.zeros(n)
        cx[0 if self.position_delay == 0 else ix + self.position_delay - 1] = 1.0
        cv = np.zeros(n)
        if self.finite_difference:
            cv[0 if self.velocity_delay == 0 else ix + self.velocity_delay - 1] = 1.0
        else:
            cv[1 if self.velocity_delay == 0 else iv + self.velocity_delay - 1] = 1.0
        return phi, gamma, cx, cv

    def open_loop(self, w: np.ndarray) -> np.ndarray:
        """L(e^{jwT}) with the loop broken at the command; meaningful up to ``nyquist``."""
        phi, gamma, cx, cv = self._lifted
        w = np.atleast_1d(np.asarray(w, dtype=float))
        z = np.exp(1j * w * self.control_dt)
        out = np.empty(w.shape, dtype=complex)
        eye = np.eye(len(gamma))
        for start in range(0, len(w), 256):  # batched solves, bounded memory
            zs = z[start : start + 256]
            r = np.linalg.solve(
                zs[:, None, None] * eye - phi,
                np.broadcast_to(gamma, (len(zs), len(gamma)))[..., None],
            )[..., 0]
            pos, vel = r @ cx, r @ cv
            if self.finite_difference:
                vel = vel * (1 - 1 / zs) / self.control_dt
            out[start : start + 256] = self.kp * pos + self.kd * vel
        return out
