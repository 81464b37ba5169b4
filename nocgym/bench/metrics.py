"""Aggregates of episode records: per-seed means, bootstrap CIs, interquartile means.

A leaderboard row is one (env, profile, policy, latency), the policy with its env
options (``env_kwargs``) when it ran with any: ``mpc [action_mode=pd_ff]``. Its
statistics are taken over seeds: each seed's episodes are averaged first, so that a
seed counts once whatever its number of episodes. Confidence intervals are 95 % bootstrap intervals
(``scipy.stats.bootstrap``, BCa, percentile where BCa is undefined); the interquartile
mean (IQM, the mean of the middle 50 %, as rliable recommends for few runs) is given for
returns and for the normalized score across envs.
"""

from __future__ import annotations

import json
import math
import warnings
from collections import Counter, defaultdict
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import stats

CONFIDENCE = 0.95
# Every outcome names its task error (``task_error_metric``); records written before it
# did are read by the first of these metrics they have.
LEGACY_TASK_ERRORS = (
    "tracking_rmse", "position_rms", "final_position_error", "worst_settle_error",
)  # fmt: skip


def iqm(values: Iterable[float], axis: int | None = None) -> Any:
    """Interquartile mean: the mean of the middle 50 % of the values (along ``axis``, for
    the bootstrap's batches of resamples; a float without it)."""
    v = np.asarray(values if isinstance(values, np.ndarray) else list(values), dtype=float)
    if axis is not None:
        return stats.trim_mean(v, 0.25, axis=axis)
    return float(stats.trim_mean(v, 0.25)) if v.size else math.nan


@dataclass(frozen=True)
class Estimate:
    """A statistic over seeds with its 95 % bootstrap confidence interval."""

    value: float
    low: float
    high: float
    n: int

    def as_dict(self) -> dict[str, float | int]:
        return {"value": self.value, "low": self.low, "high": self.high, "n": self.n}


