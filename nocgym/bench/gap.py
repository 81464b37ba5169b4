"""The hardware-gap table: each policy's success as the simulated hardware gets real.

Paper VI's point, for every policy of a leaderboard: a controller that looks fine in an
idealised simulator (profile ``ideal``: no actuator dynamics, delays or sensor effects)
may fail once the actuators, delays and noise of the real robot are simulated
(``nominal``, ``harsh``). One row per (env, policy, latency mode, env options), one
column per profile, in the order ``ideal``, ``nominal``, ``harsh``, then any others.
"""

from __future__ import annotations

from collections import defaultdict
from typing import Any

from nocgym.bench.metrics import Estimate, Row

ORDER = ("ideal", "nominal", "harsh")


def _profiles(rows: list[Row]) -> list[str]:
    seen = {r.profile for r in rows}
    return [p for p in ORDER if p in seen] + sorted(seen - set(ORDER))


def _cell(e: Estimate | None, n: int) -> str:
    if e is None:
        return "-"
    return f"{e.value:.0%} [{e.low:.0%}, {e.high:.0%}] ({n})"


def _label(row: Row) -> str:
    """The row's policy label (with its env options) and its latency mode."""
    return row.policy if row.latency == "none" else f"{row.policy} (latency {row.latency})"


def gap_table(rows: list[Row]) -> tuple[list[str], list[list[str]]] | None:
    """Header and body of the table, or None where every row has one profile.

    A cell is the success rate with its bootstrap interval over seeds and, in brackets,
    the number of episodes; ``-`` where the policy did not run under that profile.
    """
    profiles = _profiles(rows)
    if len(profiles) < 2:
        return None
    cells: dict[tuple[str, str], dict[str, Row]] = defaultdict(dict)
    for r in rows:
        cells[(r.env_id, _label(r))][r.profile] = r
    body = []
    for (env_id, label), by_profile in sorted(cells.items()):
        if len(by_profile) < 2:
            continue  # nothing to compare
        line = [env_id.split("/")[-1], label]
        for p in profiles:
            r = by_profile.get(p)
            line.append(_cell(r.success if r else None, r.episodes if r else 0))
        body.append(line)
    if not body:
        return None
    return ["env", "policy", *(f"success, {p}" for p in profiles)], body


def gap_records(rows: list[Row]) -> list[dict[str, Any]]:
    """The same as JSON-able dicts (for the HTML page and scripts)."""
    table = gap_table(rows)
    if table is None:
        return []
    header, body = table
    return [dict(zip(header, line, strict=True)) for line in body]
