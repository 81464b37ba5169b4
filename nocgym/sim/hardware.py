"""Hardware models: actuators, delays and sensors, as a control engineer specifies them.

Each model is a frozen dataclass in physical units (seconds, rad/s, noise densities as
in data sheets). ``to_kernel`` turns it into the per-physics-step form that the compiled
loop in ``_hardware.cpp`` runs: exact zero-order-hold discretizations, per-sample noise
standard deviations and delays in whole physics steps.

Discretization of sensor noise (continuous-time densities, as IMU data sheets and
Kalibr give them) for a sample period ``dt``:

- white noise of density ``sigma`` [unit/sqrt(Hz)] -> per-sample std ``sigma / sqrt(dt)``;
- bias random walk of density ``sigma_b`` [unit/s/sqrt(Hz)] -> per-sample increment std
  ``sigma_b * sqrt(dt)``, so the bias variance grows as ``sigma_b**2 * t``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from scipy.linalg import expm

from nocgym.sim import _hardware, checks

ACTUATOR_TYPES = ("ideal", "second_order", "first_order", "series_elastic")
_TYPE_CODE = {name: code for code, name in enumerate(ACTUATOR_TYPES)}


def steps(seconds: float, dt: float, what: str) -> int:
    """Converts a duration to whole physics steps, refusing ones that do not fit."""
    if not math.isfinite(seconds) or seconds < 0:
        raise ValueError(f"{what} must be a finite duration >= 0 s, got {seconds!r}")
    n = round(seconds / dt)
    if abs(n * dt - seconds) > 1e-9 + 1e-6 * seconds:
        raise ValueError(
            f"{what} = {seconds} s is not a whole number of physics steps of {dt} s; "
            f"use a multiple of {dt} s"
        )
    return n


@dataclass(frozen=True)
class Delay:
    """A pure delay, fixed (``max is None``) or drawn uniformly per episode in [min, max].

    Drawn delays are whole physics steps, so [0, 0.002] at 1 kHz gives 0, 1 or 2 steps.
    """

    min: float = 0.0
    max: float | None = None

    def __post_init__(self) -> None:
        for name in ("min", "max"):
            v = getattr(self, name)
            if v is not None:
                checks.delay(v, f"delay {name}")
        if self.max is not None and self.max < self.min:
            raise ValueError(f"delay max ({self.max} s) is below delay min ({self.min} s)")

    @classmethod
    def parse(cls, value: Any, what: str) -> Delay:
        """Reads ``0.001`` (fixed) or ``[0.0, 0.005]`` (random per episode)."""
        if isinstance(value, Delay):
            return value
        if isinstance(value, int | float) and not isinstance(value, bool):
            return cls(float(value))
        if isinstance(value, list | tuple) and len(value) == 2:
            return cls(float(value[0]), float(value[1]))
        raise ValueError(f"{what} must be seconds or [min, max] seconds, got {value!r}")

    def step_range(self, dt: float, what: str) -> tuple[int, int]:
        lo = steps(self.min, dt, what)
        hi = lo if self.max is None else steps(self.max, dt, what)
        return lo, hi

    def draw(self, rng: np.random.Generator, dt: float, what: str) -> int:
        lo, hi = self.step_range(dt, what)
        return lo if hi == lo else int(rng.integers(lo, hi + 1))


def second_order_zoh(wn: float, zeta: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH discretization of y'' = wn^2 (u - y) - 2 zeta wn y' with state (y, y')."""
    a = np.array([[0.0, 1.0], [-(wn**2), -2.0 * zeta * wn]])
    b = np.array([0.0, wn**2])
    aug = np.zeros((3, 3))
    aug[:2, :2] = a
    aug[:2, 2] = b
    e = expm(aug * dt)
    return e[:2, :2], e[:2, 2]