def estimate(values: Iterable[float], statistic: Callable = np.mean, seed: int = 0) -> Estimate:
    """``statistic`` of ``values`` with a bootstrap CI (a point when it cannot vary).

    ``statistic(x, axis=...)`` must reduce along ``axis`` (as ``np.mean`` and ``iqm`` do):
    the bootstrap evaluates it on all resamples in one call.
    """
    v = np.asarray(list(values), dtype=float)
    if v.size == 0:
        return Estimate(math.nan, math.nan, math.nan, 0)
    point = float(statistic(v))
    if v.size < 2 or np.all(v == v[0]):
        return Estimate(point, point, point, int(v.size))
    for method in ("BCa", "percentile"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # BCa warns on degenerate resamples; we fall back
            res = stats.bootstrap(
                (v,),
                lambda x, axis: statistic(x, axis=axis),
                confidence_level=CONFIDENCE,
                n_resamples=2000,
                method=method,
                rng=np.random.default_rng(seed),
            )
        lo, hi = res.confidence_interval
        if math.isfinite(lo) and math.isfinite(hi):
            return Estimate(point, float(lo), float(hi), int(v.size))
    return Estimate(point, point, point, int(v.size))


def policy_label(name: str, env_kwargs: dict[str, Any] | None) -> str:
    """A row's policy column: the name, and the env options it ran with in brackets."""
    if not env_kwargs:
        return name

    def text(v: Any) -> str:
        return v if isinstance(v, str) else json.dumps(v)

    return f"{name} [{', '.join(f'{k}={text(v)}' for k, v in sorted(env_kwargs.items()))}]"


@dataclass
class Row:
    """One leaderboard row: a policy on an env under a profile and latency mode."""

    env_id: str
    profile: str
    policy: str
    latency: str
    identity: dict[str, Any]
    episodes: int
    seeds: int
    success: Estimate
    ret: Estimate
    ret_iqm: Estimate
    task_error_name: str | None
    task_error: Estimate | None
    compute_mean_us: float
    compute_p50_us: float  # the typical step, which a warm-up or a preemption cannot move
    compute_p95_us: float
    lag_ms: float | None
    errors: int
    failures: dict[str, int] = field(default_factory=dict)
    normalized: Estimate | None = None
    normalized_scores: list[float] = field(default_factory=list)
    solver: dict[str, Any] = field(default_factory=dict)  # an MPC's own solve statistics
    env_kwargs: dict[str, Any] = field(default_factory=dict)  # gym.make options of the row

    @property
    def key(self) -> tuple[str, str, str, str]:
        return (self.env_id, self.profile, self.policy, self.latency)


def _per_seed(records: list[dict[str, Any]], value: Callable[[dict], float | None]) -> list[float]:
    by_seed: dict[int, list[float]] = defaultdict(list)
    for r in records:
        v = value(r)
        if v is not None and math.isfinite(v):
            by_seed[r["seed"]].append(float(v))
    return [float(np.mean(v)) for _, v in sorted(by_seed.items())]


def _mean_of(stats: list[dict[str, float]], key: str) -> float:
    """Mean over episodes of one compute-time statistic (NaN if none has it)."""
    values = [c[key] for c in stats if c and key in c]
    return float(np.mean(values)) if values else math.nan


def _solver(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Method and median (over episodes) solve times of a policy that reports them."""
    stats = [r["measured"]["policy_stats"] for r in records if r["measured"].get("policy_stats")]
    if not stats:
        return {}

    def median(key: str) -> float | None:
        v = [x[key] for x in stats if isinstance(x.get(key), int | float) and x[key] is not None]
        v = [x for x in v if math.isfinite(x)]
        return float(np.median(v)) if v else None

    out = {
        "method": stats[0].get("method"),
        "solve_median_s": median("solve_time_median"),
        "solve_p95_s": median("solve_time_p95"),
        "failures": sum(int(x.get("failures") or 0) for x in stats),
    }
    if stats[0].get("mode") == "asynchronous":  # plans took effect after their compute time
        worst = [x["plan_delay_max"] for x in stats if isinstance(x.get("plan_delay_max"), float)]
        out |= {
            "mode": "asynchronous",
            "plan_delay_median_s": median("plan_delay_mean"),
            "plan_delay_max_s": max((w for w in worst if math.isfinite(w)), default=None),
        }
    return out


def task_error_name(records: list[dict[str, Any]]) -> str | None:
    """The metric the outcomes of one env's records name as their task error."""
    outcomes = [r.get("outcome", {}) for r in records]
    named = {o["task_error_metric"] for o in outcomes if "task_error_metric" in o}
    if len(named) > 1:
        raise ValueError(f"records of one env name different task errors: {sorted(named)}")
    if named:
        return named.pop()
    keys = set().union(*(o.keys() for o in outcomes))
    return next((k for k in LEGACY_TASK_ERRORS if k in keys), None)


def aggregate(records: Iterable[dict[str, Any]]) -> list[Row]:
    """Leaderboard rows from episode records, with normalized scores where possible.

    The normalized score of an episode is ``(R - R_zero) / (R_ref - R_zero)``, with the
    mean returns of the ``zero`` and ``reference`` rows of its env and profile: 0 is doing
    nothing, 1 the classic controller. A row's ``normalized`` estimate is over its seeds.
    """
    groups: dict[tuple, list[dict[str, Any]]] = defaultdict(list)
    by_env: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in records:
        label = policy_label(r["policy"]["name"], r.get("env_kwargs"))
        groups[(r["env_id"], r["profile"], label, str(r["latency"]))].append(r)
        by_env[r["env_id"]].append(r)
    errors_of = {env: task_error_name(rs) for env, rs in by_env.items()}
    rows = []
    for (env_id, profile, policy, latency), rs in sorted(groups.items()):
        name = errors_of[env_id]
        returns = _per_seed(rs, lambda r: r["return"])
        compute = [r["measured"].get("compute_s", {}) for r in rs]
        lag = [r.get("lag") or r["measured"].get("lag") for r in rs]
        lag_ms = [x["mean_physics_steps"] * x["physics_dt"] * 1e3 for x in lag if x]
        rows.append(
            Row(
                env_id=env_id,
                profile=profile,
                policy=policy,
                latency=latency,
                identity=rs[0]["policy"],
                episodes=len(rs),
                seeds=len({r["seed"] for r in rs}),
                success=estimate(_per_seed(rs, lambda r: float(r["is_success"]))),
                ret=estimate(returns),
                ret_iqm=estimate(returns, iqm),
                task_error_name=name,
                task_error=(
                    estimate(_per_seed(rs, lambda r, n=name: r["outcome"].get(n))) if name else None
                ),
                compute_mean_us=_mean_of(compute, "mean") * 1e6,
                compute_p50_us=_mean_of(compute, "p50") * 1e6,
                compute_p95_us=_mean_of(compute, "p95") * 1e6,
                lag_ms=float(np.mean(lag_ms)) if lag_ms else None,
                errors=sum(r["error"] is not None for r in rs),
                failures=dict(Counter(r["failure"] for r in rs if not r["is_success"])),
                solver=_solver(rs),
                env_kwargs=dict(rs[0].get("env_kwargs") or {}),
            )
        )
    _normalize(rows, groups)
    return rows


def _normalize(rows: list[Row], groups: dict[tuple, list[dict[str, Any]]]) -> None:
    means = {row.key: row.ret.value for row in rows}
    for row in rows:
        zero = means.get((row.env_id, row.profile, "zero", "none"))
        ref = means.get((row.env_id, row.profile, "reference", "none"))
        if zero is None or ref is None or not abs(ref - zero) > 1e-12:
            continue
        row.normalized_scores = _per_seed(
            groups[row.key], lambda r, z=zero, f=ref: (r["return"] - z) / (f - z)
        )
        row.normalized = estimate(row.normalized_scores)


def common_envs(rows: list[Row]) -> dict[str, list[str]]:
    """Per profile, the envs on which every policy of that profile has a normalized score
    (without compute lag: rows with another latency mode are extras, often on few envs)."""
    by_profile: dict[str, dict[str, set[str]]] = defaultdict(lambda: defaultdict(set))
    for row in rows:
        if row.normalized is not None and row.latency == "none":  # lag rows are extras
            by_profile[row.profile][row.policy].add(row.env_id)
    return {
        profile: sorted(set.intersection(*envs.values()))
        for profile, envs in sorted(by_profile.items())
    }


def overall(rows: list[Row]) -> list[dict[str, Any]]:
    """Per (profile, policy, latency) across envs: IQM of normalized scores, mean success.

    The IQM and its CI are over the pooled per-seed normalized scores (as rliable's
    aggregate IQM), once over the envs that every policy of the profile ran on (the fair
    comparison, ``normalized_iqm_common``) and once over all envs of the row's policy
    (``normalized_iqm``); only envs with zero and reference rows have normalized scores.
    """
    common = common_envs(rows)
    pooled: dict[tuple, dict[str, list]] = defaultdict(
        lambda: {"scores": [], "common": [], "success": [], "envs": []}
    )
    for row in rows:
        p = pooled[(row.profile, row.policy, row.latency)]
        p["envs"].append(row.env_id)
        p["success"].append(row.success.value)
        p["scores"] += row.normalized_scores
        if row.latency == "none" and row.env_id in common.get(row.profile, ()):
            p["common"] += row.normalized_scores
    return [
        {
            "profile": profile,
            "policy": policy,
            "latency": latency,
            "envs": len(p["envs"]),
            "success_mean": float(np.mean(p["success"])),
            "normalized_iqm": estimate(p["scores"], iqm) if p["scores"] else None,
            "normalized_iqm_common": estimate(p["common"], iqm) if p["common"] else None,
            "common_envs": common.get(profile, []),
        }
        for (profile, policy, latency), p in sorted(pooled.items())
    ]
