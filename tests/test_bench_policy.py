"""The policy adapters: what each kind builds, acts and says about itself."""

import gymnasium as gym
import numpy as np
import pytest

import nocgym  # noqa: F401
from nocgym.bench import Policy, PolicySpec


def build(env_id, **spec):
    env = gym.make(env_id)
    return env, PolicySpec(name=spec.pop("name", "p"), **spec).build(env, env_id)


def test_zero_is_clipped_into_the_bounds_and_random_repeats_per_seed():
    _, zero = build("nocgym/Hexrotor-Hover-v0", kind="zero")
    assert isinstance(zero, Policy) and zero.identity == {"name": "p", "kind": "zero"}
    assert np.array_equal(zero.act(None), np.zeros(6))  # normalized: the hover speed
    _, rnd = build("nocgym/Joint-v0", kind="random")
    rnd.reset(3)
    a = [rnd.act(None) for _ in range(5)]
    rnd.reset(3)
    assert all(np.array_equal(x, rnd.act(None)) for x in a)
    assert all(-150 <= x[0] <= 150 for x in a)


def test_reference_builds_the_registered_controller():
    env, ref = build("nocgym/Joint-v0", kind="reference")
    assert ref.identity["class"] == "nocgym.controllers.pd:JointPD"
    obs, _ = env.reset(seed=0)
    target = obs[env.unwrapped.obs_layout["target"].start]
    force = env.unwrapped.action_scaling.to_physical(ref.act(obs))[0]
    assert force == pytest.approx(400.0 * target)  # at rest at x = 0


def test_an_estimator_sits_in_front_of_the_controller():
    _, p = build(
        "nocgym/Joint-v0",
        kind="class",
        target="bench_helpers:Echo",
        estimator="bench_helpers:Halver",
        estimator_kwargs={"factor": 0.25},
    )
    assert p.identity["estimator"] == "bench_helpers:Halver"
    assert p.identity["estimator_kwargs"] == {"factor": 0.25}
    obs = np.array([4.0, 1.0, 2.0, 3.0])
    p.reset(0)
    assert p.act(obs)[0] == 1.0 and p.estimator.calls == 1
    assert np.array_equal(p.policy.controller.seen[0], 0.25 * obs)
    assert p.stats() == {"calls": 1}


def test_controllers_without_the_interface_are_refused():
    with pytest.raises(ValueError, match="has no act"):
        build("nocgym/Joint-v0", kind="class", target="bench_helpers:NoAct")
    with pytest.raises(ValueError, match="estimator bench_helpers:Echo has no update"):
        build(
            "nocgym/Joint-v0",
            kind="class",
            target="bench_helpers:Echo",
            estimator="bench_helpers:Echo",
        )
    with pytest.raises(ValueError, match="must be 'module:Class'"):
        build("nocgym/Joint-v0", kind="class", target="bench_helpers.Echo")
    with pytest.raises(ValueError, match="has no 'Nope'"):
        build("nocgym/Joint-v0", kind="class", target="bench_helpers:Nope")
