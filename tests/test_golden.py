"""Every env id answers its recorded action sequences exactly as it did when recorded.

The traces (``tests/golden.py``) pin observations, rewards, reward terms, episode flags,
clipping and outcomes for the reference controller's episode and for out-of-bounds
random actions, in physical action units.
"""

from __future__ import annotations

import numpy as np
import pytest

import nocgym
from tests import golden

IDS = sorted(nocgym.ENVS)


@pytest.mark.parametrize("env_id", IDS)
def test_env_replays_its_golden_trace(env_id):
    path = golden.file_of(env_id)
    assert path.is_file(), f"no golden trace for {env_id}: python -m tests.golden {env_id}"
    trace = np.load(path)
    env = golden.make_physical(env_id)
    try:
        for name in ("reference", "random"):
            got = golden.replay(env, golden.SEED, trace[f"{name}/actions"])
            steps = len(trace[f"{name}/rewards"])
            assert len(got["rewards"]) == steps, f"{name}: episode length changed"
            bad = np.flatnonzero(got["digests"] != trace[f"{name}/digests"])
            assert bad.size == 0, f"{name}: observation differs from step {bad[:1]}"
            np.testing.assert_array_equal(got["rewards"], trace[f"{name}/rewards"])
            np.testing.assert_array_equal(got["terms"], trace[f"{name}/terms"])
            np.testing.assert_array_equal(got["flags"], trace[f"{name}/flags"])
            assert got["outcome"] == str(trace[f"{name}/outcome"]), f"{name}: outcome changed"
    finally:
        env.close()

