"""Disturbances of the simulated robot: pushes, wind and parameter randomization.

All of them act on the simulated robot only; ``nominal_model()`` keeps the spec-sheet
values, so a controller sees the mismatch a real robot would give it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from nocgym.sim import checks

DIRECTIONS = ("horizontal", "vertical", "any", "x", "y", "z")


def _range(
    value: float | tuple[float, float] | list[float],
    what: str,
    low: float = -checks.MAX_MAGNITUDE,
    high: float = checks.MAX_MAGNITUDE,
) -> tuple[float, float]:
    """A number or ``[min, max]`` with finite ends in [low, high], as (min, max)."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        v = checks.real(value, what, low, high)
        return v, v
    if not (isinstance(value, list | tuple) and len(value) == 2):
        raise ValueError(f"{what} must be a number or [min, max], got {value!r}")
    lo, hi = (checks.real(v, what, low, high) for v in value)
    if lo > hi:
        raise ValueError(f"{what} must be a number or [min, max] with min <= max, got {value!r}")
    return lo, hi


@dataclass(frozen=True)
class Pushes:
    """Random pushes: a force (and torque) on ``body`` for ``duration`` s, repeated.

    The first push starts after ``start`` s, the gaps between push starts are drawn from
    ``interval`` [s], and no push starts after ``stop`` s (if given); magnitudes from
    ``force`` [N] and ``torque`` [N m]; the direction from ``direction``
    (``horizontal``: random in the world x-y plane, ``any``: random in 3D, or an axis
    ``x``/``y``/``z`` with random sign).
    """

    body: str
    force: float | tuple[float, float] = 0.0
    torque: float | tuple[float, float] = 0.0
    duration: float = 0.1
    interval: float | tuple[float, float] = (1.0, 3.0)
    start: float = 0.5
    stop: float | None = None
    direction: str = "horizontal"

    def __post_init__(self) -> None:
        _range(self.force, "pushes force [N]", 0.0, 1e5)
        _range(self.torque, "pushes torque [N m]", 0.0, 1e5)
        # At most 1 / MIN_PUSH_INTERVAL pushes per second: the schedule stays small.
        _range(self.interval, "pushes interval [s]", checks.MIN_PUSH_INTERVAL, 1e4)
        checks.positive(self.duration, "pushes duration", 10.0, "s")
        checks.nonnegative(self.start, "pushes start", 1e4, "s")
        if self.stop is not None:
            checks.nonnegative(self.stop, "pushes stop", 1e4, "s")
        if self.stop is not None and not self.stop >= self.start:
            raise ValueError(f"pushes stop ({self.stop} s) must not be before start")
        if self.direction not in DIRECTIONS:
            raise ValueError(f"pushes direction {self.direction!r} is unknown; use {DIRECTIONS}")

    def schedule(
        self, rng: np.random.Generator, horizon: float
    ) -> list[tuple[float, float, np.ndarray]]:
        """(start s, end s, world wrench [fx fy fz tx ty tz]) of every push before ``horizon``."""
        out = []
        t = self.start
        flo, fhi = _range(self.force, "force")
        tlo, thi = _range(self.torque, "torque")
        ilo, ihi = _range(self.interval, "interval")
        if self.stop is not None:
            horizon = min(horizon, self.stop)
        while t < horizon:
            wrench = np.zeros(6)
            wrench[:3] = rng.uniform(flo, fhi) * self._direction(rng)
            wrench[3:] = rng.uniform(tlo, thi) * self._direction(rng)
            out.append((t, t + self.duration, wrench))
            t += rng.uniform(ilo, ihi)
        return out

    def _direction(self, rng: np.random.Generator) -> np.ndarray:
        if self.direction in ("x", "y", "z"):
            v = np.zeros(3)
            v["xyz".index(self.direction)] = rng.choice((-1.0, 1.0))
            return v
        if self.direction == "vertical":
            return np.array([0.0, 0.0, rng.choice((-1.0, 1.0))])
        v = rng.standard_normal(3)
        if self.direction == "horizontal":
            v[2] = 0.0
        return v / np.linalg.norm(v)


@dataclass(frozen=True)
class Wind:
    """A force on ``body``: a constant ``mean`` [N] plus gusts.

    Gusts are an Ornstein-Uhlenbeck process per axis with stationary standard deviation
    ``gust_std`` [N] and correlation time ``gust_time`` [s], updated at the control rate.
    """

    body: str
    mean: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gust_std: float = 0.0
    gust_time: float = 1.0

    def __post_init__(self) -> None:
        if len(self.mean) != 3:
            raise ValueError(f"wind mean must be 3 numbers [N], got {self.mean!r}")
        for v in self.mean:
            checks.real(v, "wind mean", -1e4, 1e4, unit="N")
        checks.nonnegative(self.gust_std, "wind gust_std", 1e4, "N")
        checks.positive(self.gust_time, "wind gust_time", 1e3, "s")


