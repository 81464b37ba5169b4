"""One action convention for every env: normalized around the nominal operating point.

By default (``action_units="normalized"``) an env's action space is
``Box(-1, 1, float32)``: ``a = 0`` is the robot's nominal operating point (hover rotor
speed, standing pose, gravity-compensating or zero torque) and ``a = -1`` / ``a = +1``
are the lower / upper actuator limits, linear on each side of the nominal point. A
zero-mean policy thus starts where the physics is at rest, and every element has the
same scale. With ``action_units="physical"`` the action space is the actuator limits
themselves, in their units (N, N m, rad, rad/s), still as float32 bounds.

Controllers compute physical commands and hand them to an env of either kind with
``scaling.to_env(u)``; the env applies ``scaling.to_physical(a)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np

ACTION_UNITS = ("normalized", "physical")


@dataclass(frozen=True, eq=False)
class ActionScaling:
    """The map between an env's actions and physical commands.

    low, high: the actuator limits (physical units, float64).
    nominal: the operating point, with ``low < nominal < high`` element-wise.
    units: ``"normalized"`` or ``"physical"`` (the identity map).
    """

    low: np.ndarray
    high: np.ndarray
    nominal: np.ndarray
    units: str = "normalized"

    def __post_init__(self) -> None:
        if self.units not in ACTION_UNITS:
            raise ValueError(f"unknown action_units {self.units!r}; use one of {ACTION_UNITS}")
        low, high, nominal = (np.array(v, dtype=np.float64) for v in (self.low, self.high,
                                                                        self.nominal))
        if not (low.shape == high.shape == nominal.shape):
            raise ValueError(
                f"action bounds and nominal point differ in shape: {low.shape}, {high.shape}, "
                f"{nominal.shape}"
            )
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
            raise ValueError("action bounds must be finite")
        inside = (low < nominal) & (nominal < high)
        if not np.all(inside):
            i = int(np.flatnonzero(~inside)[0])
            raise ValueError(
                f"nominal action {nominal[i]} at index {i} must lie strictly inside the bounds "
                f"[{low[i]}, {high[i]}]"
            )
        for name, value in (("low", low), ("high", high), ("nominal", nominal)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "_up", high - nominal)
        object.__setattr__(self, "_down", nominal - low)

    @property
    def normalized(self) -> bool:
        return self.units == "normalized"

    def space(self) -> gym.spaces.Box:
        """The env's action space: ``[-1, 1]`` or the physical bounds, float32."""
        if self.normalized:
            return gym.spaces.Box(-1.0, 1.0, shape=self.low.shape, dtype=np.float32)
        return gym.spaces.Box(
            self.low.astype(np.float32), self.high.astype(np.float32), dtype=np.float32
        )

    def to_physical(self, action: np.ndarray) -> np.ndarray:
        """The physical command of an action (float64); out-of-range actions extrapolate."""
        a = np.asarray(action, dtype=np.float64)
        if not self.normalized:
            return a
        u = a * np.where(a >= 0.0, self._up, self._down)
        u += self.nominal
        return u

    def to_env(self, command: np.ndarray) -> np.ndarray:
        """The action that commands ``command`` (physical units) in this env's units."""
        u = np.asarray(command, dtype=np.float64)
        if not self.normalized:
            return u
        d = u - self.nominal
        return d / np.where(d >= 0.0, self._up, self._down)
