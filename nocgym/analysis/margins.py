"""Stability margins and sensitivity peak of a feedback loop from its open-loop frequency response.

The functions take any callable ``L(w)`` that returns the complex open-loop response L(jw)
for an array of angular frequencies w in rad/s, so they apply to rational loops, loops with
pure delays and measured responses alike. Crossings are located on a dense logarithmic grid
and refined with Brent's method. The margins describe robustness of a closed loop that is
stable; they do not prove stability.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq, minimize_scalar

from nocgym.analysis.joint_loop import JointLoop

__all__ = [
    "FrequencyResponse",
    "Margins",
    "format_margin_table",
    "gain_margin",
    "margins",
    "phase_margin",
    "sensitivity_peak",
]

FrequencyResponse = Callable[[NDArray[np.float64]], NDArray[np.complex128]]

DEFAULT_W_MIN = 1e-2
DEFAULT_W_MAX = 1e5
# About 1e-3 in log-frequency per point: the phase of a 10 ms delay still moves by less
# than a radian per grid step at 1e5 rad/s.
DEFAULT_POINTS_PER_DECADE = 3000
# A refined crossing whose phase is further than this from -180 deg is a jump (a pole or
# zero on the imaginary axis), not a crossing.
_PHASE_TOL = 1e-6


def _grid(w_min: float, w_max: float, points_per_decade: int) -> NDArray[np.float64]:
    """Logarithmic frequency grid after validating its bounds."""
    if not (math.isfinite(w_min) and w_min > 0):
        raise ValueError(f"w_min must be a finite frequency > 0 rad/s, got {w_min!r}")
    if not (math.isfinite(w_max) and w_max > w_min):
        raise ValueError(f"w_max must be finite and > w_min, got {w_max!r}")
    if points_per_decade < 10:
        raise ValueError(f"points_per_decade must be >= 10, got {points_per_decade!r}")
    n = math.ceil(math.log10(w_max / w_min) * points_per_decade) + 1
    return np.logspace(math.log10(w_min), math.log10(w_max), n)


def _evaluate(loop: FrequencyResponse, w: NDArray[np.float64]) -> NDArray[np.complex128]:
    """Evaluate the loop on an array of frequencies, checking the shape of the result."""
    with np.errstate(all="ignore"):
        values = np.asarray(loop(w), dtype=complex)
    if values.shape != w.shape:
        raise ValueError(f"L returned shape {values.shape} for frequencies of shape {w.shape}")
    return values


def _at(loop: FrequencyResponse, w: float) -> complex:
    """Evaluate the loop at one frequency."""
    return complex(_evaluate(loop, np.array([w]))[0])


def _root(f: Callable[[float], float], a: float, b: float) -> float | None:
    """Root of f in [a, b] by Brent's method, or None when the bracket has no sign change."""
    fa, fb = f(a), f(b)
    if fa == 0.0:
        return a
    if fb == 0.0:
        return b
    if not (math.isfinite(fa) and math.isfinite(fb)) or fa * fb > 0:
        return None
    return float(brentq(f, a, b, xtol=1e-12 * a, rtol=4 * np.finfo(float).eps))


def _usable(values: NDArray[np.complex128]) -> NDArray[np.bool_]:
    """Points where the loop has a finite, non-zero value and hence a defined phase."""
    return np.isfinite(values) & (values != 0)


