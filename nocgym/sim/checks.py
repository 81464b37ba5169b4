"""The one place where parameters are checked: finite, in range, physically meaningful.

Hardware models, disturbances and env constructors call these helpers at construction,
so a bad value fails there with a ``ValueError`` that names the parameter and its bound,
instead of hanging, overflowing or poisoning rewards later.

The bounds are generous physical limits, not tuning advice. They also keep memory and
time bounded: a delay line holds at most ``MAX_DELAY`` seconds, a push schedule at most
``1 / MIN_PUSH_INTERVAL`` pushes per second.
"""

from __future__ import annotations

import functools
import inspect
import math
from collections.abc import Callable
from typing import Any

MAX_DELAY = 1.0  # s: any delay line (setpoint, actuator, sensor)
MAX_MAGNITUDE = 1e6  # largest number any env argument may be, in its own unit
MIN_PUSH_INTERVAL = 0.01  # s between push starts
SENSOR_RATES = (0.1, 1e5)  # Hz
MAX_BANDWIDTH = 1e5  # rad/s: actuator natural frequencies
MAX_TIME_CONSTANT = 100.0  # s
# Env arguments with these name endings are weights, gains, tolerances or offsets: >= 0.
NONNEGATIVE_SUFFIXES = (
    "_weight", "_penalty", "_bonus", "_gains", "_kp", "_kd", "_offset", "_tolerance", "_rms",
)  # fmt: skip


def real(
    value: Any,
    name: str,
    low: float = -math.inf,
    high: float = math.inf,
    *,
    low_open: bool = False,
    allow_inf: bool = False,
    unit: str = "",
) -> float:
    """``value`` as a float if it is a number within the bounds, else a ``ValueError``.

    ``low_open``: ``low`` itself is refused. ``allow_inf``: ``+inf`` means "no limit".
    """
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"{name} must be a number, got {value!r}")
    v = float(value)
    if math.isnan(v) or (math.isinf(v) and not (allow_inf and v > 0)):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    above = v > low if low_open else v >= low
    if not (above and v <= high):
        left = "(" if low_open else "["
        u = f" {unit}" if unit else ""
        raise ValueError(f"{name} must be in {left}{low:g}, {high:g}]{u}, got {value!r}")
    return v


def positive(value: Any, name: str, high: float = math.inf, unit: str = "", **kw: Any) -> float:
    """A number in (0, high]."""
    return real(value, name, 0.0, high, low_open=True, unit=unit, **kw)


def nonnegative(value: Any, name: str, high: float = math.inf, unit: str = "") -> float:
    """A finite number in [0, high]."""
    return real(value, name, 0.0, high, unit=unit)


def delay(value: Any, name: str) -> float:
    """A delay in [0, MAX_DELAY] s."""
    return nonnegative(value, name, MAX_DELAY, "s")


def _numbers(value: Any) -> list[Any]:
    """The numbers in an argument: itself, or the items of a tuple or list of numbers."""
    if isinstance(value, bool):
        return []
    if isinstance(value, int | float):
        return [value]
    if isinstance(value, list | tuple):
        return [v for item in value for v in _numbers(item)]
    return []


def check_arguments(owner: str, arguments: dict[str, Any]) -> None:
    """The common rules for an env's constructor arguments.

    Every number (alone, or in a tuple or list) must be finite and within
    ``MAX_MAGNITUDE``; weights, gains, penalties, tolerances and offsets (by their name
    endings) must be >= 0. Arguments with their own meaning (profiles, layouts) are left
    to their own checks.
    """
    for name, value in arguments.items():
        if name in ("self", "profile") or name.startswith("_"):
            continue
        nonneg = name.endswith(NONNEGATIVE_SUFFIXES)
        for v in _numbers(value):
            real(
                v,
                f"{owner}: {name}",
                0.0 if nonneg else -MAX_MAGNITUDE,
                MAX_MAGNITUDE,
            )


def checked_init(init: Callable[..., None]) -> Callable[..., None]:
    """Wraps an env's ``__init__`` so that ``check_arguments`` runs on its arguments first."""
    signature = inspect.signature(init)
    owner = init.__qualname__.split(".")[0]

    @functools.wraps(init)
    def wrapper(self: Any, *args: Any, **kwargs: Any) -> None:
        try:
            bound = signature.bind(self, *args, **kwargs)
        except TypeError as e:
            raise TypeError(f"{owner}: {e}") from None
        check_arguments(owner, {k: v for k, v in bound.arguments.items() if k != "kwargs"})
        init(self, *args, **kwargs)

    wrapper.__checked__ = True  # type: ignore[attr-defined]
    return wrapper
