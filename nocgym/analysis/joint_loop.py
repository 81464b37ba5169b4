"""One-DoF joint loop of Paper VI: a mass on a linear joint, a force actuator and a PD loop.

The actuator is modelled by its closed-loop force dynamics

    P(s) = exp(-delay s) * wn^2 / (s^2 + 2 zeta wn s + wn^2),

the outer position controller is C(s) = kp + kd s acting on the position error, and the
rigid body is 1 / (m s^2). The open loop is L(s) = C(s) P(s) exp(-extra_delay s) / (m s^2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm

__all__ = ["JointLoop", "paper6_presets"]

# Guards against simulations that would run for minutes (tiny delay, long horizon).
_MAX_SIM_STEPS = 20_000_000


def _real(name: str, value: object) -> float:
    """Convert a parameter to a finite float or raise a ValueError naming it."""
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(number):
        raise ValueError(f"{name} must be finite, got {number!r}")
    return number


def _times(t: ArrayLike) -> NDArray[np.float64]:
    """Validate an array of time points."""
    times = np.asarray(t, dtype=float)
    if not np.all(np.isfinite(times)):
        raise ValueError("t must contain only finite time points")
    return times


def _lti_step(
    a: NDArray[np.float64], b: NDArray[np.float64], c: NDArray[np.float64], t: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Unit-step response y = c x of x' = a x + b u from rest, zero for t <= 0.

    The augmented state [x; 1] is carried from one requested time to the next with
    expm([[a, b], [0, 0]] dt), which is exact for a step input. Time increments that agree
    to a few ulps share one matrix exponential, so a uniform grid costs a single expm.
    """
    n = a.shape[0]
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = a
    aug[:n, n] = b
    out = np.zeros(t.shape)
    positive = np.flatnonzero(t > 0)
    if positive.size == 0:
        return out
    order = positive[np.argsort(t[positive], kind="stable")]
    increments = np.diff(t[order], prepend=0.0)
    tol = 8.0 * np.finfo(float).eps * max(1.0, float(t[order[-1]]))
    cache: dict[int, NDArray[np.float64]] = {}
    state = np.zeros(n + 1)
    state[n] = 1.0
    values = np.empty(order.size)
    for i, dt in enumerate(increments):
        key = round(dt / tol)
        if key not in cache:
            cache[key] = expm(dt * aug)
        state = cache[key] @ state
        values[i] = c @ state[:n]
    out[order] = values
    return out