def gain_margin(
    L: FrequencyResponse,
    w_min: float = DEFAULT_W_MIN,
    w_max: float = DEFAULT_W_MAX,
    *,
    points_per_decade: int = DEFAULT_POINTS_PER_DECADE,
) -> tuple[float, float]:
    """Gain margin GM = 1 / |L(j w_pc)| and phase-crossover frequency w_pc in rad/s.

    w_pc is the lowest frequency in [w_min, w_max] at which the phase of L, decreasing with
    frequency, passes -180 deg (mod 360) with |L| finite: there, raising the loop gain by GM
    puts the Nyquist curve through -1. A phase that only approaches -180 deg from above, as
    for a PD-controlled double integrator at w -> 0, is not a crossing, nor is a phase rising
    through -180 deg. Returns (math.inf, math.nan) when there is no crossing.
    """
    w = _grid(w_min, w_max, points_per_decade)
    values = _evaluate(L, w)
    # Phase of L plus 180 deg, wrapped to (-pi, pi]; a crossing is a sign change + to -.
    shifted = np.angle(-values)
    usable = _usable(values)
    downward = (
        usable[:-1]
        & usable[1:]
        & (shifted[:-1] > 0)
        & (shifted[1:] <= 0)
        # Excludes the wrap at +-pi, where L is real and positive.
        & (shifted[:-1] - shifted[1:] < math.pi)
    )

    def phase(x: float) -> float:
        return float(np.angle(-_at(L, x)))

    for i in np.flatnonzero(downward):
        w_pc = _root(phase, float(w[i]), float(w[i + 1]))
        if w_pc is None:
            continue
        value = _at(L, w_pc)
        if not (np.isfinite(value) and value != 0) or abs(np.angle(-value)) > _PHASE_TOL:
            continue
        return 1.0 / abs(value), w_pc
    return math.inf, math.nan


def phase_margin(
    L: FrequencyResponse,
    w_min: float = DEFAULT_W_MIN,
    w_max: float = DEFAULT_W_MAX,
    *,
    points_per_decade: int = DEFAULT_POINTS_PER_DECADE,
) -> tuple[float, float, float]:
    """Phase margin in deg, delay margin in s and gain-crossover frequency w_gc in rad/s.

    At each gain crossover (|L| = 1) the phase margin is 180 deg + angle L(j w_gc), wrapped
    to (-180, 180], and the delay margin is the pure delay that uses it up, PM / w_gc. With
    several crossovers the one with the smallest delay margin is returned: it is the one
    closest to instability when delay is added. A negative margin flags a loop that is
    already past the crossing. Returns (math.inf, math.inf, math.nan) when |L| never crosses 1.
    """
    w = _grid(w_min, w_max, points_per_decade)
    values = _evaluate(L, w)
    usable = _usable(values)
    with np.errstate(divide="ignore", invalid="ignore"):
        log_mag = np.where(usable, np.log(np.abs(values)), np.nan)
    before, after = log_mag[:-1], log_mag[1:]
    crossing = (
        usable[:-1] & usable[1:] & (((before > 0) & (after <= 0)) | ((before < 0) & (after >= 0)))
    )

    def log_gain(x: float) -> float:
        value = abs(_at(L, x))
        return math.log(value) if 0 < value < math.inf else math.nan

    best = (math.inf, math.inf, math.nan)
    for i in np.flatnonzero(crossing):
        w_gc = _root(log_gain, float(w[i]), float(w[i + 1]))
        if w_gc is None:
            continue
        pm_rad = float(np.angle(-_at(L, w_gc)))
        delay_margin = pm_rad / w_gc
        if delay_margin < best[1]:
            best = (math.degrees(pm_rad), delay_margin, w_gc)
    return best


def sensitivity_peak(
    L: FrequencyResponse,
    w_min: float = DEFAULT_W_MIN,
    w_max: float = DEFAULT_W_MAX,
    *,
    points_per_decade: int = DEFAULT_POINTS_PER_DECADE,
) -> tuple[float, float]:
    """Nominal sensitivity peak Ms = max |1 / (1 + L(jw))| over [w_min, w_max] and where it is."""
    w = _grid(w_min, w_max, points_per_decade)
    values = _evaluate(L, w)
    with np.errstate(divide="ignore", invalid="ignore"):
        # An infinite loop gain means full rejection; L = -1 exactly gives an infinite peak.
        mag = np.where(np.isfinite(values), np.abs(1.0 / (1.0 + values)), 0.0)
    mag = np.nan_to_num(mag, nan=0.0, posinf=math.inf)
    i = int(np.argmax(mag))
    if not math.isfinite(mag[i]):
        return math.inf, float(w[i])

    def neg_mag(u: float) -> float:
        value = _at(L, math.exp(u))
        return -abs(1.0 / (1.0 + value)) if np.isfinite(value) and value != -1 else 0.0

    lo, hi = math.log(w[max(i - 1, 0)]), math.log(w[min(i + 1, w.size - 1)])
    best_peak, best_w = float(mag[i]), float(w[i])
    if hi > lo:
        result = minimize_scalar(
            neg_mag, bounds=(lo, hi), method="bounded", options={"xatol": 1e-10}
        )
        if -result.fun > best_peak:
            best_peak, best_w = float(-result.fun), math.exp(float(result.x))
    return best_peak, best_w


