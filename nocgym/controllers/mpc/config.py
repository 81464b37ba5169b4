"""MPC cost files: TOML, validated against the published default of the task.

The default file of a task is its schema: a user file (or dict) may only set keys the
default has, with values of the same kind and length; everything else is an error that
names the key. Defaults live in ``nocgym/controllers/costs/<name>.toml``.

Every loaded file is then checked against the bounds below (``validate``), and
``solver_settings`` checks what depends on the env's control step: each a ValueError
naming the key and its bound. This is the one place the cost parameters are validated.

- every number finite, ``|v| <= 1e9`` (``MAX_VALUE``); integer keys whole numbers;
- ``cost.Q``, ``cost.H`` (diagonals): positive semi-definite, entries in [0, 1e9];
  ``cost.R``, ``cost.Q_lqr``: positive definite, entries in (0, 1e9] (the LQR of the
  terminal cost needs both); exactly one of ``cost.Q_lqr`` and ``cost.H``;
- ``solver.dt`` in [1e-5, 1] s; ``solver.horizon`` > 0 and at least one ``solver.dt``, at most
  ``MAX_NODES`` nodes; ``solver.substeps`` in [1, ``MAX_SUBSTEPS``] with at most
  ``MAX_STEPS`` integrator steps over the horizon (nodes x substeps);
  ``solver.max_iterations`` in [1, ``MAX_ITERATIONS``]; ``solver.tolerance`` >= 0;
  ``solver.predict_lag`` in [0, ``solver.horizon``]; ``solver.threads`` in [1, 64];
  ``solver.resolve_every`` >= 1 control step, a whole number of nodes, at most the
  horizon; ``solver.method``, ``solver.warm_start``, ``solver.integrator``,
  ``solver.linearization`` from their lists;
- ``task``: ``*weight*`` entries >= 0, ``*spread`` > 0, ``ground_filter`` > 0,
  ``speed`` > 0, ``torque_share`` in (0, 1], and ``brake_time``, ``offset``,
  ``walk_speed``, ``walk_gain``, ``gait_frequency`` >= 0;
- ``hardware``: ``velocity_filter`` >= 0 (the disturbance estimates check their own).

The bounds make the time of one update bounded (see ``MPCPolicy``): at most
``1 + max_iterations (1 + 10)`` rollouts, ``max_iterations`` linearizations and one
prediction, each of at most ``MAX_STEPS`` integrator steps.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from nocgym.controllers.ocp import LINEARIZATIONS

COSTS = Path(__file__).resolve().parent.parent / "costs"

MAX_VALUE = 1e9  # any number of a cost file, in magnitude
MAX_NODES = 1000  # nodes over the horizon (published: at most 400)
MAX_SUBSTEPS = 20  # integrator steps per node (published: at most 5)
MAX_STEPS = 2000  # integrator steps over the horizon, nodes x substeps (published: <= 500)
MAX_ITERATIONS = 10  # solver iterations per update (published: at most 5)
MAX_THREADS = 64
METHODS = ("ilqr", "gnms")
WARM_STARTS = ("shift", "lqr")
INTEGRATORS = ("euler", "rk4", "symplectic_euler", "discrete")


def cost_path(name: str) -> Path:
    """The published cost file ``name`` (without ``.toml``)."""
    path = COSTS / f"{name}.toml"
    if not path.exists():
        known = ", ".join(sorted(p.stem for p in COSTS.glob("*.toml")))
        raise ValueError(f"no published cost file {name!r}; known: {known}")
    return path


def _read(path: Path) -> dict[str, Any]:
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{path}: not valid TOML: {e}") from None


def _float(value: int | float, name: str) -> float:
    try:
        return float(value)
    except OverflowError:
        raise ValueError(f"{name!r} must be within +-{MAX_VALUE:g}, got {value!r}") from None


def _merge(default: dict[str, Any], user: dict[str, Any], where: str) -> dict[str, Any]:
    out = dict(default)
    for key, value in user.items():
        name = f"{where}{key}"
        if key not in default:
            raise ValueError(f"unknown cost key {name!r}; known here: {sorted(default)}")
        ref = default[key]
        if isinstance(ref, dict):
            if not isinstance(value, dict):
                raise ValueError(f"{name!r} must be a table")
            out[key] = _merge(ref, value, name + ".")
        elif isinstance(ref, list):
            if not isinstance(value, list | tuple) or len(value) != len(ref):
                raise ValueError(f"{name!r} must be a list of {len(ref)} numbers")
            if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
                raise ValueError(f"{name!r} must hold numbers only")
            out[key] = [_float(v, name) for v in value]
        elif isinstance(ref, bool):
            if not isinstance(value, bool):
                raise ValueError(f"{name!r} must be true or false")
            out[key] = value
        elif isinstance(ref, int | float):
            if not isinstance(value, int | float) or isinstance(value, bool):
                raise ValueError(f"{name!r} must be a number")
            out[key] = _float(value, name) if isinstance(ref, float) else value
        elif isinstance(ref, str):
            if not isinstance(value, str):
                raise ValueError(f"{name!r} must be a string")
            out[key] = value
        else:  # pragma: no cover - TOML has no other kinds
            out[key] = value
    return out


def load_cost(default: str, source: str | Path | dict[str, Any] | None = None) -> dict[str, Any]:
    """The published cost ``default`` overlaid with ``source``: a path to a TOML file,
    the name of another published file of the same schema, or a dict."""
    base = _read(cost_path(default))
    if source is None:
        return validate(base)
    if isinstance(source, dict):
        return validate(_merge(base, source, ""))
    path = Path(source)
    if not path.suffix and not path.exists():
        path = cost_path(str(source))
    if not path.exists():
        raise ValueError(f"cost file {str(source)!r} does not exist")
    return validate(_merge(base, _read(path), ""))


# -- bounds -------------------------------------------------------------------------------
def _bound(name: str, value: float, lo: float | None, hi: float | None, open_lo: bool) -> None:
    if lo is not None and (value <= lo if open_lo else value < lo):
        raise ValueError(f"{name!r} must be {'>' if open_lo else '>='} {lo:g}, got {value!r}")
    if hi is not None and value > hi:
        raise ValueError(f"{name!r} must be <= {hi:g}, got {value!r}")


def _whole(name: str, value: Any, lo: int, hi: int) -> int:
    if isinstance(value, float) and not value.is_integer():
        raise ValueError(f"{name!r} must be a whole number in [{lo}, {hi}], got {value!r}")
    _bound(name, value, lo, hi, False)
    return int(value)


def _numbers(table: dict[str, Any], where: str) -> None:
    """Every number of ``table`` (nested) finite and within ``MAX_VALUE``."""
    for key, value in table.items():
        name = f"{where}{key}"
        if isinstance(value, dict):
            _numbers(value, name + ".")
            continue
        values = value if isinstance(value, list) else [value]
        for v in values:
            if isinstance(v, bool) or not isinstance(v, int | float):
                continue
            if not math.isfinite(v):
                raise ValueError(f"{name!r} must be finite, got {v!r}")
            if abs(v) > MAX_VALUE:
                raise ValueError(f"{name!r} must be within +-{MAX_VALUE:g} (<= {MAX_VALUE:g}), "
                                 f"got {v!r}")


def _weights(name: str, values: list[float], definite: bool) -> None:
    for v in values:
        _bound(name, v, 0.0, MAX_VALUE, definite)


# Task keys with a sign or range: name (or name pattern) -> (lower, upper, lower open).
_TASK_BOUNDS = {
    "ground_filter": (0.0, None, True),
    "speed": (0.0, None, True),
    "torque_share": (0.0, 1.0, True),
    "brake_time": (0.0, None, False),
    "offset": (0.0, None, False),
    "walk_speed": (0.0, None, False),
    "walk_gain": (0.0, None, False),
    "gait_frequency": (0.0, None, False),
}


def validate(config: dict[str, Any]) -> dict[str, Any]:
    """Checks a merged cost file against the bounds of the module docstring; returns it."""
    _numbers(config, "")
    s, c = config.get("solver", {}), config.get("cost", {})
    if "method" in s:
        check_method(s["method"])
    if "warm_start" in s and s["warm_start"] not in WARM_STARTS:
        raise ValueError(f"'solver.warm_start' must be one of {WARM_STARTS}, "
                         f"got {s['warm_start']!r}")
    if "integrator" in s and s["integrator"] not in INTEGRATORS:
        raise ValueError(f"unknown integrator {s['integrator']!r} for 'solver.integrator'; "
                         f"choose from {INTEGRATORS}")
    if "linearization" in s and s["linearization"] not in LINEARIZATIONS:
        raise ValueError(f"'solver.linearization' must be one of {LINEARIZATIONS}, "
                         f"got {s['linearization']!r}")
    for key in ("Q", "H"):
        if key in c:
            _weights(f"cost.{key}", c[key], definite=False)
    for key in ("R", "Q_lqr"):
        if key in c:
            _weights(f"cost.{key}", c[key], definite=True)
    if c and ("Q_lqr" in c) == ("H" in c):
        raise ValueError("the cost needs exactly one of cost.Q_lqr and cost.H")
    if "dt" in s:
        # 10 us to 1 s between nodes: a smaller step only overflows the node count.
        _bound("solver.dt", s["dt"], 1e-5, 1.0, False)
    if "horizon" in s:
        _bound("solver.horizon", s["horizon"], 0.0, None, True)
    if "dt" in s and "horizon" in s:
        nodes = round(s["horizon"] / s["dt"])
        if nodes < 1:
            raise ValueError(f"'solver.horizon' ({s['horizon']} s) must be at least one "
                             f"solver.dt ({s['dt']} s)")
        if nodes > MAX_NODES:
            raise ValueError(f"'solver.horizon' must be at most {MAX_NODES} nodes of solver.dt "
                             f"(<= {MAX_NODES * s['dt']:g} s), got {nodes} nodes")
        if "substeps" in s:
            sub = _whole("solver.substeps", s["substeps"], 1, MAX_SUBSTEPS)
            if nodes * sub > MAX_STEPS:
                raise ValueError(
                    f"'solver.substeps' ({sub}) x {nodes} nodes must be at most {MAX_STEPS} "
                    f"integrator steps over the horizon (<= {MAX_STEPS // nodes} substeps)"
                )
        if "predict_lag" in s:
            _bound("solver.predict_lag", s["predict_lag"], 0.0, None, False)
            if s["predict_lag"] > nodes * s["dt"]:
                raise ValueError(f"'solver.predict_lag' must be <= solver.horizon "
                                 f"({nodes * s['dt']:g} s), got {s['predict_lag']!r}")
    if "max_iterations" in s:
        _whole("solver.max_iterations", s["max_iterations"], 1, MAX_ITERATIONS)
    if "tolerance" in s:
        _bound("solver.tolerance", s["tolerance"], 0.0, None, False)
    if "threads" in s:
        _whole("solver.threads", s["threads"], 1, MAX_THREADS)
    if "resolve_every" in s:
        _whole("solver.resolve_every", s["resolve_every"], 1, 10**6)
    for key, value in config.get("task", {}).items():
        name = f"task.{key}"
        values = value if isinstance(value, list) else [value]
        if isinstance(value, bool) or not all(isinstance(v, int | float) for v in values):
            continue
        if "weight" in key:
            _weights(name, values, definite=False)
        elif key.endswith("spread"):
            _weights(name, values, definite=True)
        elif key in _TASK_BOUNDS:
            lo, hi, open_lo = _TASK_BOUNDS[key]
            for v in values:
                _bound(name, v, lo, hi, open_lo)
    hw = config.get("hardware", {})
    if "velocity_filter" in hw:
        _bound("hardware.velocity_filter", hw["velocity_filter"], 0.0, None, False)
    return config


def check_method(method: Any) -> str:
    """A solver method name (``solver.method`` or an override)."""
    if method not in METHODS:
        raise ValueError(f"'solver.method' must be one of {METHODS}, got method {method!r}")
    return method


@dataclass(frozen=True)
class SolverSettings:
    """The ``[solver]`` table of a validated cost file, resolved for an env's control step."""

    method: str
    node_dt: float  # s
    nodes: int  # over the horizon
    integrator: str
    substeps: int
    max_iterations: int
    tolerance: float
    resolve_every: int  # control steps between updates
    shift_nodes: int  # nodes between updates
    warm_start: str
    predict_lag: float  # s
    threads: int
    linearization: str = "substep"


