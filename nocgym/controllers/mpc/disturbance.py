"""What an MPC can add about the hardware it runs on: actuator states it does not measure,
forward prediction over known delays, and an estimate of the disturbance it cannot model.

- ``RotorLag``: the rotor speeds a first-order lag of known rise and fall constants makes
  of the commands, run at the physics rate (the spec sheet's ``tau_rise``/``tau_fall``);
  open loop, as nothing measures them.
- ``AccelerationObserver``: offset-free estimation from the prediction error. Each control
  step it compares the velocity change the estimator reports with the one the model
  predicts from the inputs that acted, and low-passes the difference into a constant
  acceleration (a force per unit mass: wind, payload, a thrust or friction mismatch).
- ``CommandHistory`` and ``predict_over``: the commands already sent, to carry a
  measured state over a known delay before it is solved from.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np


class RotorLag:
    """Rotor speeds [rad/s] behind their commands: ``w += alpha (w_cmd - w)`` every physics
    step, ``alpha = 1 - exp(-dt / tau)`` with ``tau_rise`` when speeding up, ``tau_fall``
    when slowing down. ``thrust()`` is ``k_n w^2`` now; ``step()`` returns the mean thrust
    over the control step it runs."""

    def __init__(
        self, tau_rise: float, tau_fall: float, physics_dt: float, control_dt: float, k_n: float
    ) -> None:
        for name, tau in (("tau_rise", tau_rise), ("tau_fall", tau_fall)):
            if not tau > 0:
                raise ValueError(f"{name} must be > 0 s, got {tau}")
        if not 0 < physics_dt <= control_dt:
            raise ValueError(
                f"physics_dt must be in (0, control_dt = {control_dt}], got {physics_dt}"
            )
        self.a_rise = -math.expm1(-physics_dt / tau_rise)
        self.a_fall = -math.expm1(-physics_dt / tau_fall)
        self.substeps = max(1, round(control_dt / physics_dt))
        self.k_n = k_n
        self.w = np.zeros(6)

    def reset(self, speeds: np.ndarray) -> None:
        self.w = np.array(speeds, dtype=np.float64)

    def thrust(self) -> np.ndarray:
        return self.k_n * self.w * self.w

    def step(self, command: np.ndarray) -> np.ndarray:
        """Runs one control step of the lag under ``command`` (speeds); mean thrusts [N]."""
        total = np.zeros_like(self.w)
        for _ in range(self.substeps):
            e = command - self.w
            self.w = self.w + np.where(e > 0, self.a_rise, self.a_fall) * e
            total += self.w * self.w
        return self.k_n * total / self.substeps


class AccelerationObserver:
    """Constant-disturbance estimate from the velocity prediction error.

    ``update(v, a_model)`` with the estimated velocity now and the acceleration the model
    gave over the last step (without the disturbance): the residual
    ``(v - v_last) / dt - a_model`` is low-passed with time constant ``time_constant``
    [s] into ``d`` and clipped to ``limit`` per axis. ``d`` is what the prediction model
    adds to the acceleration; with it the MPC is offset-free for a constant force.
    """

    def __init__(self, size: int, dt: float, time_constant: float, limit: float) -> None:
        if not time_constant > 0:
            raise ValueError(f"disturbance_time must be > 0 s, got {time_constant}")
        if not limit >= 0:
            raise ValueError(f"disturbance_limit must be >= 0, got {limit}")
        self.size, self.dt, self.limit = size, dt, limit
        self.gain = -math.expm1(-dt / time_constant)
        self.reset()

    def reset(self) -> None:
        self.d = np.zeros(self.size)
        self._v: np.ndarray | None = None

    def update(self, v: np.ndarray, a_model: np.ndarray | None) -> np.ndarray:
        v = np.asarray(v, dtype=np.float64)
        if self._v is not None and a_model is not None:
            residual = (v - self._v) / self.dt - a_model
            if np.isfinite(residual).all():
                self.d = np.clip(self.d + self.gain * (residual - self.d), -self.limit, self.limit)
        self._v = v.copy()
        return self.d


class CommandHistory:
    """The last commands sent, oldest first, one per control step."""

    def __init__(self, steps: int, initial: np.ndarray) -> None:
        self.steps = max(0, steps)
        self.reset(initial)

    def reset(self, initial: np.ndarray) -> None:
        self.sent: deque[np.ndarray] = deque(
            [np.array(initial, dtype=np.float64)] * self.steps, maxlen=max(1, self.steps)
        )

    def push(self, u: np.ndarray) -> None:
        if self.steps:
            self.sent.append(np.array(u, dtype=np.float64))


def predict_over(model, x: np.ndarray, inputs, dt: float, delay: float) -> np.ndarray:
    """``x`` carried ``delay`` s forward (RK4, at most ``dt`` a step) under ``inputs``, the
    commands acting over consecutive ``dt`` s intervals (the last one repeats)."""
    x = np.asarray(x, dtype=np.float64)
    us = list(inputs)
    t, i = 0.0, 0
    while t < delay - 1e-12 and us:
        h = min(dt, delay - t)
        u = us[min(i, len(us) - 1)]
        k1 = model.flow(x, u)
        k2 = model.flow(x + 0.5 * h * k1, u)
        k3 = model.flow(x + 0.5 * h * k2, u)
        k4 = model.flow(x + h * k3, u)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t, i = t + h, i + 1
    return x