@dataclass(frozen=True)
class Margins:
    """Stability margins and sensitivity peak of a loop; frequencies in rad/s.

    Attributes:
        gain_margin: factor by which the loop gain can grow before instability (inf if none).
        phase_crossover: frequency of the phase crossover used for the gain margin (nan if none).
        phase_margin_deg: phase margin at the critical gain crossover in deg.
        delay_margin_s: extra pure delay the loop tolerates in s.
        gain_crossover: frequency of the critical gain crossover.
        sensitivity_peak: nominal sensitivity peak Ms (absolute value, not dB).
        sensitivity_peak_freq: frequency of the sensitivity peak.
    """

    gain_margin: float
    phase_crossover: float
    phase_margin_deg: float
    delay_margin_s: float
    gain_crossover: float
    sensitivity_peak: float
    sensitivity_peak_freq: float


def margins(
    loop: JointLoop,
    *,
    w_min: float = DEFAULT_W_MIN,
    w_max: float = DEFAULT_W_MAX,
    points_per_decade: int = DEFAULT_POINTS_PER_DECADE,
) -> Margins:
    """All margins of a joint loop in one record."""
    grid = {"w_min": w_min, "w_max": w_max, "points_per_decade": points_per_decade}
    gm, w_pc = gain_margin(loop.open_loop, **grid)
    pm, dm, w_gc = phase_margin(loop.open_loop, **grid)
    ms, w_ms = sensitivity_peak(loop.open_loop, **grid)
    return Margins(gm, w_pc, pm, dm, w_gc, ms, w_ms)


def format_margin_table(loops: Mapping[str, JointLoop]) -> str:
    """Plain-text table of the margins of named joint loops.

    A negative phase or delay margin means the closed loop is already unstable; the other
    columns of that row are then not margins.
    """
    # (header, unit, value formatter); every value is printed with 4 significant digits.
    columns: list[tuple[str, str, Callable[[JointLoop, Margins], float | str]]] = [
        ("wn", "rad/s", lambda lp, m: "-" if lp.wn is None else lp.wn),
        ("zeta", "", lambda lp, m: "-" if lp.wn is None else lp.zeta),
        ("delay", "ms", lambda lp, m: lp.total_delay * 1e3),
        ("GM", "", lambda lp, m: m.gain_margin),
        ("w_pc", "rad/s", lambda lp, m: m.phase_crossover),
        ("PM", "deg", lambda lp, m: m.phase_margin_deg),
        ("DM", "ms", lambda lp, m: m.delay_margin_s * 1e3),
        ("w_gc", "rad/s", lambda lp, m: m.gain_crossover),
        ("Ms", "", lambda lp, m: m.sensitivity_peak),
        ("w_Ms", "rad/s", lambda lp, m: m.sensitivity_peak_freq),
    ]
    name_width = max([4, *(len(name) for name in loops)]) + 2
    width = 11
    header = f"{'loop':<{name_width}}" + "".join(f"{c[0]:>{width}}" for c in columns)
    units = f"{'':<{name_width}}" + "".join(f"{c[1]:>{width}}" for c in columns)
    lines = [header, units, "-" * len(header)]
    unstable = False
    for name, loop in loops.items():
        m = margins(loop)
        unstable |= m.delay_margin_s <= 0
        cells = [c[2](loop, m) for c in columns]
        lines.append(
            f"{name:<{name_width}}"
            + "".join(f"{v:>{width}}" if isinstance(v, str) else f"{v:>{width}.4g}" for v in cells)
        )
    if unstable:
        lines.append(
            "PM/DM <= 0: closed loop unstable (or marginal); the other columns are no margins"
        )
    return "\n".join(lines)