@dataclass(frozen=True)
class ActuatorModel:
    """What stands between a desired joint force and the force on the joint.

    type:
        ``ideal`` (force = command), ``second_order`` (closed-loop force control
        ``wn^2 / (s^2 + 2 zeta wn s + wn^2)``, Paper VI), ``first_order`` (lag with
        separate time constants for a rising and a falling output, e.g. rotor speed) or
        ``series_elastic`` (a spring of ``stiffness`` [N m/rad] between motor and joint;
        the motor position loop, second order with ``wn``/``zeta``, tracks the deflection
        that gives the desired torque).
    delay: pure delay in front of the dynamics (the ``exp(-t_d s)`` of Paper VI).
    lower/upper: output saturation [N or N m]; ``effort_limit`` sets both to -/+ it.
    saturation_effort/velocity_limit: DC-motor torque-speed line; the admissible torque
        shrinks to zero at ``velocity_limit`` in the driving direction.
    """

    type: str = "ideal"
    wn: float | None = None
    zeta: float = 1.0
    tau_rise: float | None = None
    tau_fall: float | None = None
    stiffness: float | None = None
    damping: float = 0.0
    delay: Delay = field(default_factory=Delay)
    effort_limit: float = math.inf
    lower: float | None = None
    upper: float | None = None
    saturation_effort: float | None = None
    velocity_limit: float = math.inf

    def __post_init__(self) -> None:
        if self.type not in ACTUATOR_TYPES:
            raise ValueError(f"actuator type {self.type!r} is unknown; use one of {ACTUATOR_TYPES}")
        if self.type in ("second_order", "series_elastic"):
            if self.wn is None:
                raise ValueError(f"{self.type} actuator needs wn > 0 rad/s")
            checks.positive(self.wn, "actuator wn", checks.MAX_BANDWIDTH, "rad/s")
        checks.positive(self.zeta, "actuator zeta", 100.0)
        if self.type == "first_order":
            for name in ("tau_rise", "tau_fall"):
                v = getattr(self, name)
                if v is None:
                    raise ValueError(f"first_order actuator needs {name} > 0 s")
                checks.positive(v, f"actuator {name}", checks.MAX_TIME_CONSTANT, "s")
        if self.type == "series_elastic":
            if self.stiffness is None:
                raise ValueError("series_elastic actuator needs stiffness > 0")
            checks.positive(self.stiffness, "actuator stiffness", 1e9, "N m/rad")
        checks.nonnegative(self.damping, "actuator damping", 1e9)
        checks.positive(self.effort_limit, "actuator effort_limit", allow_inf=True)
        checks.positive(self.velocity_limit, "actuator velocity_limit", allow_inf=True)
        for name in ("lower", "upper"):
            if getattr(self, name) is not None:
                checks.real(getattr(self, name), f"actuator {name}")
        if self.saturation_effort is not None:
            checks.positive(self.saturation_effort, "actuator saturation_effort")
        lo, hi = self.bounds
        if not lo < hi:
            raise ValueError(f"actuator lower ({lo}) must be below upper ({hi})")

    @property
    def bounds(self) -> tuple[float, float]:
        lo = -self.effort_limit if self.lower is None else self.lower
        hi = self.effort_limit if self.upper is None else self.upper
        return lo, hi

    def to_kernel(self, dt: float) -> _hardware.ActuatorParams:
        """Per-step parameters for the compiled loop (joint indices filled in by the env)."""
        p = _hardware.ActuatorParams()
        p.type = _TYPE_CODE[self.type]
        if self.type in ("second_order", "series_elastic"):
            a, b = second_order_zoh(self.wn, self.zeta, dt)
            p.a00, p.a01, p.a10, p.a11 = a.ravel()
            p.b0, p.b1 = b
        if self.type == "first_order":
            p.alpha_rise = -math.expm1(-dt / self.tau_rise)
            p.alpha_fall = -math.expm1(-dt / self.tau_fall)
        if self.type == "series_elastic":
            p.stiffness, p.damping = self.stiffness, self.damping
        p.lower, p.upper = self.bounds
        if math.isfinite(self.velocity_limit):
            p.velocity_limit = self.velocity_limit
            p.saturation_effort = (
                self.effort_limit if self.saturation_effort is None else self.saturation_effort
            )
        p.max_delay = self.delay.step_range(dt, "actuator delay")[1]
        return p


