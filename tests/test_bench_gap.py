"""The hardware-gap table: success per policy across profiles, ideal first."""

from __future__ import annotations

from nocgym.bench.gap import gap_table
from nocgym.bench.metrics import Estimate, Row


def row(policy: str, profile: str, success: float, latency: str = "none") -> Row:
    e = Estimate(success, max(0.0, success - 0.1), min(1.0, success + 0.1), 10)
    return Row(
        env_id="nocgym/Joint-v0", profile=profile, policy=policy, latency=latency,
        identity={}, episodes=10, seeds=10, success=e, ret=e, ret_iqm=e,
        task_error_name=None, task_error=None, compute_mean_us=1.0, compute_p50_us=1.0,
        compute_p95_us=1.0, lag_ms=None, errors=0,
    )  # fmt: skip


def test_columns_go_from_ideal_to_harsh_and_rows_need_two_profiles():
    rows = [
        row("ppo", "nominal", 0.2),
        row("ppo", "ideal", 1.0),
        row("ppo", "harsh", 0.0),
        row("mpc", "nominal", 1.0),
        row("mpc", "harsh", 0.9),
        row("zero", "nominal", 0.0),  # one profile only: nothing to compare
        row("mpc", "nominal", 1.0, latency="measured"),
    ]
    header, body = gap_table(rows)
    assert header == ["env", "policy", "success, ideal", "success, nominal", "success, harsh"]
    assert [line[1] for line in body] == ["mpc", "ppo"]
    mpc, ppo = body
    assert mpc[2] == "-" and mpc[3].startswith("100%") and mpc[4].startswith("90%")
    assert ppo[2:] == ["100% [90%, 100%] (10)", "20% [10%, 30%] (10)", "0% [0%, 10%] (10)"]


def test_no_table_for_one_profile():
    assert gap_table([row("ppo", "nominal", 0.5), row("mpc", "nominal", 1.0)]) is None
