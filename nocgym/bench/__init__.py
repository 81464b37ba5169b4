"""The benchmark: policies, suites, the runner, records, metrics and leaderboards.

``nocgym bench SUITE`` runs a suite (``nocgym.bench.runner``) into a records file;
``nocgym leaderboard`` turns records into tables and figures
(``nocgym.bench.leaderboard``).
"""

from nocgym.bench.episode import run_episode
from nocgym.bench.policy import KINDS, Policy, PolicySpec
from nocgym.bench.records import RecordStore, read_records
from nocgym.bench.runner import Interrupted, RunSummary, run_suite
from nocgym.bench.suite import Suite, Task, load_suite, parse_suite

__all__ = [
    "KINDS",
    "Interrupted",
    "Policy",
    "PolicySpec",
    "RecordStore",
    "RunSummary",
    "Suite",
    "Task",
    "load_suite",
    "parse_suite",
    "read_records",
    "run_episode",
    "run_suite",
]