def solver_settings(
    config: dict[str, Any], control_dt: float, method: str | None = None
) -> SolverSettings:
    """The solver settings of ``config`` (validated) for control steps of ``control_dt``."""
    validate(config)
    s = config["solver"]
    node_dt = float(s["dt"])
    nodes = round(float(s["horizon"]) / node_dt)
    every = int(s["resolve_every"])
    shift = every * control_dt / node_dt
    if abs(shift - round(shift)) > 1e-9 or round(shift) < 1:
        raise ValueError(
            f"'solver.resolve_every' ({every}) control steps of {control_dt} s must be a "
            f"whole number of solver.dt ({node_dt} s)"
        )
    if round(shift) > nodes:
        raise ValueError(
            f"'solver.resolve_every' ({every}) control steps of {control_dt} s must be <= "
            f"solver.horizon ({nodes * node_dt:g} s): the plan must last until the next update"
        )
    return SolverSettings(
        method=check_method(method if method is not None else s["method"]),
        node_dt=node_dt,
        nodes=nodes,
        integrator=str(s["integrator"]),
        substeps=int(s["substeps"]),
        max_iterations=int(s["max_iterations"]),
        tolerance=float(s["tolerance"]),
        resolve_every=every,
        shift_nodes=round(shift),
        warm_start=str(s["warm_start"]),
        predict_lag=float(s["predict_lag"]),
        threads=int(s.get("threads", 1)),
        linearization=str(s.get("linearization", "substep")),
    )
