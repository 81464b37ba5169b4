"""A bounded run of the property-based fuzzing (``benchmarks/fuzz.py``).

Fuzzed actions, profile overrides, constructor arguments, observations and cost entries
into every env and ``MPCPolicy``: each gives a ValueError or a finite result, and valid
input works again afterwards. ``python -m benchmarks.fuzz`` runs 100,000 cases.
"""

from __future__ import annotations

import pytest

from benchmarks import fuzz

CASES = {"action": 40, "profile": 4, "kwargs": 6}


def verdicts(fuzzer: fuzz.Fuzzer) -> dict[str, int]:
    assert fuzzer.failures == [], "\n".join(fuzzer.failures)
    return dict(fuzzer.counts)


@pytest.mark.parametrize("env_id", fuzz.ENV_IDS)
def test_fuzzed_actions_profiles_and_arguments_are_refused_or_finite(env_id):
    f = fuzz.Fuzzer()
    f.actions(env_id, CASES["action"])
    f.profiles(env_id, CASES["profile"])
    f.kwargs(env_id, CASES["kwargs"])
    counts = verdicts(f)
    assert counts.get("action:ok", 0) + counts.get("action:refused", 0) >= CASES["action"] // 2


@pytest.mark.parametrize("env_id", list(fuzz.MPC_ENVS))
def test_mpc_survives_fuzzed_observations_and_refuses_bad_costs(env_id):
    f = fuzz.Fuzzer()
    f.mpc_observations(env_id, 15)
    f.mpc_costs(env_id, 6)
    counts = verdicts(f)
    assert sum(counts.values()) >= 10