def _simulate_delayed_step(
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    c: NDArray[np.float64],
    delay: float,
    t_end: float,
    max_step: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Unit-step response of the loop y = G(s) exp(-delay s) (r - y), G = (a, b, c) strictly proper.

    The step is chosen as delay / n so the delay is an exact whole number of steps. Each step
    is discretised exactly for an input that is linear within the step (first-order hold);
    the delayed error is known at both ends of a step because it lies at least one step in
    the past. Over any window of n steps the input is therefore already known, so the loop
    is advanced one delay length at a time with convolutions instead of a per-step loop.
    Returns the grid times and the output on them.
    """
    n = max(1, math.ceil(delay / max_step * (1.0 - 1e-12)))
    dt = delay / n
    steps = max(1, math.ceil(t_end / dt * (1.0 - 1e-12)))
    if steps > _MAX_SIM_STEPS:
        raise ValueError(
            f"simulating {t_end} s with a {dt:.3g} s step needs {steps} steps; "
            "shorten t or increase max_step"
        )
    dim = a.shape[0]
    # First-order-hold discretisation: expm([[a dt, b dt, 0], [0, 0, 1], [0, 0, 0]]).
    aug = np.zeros((dim + 2, dim + 2))
    aug[:dim, :dim] = a * dt
    aug[:dim, dim] = b * dt
    aug[dim, dim + 1] = 1.0
    e_aug = expm(aug)
    gamma0, gamma1 = e_aug[:dim, dim], e_aug[:dim, dim + 1]
    g_left, g_right = gamma0 - gamma1, gamma1

    phi = e_aug[:dim, :dim]
    powers = np.empty((n + 1, dim, dim))  # powers[i] = Phi^i
    powers[0] = np.eye(dim)
    for i in range(1, n + 1):
        powers[i] = powers[i - 1] @ phi
    h_left = powers[:n] @ g_left  # state impulse responses of the two hold inputs
    h_right = powers[:n] @ g_right
    c_left, c_right = h_left @ c, h_right @ c
    c_free = c @ powers  # rows: c Phi^i, the free output response

    y = np.zeros(steps + 1)
    x = np.zeros(dim)
    # Nothing reaches the plant before t = delay, so the state is zero up to step n.
    k0 = n
    while k0 < steps:
        m = min(n, steps - k0)
        err = 1.0 - y[k0 - n : k0 - n + m + 1]  # delayed error at both ends of each step
        left, right = err[:-1], err[1:]
        forced = np.convolve(c_left[:m], left)[:m] + np.convolve(c_right[:m], right)[:m]
        y[k0 + 1 : k0 + m + 1] = c_free[1 : m + 1] @ x + forced
        x = powers[m] @ x + h_left[:m][::-1].T @ left + h_right[:m][::-1].T @ right
        k0 += m
    return np.arange(steps + 1) * dt, y


@dataclass(frozen=True)
class JointLoop:
    """Linear single-DoF joint under PD position control through a force actuator.

    Attributes:
        mass: moved mass m in kg.
        kp: proportional gain of the position loop in N/m.
        kd: derivative gain of the position loop in N s/m.
        wn: natural frequency of the second-order actuator model in rad/s; ``None`` means an
            ideal actuator without dynamics (P = 1, the actuator delay is still applied).
        zeta: damping ratio of the actuator model; unused when ``wn`` is ``None``.
        delay: pure time delay of the actuator in s.
        extra_delay: any other pure delay in the loop in s, e.g. half a sample period to
            account for the zero-order hold of a sampled controller. It enters the loop
            but not the actuator step response.
    """

    mass: float = 0.7
    kp: float = 400.0
    kd: float = 20.0
    wn: float | None = None
    zeta: float = 1.0
    delay: float = 0.0
    extra_delay: float = 0.0

    def __post_init__(self) -> None:
        rules = {
            "mass": (lambda v: v > 0, "> 0 kg"),
            "kp": (lambda v: v >= 0, ">= 0"),
            "kd": (lambda v: v >= 0, ">= 0"),
            "wn": (lambda v: v > 0, "> 0 rad/s or None"),
            "zeta": (lambda v: v > 0, "> 0"),
            "delay": (lambda v: v >= 0, ">= 0 s"),
            "extra_delay": (lambda v: v >= 0, ">= 0 s"),
        }
        for name, (valid, bound) in rules.items():
            raw = getattr(self, name)
            if name == "wn" and raw is None:
                continue
            value = _real(name, raw)
            if not valid(value):
                raise ValueError(f"{name} must be {bound}, got {value!r}")
            # Store plain floats so equal loops compare and hash equal.
            object.__setattr__(self, name, value)

    @property
    def total_delay(self) -> float:
        """Sum of all pure delays in the loop in s."""
        return self.delay + self.extra_delay

    @property
    def has_actuator_dynamics(self) -> bool:
        """Whether the second-order actuator model is used."""
        return self.wn is not None

    def with_gain_scale(self, k: float) -> JointLoop:
        """Copy with kp and kd both scaled by k, i.e. the loop gain multiplied by k."""
        k = _real("k", k)
        if k < 0:
            raise ValueError(f"k must be >= 0, got {k!r}")
        return replace(self, kp=self.kp * k, kd=self.kd * k)

    def _actuator_rational(self, s: NDArray[np.complex128]) -> NDArray[np.complex128]:
        """Delay-free actuator transfer function evaluated at s."""
        if self.wn is None:
            return np.ones_like(s)
        wn = self.wn
        return wn**2 / (s**2 + 2.0 * self.zeta * wn * s + wn**2)

    def actuator(self, w: ArrayLike) -> NDArray[np.complex128]:
        """Actuator frequency response P(jw), including the actuator delay."""
        s = 1j * np.asarray(w, dtype=float)
        return self._actuator_rational(s) * np.exp(-s * self.delay)

    def open_loop(self, w: ArrayLike) -> NDArray[np.complex128]:
        """Open-loop frequency response L(jw) = C P exp(-extra_delay s) / (m s^2) at s = jw."""
        s = 1j * np.asarray(w, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            return (
                (self.kp + self.kd * s)
                * self._actuator_rational(s)
                * np.exp(-s * self.total_delay)
                / (self.mass * s**2)
            )

    def sensitivity(self, w: ArrayLike) -> NDArray[np.complex128]:
        """Sensitivity function S(jw) = 1 / (1 + L(jw))."""
        loop = self.open_loop(w)
        with np.errstate(divide="ignore", invalid="ignore"):
            # An infinite loop gain (w = 0) means full rejection.
            return np.where(np.isfinite(loop), 1.0 / (1.0 + loop), 0.0)

    def _actuator_ss(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """State space (a, b, c) of the delay-free second-order actuator model."""
        assert self.wn is not None
        wn = self.wn
        a = np.array([[0.0, 1.0], [-(wn**2), -2.0 * self.zeta * wn]])
        return a, np.array([0.0, wn**2]), np.array([1.0, 0.0])

    def _forward_ss(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """State space of the delay-free forward path from position error to position.

        In a single-input single-output loop the blocks commute, so the PD law is realised
        after the mass as (kp + kd s) / (m s^2). The realisation is then strictly proper and
        a reference step needs no derivative of a discontinuity; the reference-to-position
        transfer function L / (1 + L) is unchanged.
        """
        a_rb = np.array([[0.0, 1.0], [0.0, 0.0]])
        b_rb = np.array([0.0, 1.0 / self.mass])
        c_rb = np.array([self.kp, self.kd])
        if self.wn is None:
            return a_rb, b_rb, c_rb
        a_act, b_act, c_act = self._actuator_ss()
        a = np.zeros((4, 4))
        a[:2, :2] = a_act
        a[2:, 2:] = a_rb
        a[2:, :2] = np.outer(b_rb, c_act)
        return a, np.concatenate([b_act, np.zeros(2)]), np.concatenate([np.zeros(2), c_rb])

    def actuator_step_response(self, t: ArrayLike) -> NDArray[np.float64]:
        """Actuator force for a unit step of the force command at t = 0 (exact, with delay)."""
        shifted = _times(t) - self.delay
        if self.wn is None:
            return (shifted >= 0).astype(float)
        return _lti_step(*self._actuator_ss(), shifted)

    def position_step_response(
        self, t: ArrayLike, *, max_step: float = 1e-5
    ) -> NDArray[np.float64]:
        """Position for a unit step of the desired position at t = 0 (closed loop L / (1 + L)).

        Without delay the response is evaluated exactly. With delay the loop is simulated on
        a grid that is an exact fraction of the total delay, no coarser than ``max_step`` s,
        with exact first-order-hold discretisation; the result is linearly interpolated at t.
        """
        times = _times(t)
        max_step = _real("max_step", max_step)
        if max_step <= 0:
            raise ValueError(f"max_step must be > 0 s, got {max_step!r}")
        a, b, c = self._forward_ss()
        if self.total_delay == 0.0:
            return _lti_step(a - np.outer(b, c), b, c, times)
        t_end = float(times.max(initial=0.0))
        if t_end <= 0.0:
            return np.zeros(times.shape)
        grid, y = _simulate_delayed_step(a, b, c, self.total_delay, t_end, max_step)
        return np.interp(times, grid, y, left=0.0)


def paper6_presets(mass: float = 0.7, kp: float = 400.0, kd: float = 20.0) -> dict[str, JointLoop]:
    """Actuator presets of Paper VI: HyQ-like and StarlETH-like at 1 and 5 ms, and no actuator."""
    common = {"mass": mass, "kp": kp, "kd": kd}
    return {
        "HyQ-like, 1 ms": JointLoop(wn=800.0, zeta=0.45, delay=1e-3, **common),
        "HyQ-like, 5 ms": JointLoop(wn=800.0, zeta=0.45, delay=5e-3, **common),
        "StarlETH-like, 1 ms": JointLoop(wn=110.0, zeta=0.9, delay=1e-3, **common),
        "StarlETH-like, 5 ms": JointLoop(wn=110.0, zeta=0.9, delay=5e-3, **common),
        "no actuator, no delay": JointLoop(**common),
    }