@dataclass(frozen=True)
class SensorModel:
    """How one measured signal differs from the truth.

    noise_density: white noise [unit/sqrt(Hz)] (data-sheet form), or
    noise_std: white noise per sample [unit] (encoder or motion-capture form).
    bias_density: bias random walk [unit/s/sqrt(Hz)]; bias_init_std: bias at reset.
    quantum: resolution [unit] (mid-tread rounding); or counts_per_unit for an encoder,
        or adc_bits with adc_range (full span) for an A/D converter.
    dropout: probability that a sample is lost (the last value is held); the components
        of one MuJoCo sensor (a motion-capture frame) are lost together.
    rate: sample rate [Hz], ``None`` for every physics step.
    delay: measurement delay (transport to the policy).
    finite_difference: name of the channel whose finite difference this one reports,
        in place of its own source (velocities from encoders).
    frame_with: name of an earlier sensor that this one arrives with in one frame (a
        motion-capture pose: position and attitude); it takes that sensor's delay draw
        and lost frames, and must have its rate.
    """

    noise_density: float = 0.0
    noise_std: float = 0.0
    bias_density: float = 0.0
    bias_init_std: float = 0.0
    quantum: float = 0.0
    counts_per_unit: float | None = None
    adc_bits: int | None = None
    adc_range: float | None = None
    dropout: float = 0.0
    rate: float | None = None
    delay: Delay = field(default_factory=Delay)
    finite_difference: str | None = None
    frame_with: str | None = None

    def __post_init__(self) -> None:
        for name in ("noise_density", "noise_std", "bias_density", "bias_init_std"):
            checks.nonnegative(getattr(self, name), f"sensor {name}", checks.MAX_MAGNITUDE)
        # A resolution is 0 (none) or at least 1e-9 units: finer ones overflow the counts.
        if self.quantum != 0:
            checks.real(self.quantum, "sensor quantum", 1e-9, checks.MAX_MAGNITUDE)
        if self.noise_density and self.noise_std:
            raise ValueError("give a sensor noise_density or a noise_std, not both")
        if not (checks.nonnegative(self.dropout, "sensor dropout") < 1):
            raise ValueError(f"sensor dropout must be in [0, 1), got {self.dropout!r}")
        if self.rate is not None:
            checks.real(self.rate, "sensor rate", *checks.SENSOR_RATES, unit="Hz")
        if self.counts_per_unit is not None:
            # A count is at most 1e6 units wide (finer than 1e-9: see quantum).
            checks.real(self.counts_per_unit, "sensor counts_per_unit", 1e-6, 1e9)
        if (self.adc_bits is None) != (self.adc_range is None):
            raise ValueError("sensor adc_bits and adc_range go together")
        if self.adc_bits is not None:
            bits = self.adc_bits
            if isinstance(bits, bool) or not isinstance(bits, int) or not 1 <= bits <= 32:
                raise ValueError(f"sensor adc_bits must be a whole number in [1, 32], got {bits!r}")
            # At least 1e-6 units of span: a narrower one overflows the counts.
            checks.real(self.adc_range, "sensor adc_range", 1e-6, checks.MAX_MAGNITUDE)
        if (
            sum(
                x is not None and x != 0
                for x in (self.quantum or None, self.counts_per_unit, self.adc_bits)
            )
            > 1
        ):
            raise ValueError("give one of sensor quantum, counts_per_unit or adc_bits")

    @property
    def resolution(self) -> float:
        """Quantization step [unit], 0 for none."""
        if self.counts_per_unit is not None:
            return 1.0 / self.counts_per_unit
        if self.adc_bits is not None:
            return self.adc_range / 2**self.adc_bits
        return self.quantum

    def period(self, dt: float) -> int:
        if self.rate is None:
            return 1
        n = round(1.0 / (self.rate * dt))
        if n < 1 or abs(n * dt * self.rate - 1.0) > 1e-6:
            raise ValueError(
                f"sensor rate {self.rate} Hz does not divide the physics rate {1 / dt:g} Hz"
            )
        return n

    def to_kernel(
        self, dt: float, source: int, fd_of: int, dropout_with: int = -1
    ) -> _hardware.SensorParams:
        """Per-sample parameters; ``dropout_with`` names the channel whose lost samples
        this one shares (the components of one sensor lose a frame together)."""
        p = _hardware.SensorParams()
        p.dropout_with = dropout_with
        period = self.period(dt)
        ts = period * dt
        p.source, p.fd_of, p.period, p.dt = source, fd_of, period, dt
        p.noise_std = self.noise_std or self.noise_density / math.sqrt(ts)
        p.bias_rw_std = self.bias_density * math.sqrt(ts)
        p.quantum = self.resolution
        p.dropout = self.dropout
        p.max_delay = self.delay.step_range(dt, "sensor delay")[1]
        return p


def dataclass_from_dict(cls: type, data: dict[str, Any], where: str) -> Any:
    """Builds ``cls`` from a config table, naming any key it does not know."""
    if not isinstance(data, dict):
        raise ValueError(f"{where} must be a table of settings, got {data!r}")
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown}; known keys are {sorted(known)}")
    kwargs = dict(data)
    if "delay" in kwargs:
        kwargs["delay"] = Delay.parse(kwargs["delay"], f"{where}.delay")
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{where}: {e}") from None
