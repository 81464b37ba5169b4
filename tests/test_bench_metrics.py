"""Leaderboard statistics: per-seed means, bootstrap intervals, IQM, normalized scores."""

import math

import numpy as np
import pytest

from nocgym.bench.metrics import aggregate, estimate, iqm, overall


def test_iqm_is_the_mean_of_the_middle_half():
    assert iqm([1, 2, 3, 4, 100, -100, 5, 6]) == pytest.approx(np.mean([2, 3, 4, 5]))
    assert math.isnan(iqm([]))


def test_bootstrap_intervals_cover_the_mean_and_shrink_with_more_seeds():
    rng = np.random.default_rng(0)
    few, many = estimate(rng.normal(1.0, 1.0, 10)), estimate(rng.normal(1.0, 1.0, 400))
    assert few.low < few.value < few.high and many.low < many.value < many.high
    assert many.high - many.low < 0.5 * (few.high - few.low)
    assert few.n == 10
    hits = sum(
        (e := estimate(rng.normal(0.0, 1.0, 20), seed=i)).low <= 0.0 <= e.high for i in range(60)
    )
    assert hits >= 50  # a 95 % interval covers the true mean in most samples


def test_degenerate_samples_give_a_point():
    e = estimate([1.0, 1.0, 1.0])
    assert (e.value, e.low, e.high, e.n) == (1.0, 1.0, 1.0, 3)
    assert estimate([2.0]).low == 2.0 and estimate([]).n == 0


def record(policy, seed, ret, success, episode=0, env="nocgym/Joint-v0", error=None):
    return {
        "env_id": env,
        "profile": "nominal",
        "policy": {"name": policy, "kind": policy},
        "latency": "none",
        "seed": seed,
        "episode": episode,
        "return": ret,
        "is_success": success,
        "failure": "" if success else "x",
        "error": error,
        "outcome": {"tracking_rmse": 0.1 * (seed + 1)},
        "measured": {"compute_s": {"mean": 1e-5, "p95": 2e-5}},
    }


def test_rows_average_each_seeds_episodes_first_and_normalize_by_zero_and_reference():
    recs = [record("zero", s, -1.0, False) for s in range(4)]
    recs += [record("reference", s, 1.0, True) for s in range(4)]
    # seed 0 has three episodes: it still counts once
    recs += [record("ppo", 0, r, False, e) for e, r in enumerate([0.0, 0.0, 0.0])]
    recs += [record("ppo", s, 1.0, True) for s in (1, 2, 3)]
    recs.append(record("ppo", 4, 1.0, False, error="RuntimeError: x"))
    rows = {r.policy: r for r in aggregate(recs)}
    ppo = rows["ppo"]
    assert ppo.seeds == 5 and ppo.episodes == 7 and ppo.errors == 1
    assert ppo.ret.value == pytest.approx(np.mean([0.0, 1, 1, 1, 1]))
    assert ppo.success.value == pytest.approx(3 / 5)
    assert ppo.normalized.value == pytest.approx(np.mean([0.5, 1, 1, 1, 1]))
    assert rows["zero"].normalized.value == 0 and rows["reference"].normalized.value == 1
    assert ppo.task_error_name == "tracking_rmse"
    assert ppo.compute_mean_us == pytest.approx(10.0)
    assert ppo.failures == {"x": 4}
    recs += [record("mpc", s, 1.0, True, env="nocgym/Hexrotor-Hover-v0") for s in range(2)]
    recs += [
        record(p, s, float(p != "zero"), True, env="nocgym/Hexrotor-Hover-v0")
        for p in ("zero", "reference", "ppo")
        for s in range(2)
    ]
    summary = {o["policy"]: o for o in overall(aggregate(recs))}
    assert summary["reference"]["normalized_iqm"].value == pytest.approx(1.0)
    # Only the hexrotor has every policy: the fair comparison is on it alone.
    assert summary["ppo"]["common_envs"] == ["nocgym/Hexrotor-Hover-v0"]
    assert summary["ppo"]["normalized_iqm_common"].value == pytest.approx(1.0)
    assert summary["mpc"]["normalized_iqm_common"].value == pytest.approx(1.0)
    assert summary["ppo"]["normalized_iqm"].n == 7  # 5 seeds on the joint, 2 on the hexrotor
    assert summary["ppo"]["success_mean"] == pytest.approx((3 / 5 + 1) / 2)


def test_a_solver_s_own_statistics_reach_its_row():
    recs = [record("mpc", s, 1.0, True) for s in range(3)]
    for i, r in enumerate(recs):
        r["measured"]["policy_stats"] = {
            "method": "gnms",
            "solve_time_median": 1e-3 * (i + 1),
            "solve_time_p95": 5e-3,
            "failures": i,
        }
    (row,) = aggregate(recs)
    assert row.solver == {
        "method": "gnms",
        "solve_median_s": 2e-3,
        "solve_p95_s": 5e-3,
        "failures": 3,
    }


def test_an_asynchronous_solver_s_plan_delays_reach_its_row_and_its_note():
    from nocgym.bench.leaderboard import _policy_note

    recs = [record("mpc-async", s, 1.0, True) for s in range(3)]
    for i, r in enumerate(recs):
        r["measured"]["policy_stats"] = {
            "method": "gnms",
            "solve_time_median": 1e-3,
            "solve_time_p95": 2e-3,
            "failures": 0,
            "mode": "asynchronous",
            "plan_delay_mean": 1e-3 * (i + 1),
            "plan_delay_max": 0.01 * i,
        }
    (row,) = aggregate(recs)
    assert row.solver["mode"] == "asynchronous"
    assert row.solver["plan_delay_median_s"] == pytest.approx(2e-3)
    assert row.solver["plan_delay_max_s"] == pytest.approx(0.02)
    assert "plans in effect 2.00 ms after their start" in _policy_note(row, None)
    assert "at most 20.0 ms" in _policy_note(row, None)


def test_the_task_error_is_the_metric_the_outcomes_name():
    recs = [record(p, s, 1.0, True) for p in ("zero", "reference") for s in range(2)]
    for r, err in zip(recs, (0.4, 0.2, 0.3, 0.1), strict=True):
        r["outcome"] |= {
            "settle_error": err,
            "task_error": err,
            "task_error_metric": "settle_error",
        }
    rows = {r.policy: r for r in aggregate(recs)}
    # The named metric wins over the legacy names the records also have.
    assert rows["zero"].task_error_name == "settle_error"
    assert rows["zero"].task_error.value == pytest.approx(0.3)
    recs[0]["outcome"]["task_error_metric"] = "tracking_rmse"
    with pytest.raises(ValueError, match="different task errors"):
        aggregate(recs)