class WindState:
    """Runs the gust processes of a profile, writing forces into the kernel's base wrench.

    Plain floats, not small numpy arrays: this runs once per control step.
    """

    def __init__(self, winds: tuple[Wind, ...], body_ids: list[int], dt: float) -> None:
        self._bodies = sorted(set(body_ids))
        self._of = [self._bodies.index(b) for b in body_ids]
        self._mean = [list(w.mean) for w in winds]
        self._std = [w.gust_std for w in winds]
        self._decay = [math.exp(-dt / w.gust_time) for w in winds]
        self._kick = [
            w.gust_std * math.sqrt(1 - d * d) for w, d in zip(winds, self._decay, strict=True)
        ]
        self._gust = [[0.0, 0.0, 0.0] for _ in winds]

    def reset(self, rng: np.random.Generator, base_wrench: np.ndarray) -> None:
        noise = rng.standard_normal(3 * len(self._gust)).tolist()
        self._gust = [[s * n for n in noise[3 * i : 3 * i + 3]] for i, s in enumerate(self._std)]
        self._write(base_wrench)

    def step(self, rng: np.random.Generator, base_wrench: np.ndarray) -> None:
        noise = rng.standard_normal(3 * len(self._gust)).tolist()
        for i, (g, d, k) in enumerate(zip(self._gust, self._decay, self._kick, strict=True)):
            g[0] = d * g[0] + k * noise[3 * i]
            g[1] = d * g[1] + k * noise[3 * i + 1]
            g[2] = d * g[2] + k * noise[3 * i + 2]
        self._write(base_wrench)

    def _write(self, base_wrench: np.ndarray) -> None:
        forces = [[0.0, 0.0, 0.0] for _ in self._bodies]  # winds on one body add up
        for f, m, g in zip((forces[i] for i in self._of), self._mean, self._gust, strict=True):
            f[0] += m[0] + g[0]
            f[1] += m[1] + g[1]
            f[2] += m[2] + g[2]
        for body, f in zip(self._bodies, forces, strict=True):
            base_wrench[body, :3] = f


@dataclass(frozen=True)
class Randomization:
    """Per-episode scale factors on the simulated robot's parameters, drawn uniformly.

    ``mass`` and ``inertia`` scale every body's mass and rotational inertia (or only
    those of ``bodies``), ``friction`` scales every geom's friction coefficients.
    """

    mass: tuple[float, float] = (1.0, 1.0)
    inertia: tuple[float, float] = (1.0, 1.0)
    friction: tuple[float, float] = (1.0, 1.0)
    bodies: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        for name in ("mass", "inertia", "friction"):
            lo, _ = _range(getattr(self, name), f"randomize {name} scale factor", 0.0, 10.0)
            if lo <= 0:
                raise ValueError(f"randomize {name} scale factors must be > 0")

    @property
    def active(self) -> bool:
        return any(
            _range(getattr(self, n), n) != (1.0, 1.0) for n in ("mass", "inertia", "friction")
        )


class ParameterRandomizer:
    """Keeps the nominal parameters of a model and applies a Randomization per episode."""

    def __init__(self, model: mujoco.MjModel, spec: Randomization) -> None:
        self._model = model
        self._spec = spec
        self._mass = model.body_mass.copy()
        self._inertia = model.body_inertia.copy()
        self._friction = model.geom_friction.copy()
        if spec.bodies is None:
            self._bodies = np.arange(1, model.nbody)
        else:
            ids = []
            for name in spec.bodies:
                i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
                if i < 0:
                    raise ValueError(f"randomize bodies: no body named {name!r} in the model")
                ids.append(i)
            self._bodies = np.array(ids, dtype=int)

    def apply(self, rng: np.random.Generator) -> dict[str, float]:
        """Draws scale factors, writes them into the model and returns them."""
        m, s = self._model, self._spec
        m.body_mass[:] = self._mass
        m.body_inertia[:] = self._inertia
        m.geom_friction[:] = self._friction
        if not s.active:
            return {}
        scales = {
            name: float(rng.uniform(*_range(getattr(s, name), name)))
            for name in ("mass", "inertia", "friction")
        }
        m.body_mass[self._bodies] *= scales["mass"]
        m.body_inertia[self._bodies] *= scales["inertia"]
        m.geom_friction[:] *= scales["friction"]
        mujoco.mj_setConst(m, mujoco.MjData(m))
        return scales
