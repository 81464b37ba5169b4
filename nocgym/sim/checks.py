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
MIN_MAGNITUDE = 1e-9  # smallest non-zero size of one
MIN_PUSH_INTERVAL = 0.01  # s between push starts
SENSOR_RATES = (0.1, 1e5)  # Hz
MAX_BANDWIDTH = 1e5  # rad/s: actuator natural frequencies
MAX_TIME_CONSTANT = 100.0  # s
# Env arguments named so are weights, gains, tolerances, offsets or largest values: >= 0.
NONNEGATIVE_SUFFIXES = (
    "_weight", "_penalty", "_bonus", "_gains", "_kp", "_kd", "_offset", "_tolerance", "_rms",
)  # fmt: skip
NONNEGATIVE_PREFIXES = ("max_",)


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

    Every number (alone, or in a tuple or list) must be finite, within
    ``MAX_MAGNITUDE``, and zero or at least ``MIN_MAGNITUDE`` in size (subnormal sizes,
    times or steps only ever overflow what divides by them); weights, gains, penalties,
    tolerances, offsets and maxima (by their names) must be >= 0. Arguments with their
    own meaning (profiles, layouts) are left to their own checks.
    """
    for name, value in arguments.items():
        if name in ("self", "profile") or name.startswith("_"):
            continue
        nonneg = name.endswith(NONNEGATIVE_SUFFIXES) or name.startswith(NONNEGATIVE_PREFIXES)
        for v in _numbers(value):
            what = f"{owner}: {name}"
            x = real(v, what, 0.0 if nonneg else -MAX_MAGNITUDE, MAX_MAGNITUDE)
            if x != 0 and abs(x) < MIN_MAGNITUDE:
                raise ValueError(f"{what} must be 0 or at least {MIN_MAGNITUDE:g}, got {v!r}")


def _plain(value: Any) -> Any:
    """-0.0 as 0.0 (in tuples and lists too): ``uniform(-x, x)`` refuses a -0.0 range."""
    if isinstance(value, float):
        return value + 0.0
    if isinstance(value, tuple | list):
        return type(value)(_plain(v) for v in value)
    return value


def checked_init(init: Callable[..., None]) -> Callable[..., None]:
    """Wraps an env's ``__init__`` so that ``check_arguments`` runs on its arguments first."""
    signature = inspect.signature(init)
    owner = init.__qualname__.split(".")[0]
    # Keywords an env passes on (to its task) are checked as its own arguments.
    passed_on = [
        p.name for p in signature.parameters.values() if p.kind is inspect.Parameter.VAR_KEYWORD
    ]

    @functools.wraps(init)
    def wrapper(self: Any, *args: Any, **kwargs: Any) -> None:
        try:
            bound = signature.bind(self, *args, **kwargs)
        except TypeError as e:
            raise TypeError(f"{owner}: {e}") from None
        arguments = dict(bound.arguments)
        for name in passed_on:
            arguments.update(arguments.pop(name, {}))
        check_arguments(owner, arguments)
        for k, v in bound.arguments.items():
            bound.arguments[k] = _plain(v) if k != "self" else v
        init(*bound.args, **bound.kwargs)

    wrapper.__checked__ = True  # type: ignore[attr-defined]
    return wrapper
