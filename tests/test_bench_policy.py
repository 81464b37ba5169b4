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


def test_a_row_over_training_seeds_takes_one_run_per_suite_seed_and_names_it(tmp_path):
    import shutil
    from pathlib import Path

    shipped = Path(__file__).parent.parent / "leaderboards/policies/ppo/nominal/seed0"
    for t in (3, 5):
        folder = tmp_path / f"seed{t}"
        folder.mkdir()
        for suffix in (".zip", ".json"):
            shutil.copyfile(shipped / f"Joint-v0{suffix}", folder / f"Joint-v0{suffix}")
    spec = PolicySpec(name="ppo", kind="sb3", training_seeds=(3, 5),
                      path=str(tmp_path / "seed{training_seed}" / "{env}.zip"))
    env = gym.make("nocgym/Joint-v0")
    for seed, trained in ((0, 3), (1, 5), (2, 3), (7, 5)):
        policy = spec.build(env, "nocgym/Joint-v0", seed)
        assert policy.identity["training_seed"] == trained
        assert policy.identity["file"] == str(tmp_path / f"seed{trained}" / "Joint-v0.zip")
    assert spec.applies_to("nocgym/Joint-v0")
    (tmp_path / "seed5" / "Joint-v0.zip").unlink()
    skipping = PolicySpec(name="ppo", kind="sb3", training_seeds=(3, 5), skip_missing=True,
                          path=str(tmp_path / "seed{training_seed}" / "{env}.zip"))
    assert not skipping.applies_to("nocgym/Joint-v0")  # a row is all of its runs or none
    with pytest.raises(ValueError, match="does not exist"):
        spec.build(env, "nocgym/Joint-v0", 1)


@pytest.mark.parametrize(
    "spec, match",
    [
        (dict(kind="sb3", path="p/{env}.zip", training_seeds=(0, 1)), "a path with"),
        (dict(kind="sb3", path="s{training_seed}/{env}.zip"), "needs training_seeds"),
        (dict(kind="zero", training_seeds=(0,)), "need kind 'sb3'"),
        (dict(kind="sb3", path="s{training_seed}.zip", training_seeds=(0, 0)), "repeat"),
        (dict(kind="sb3", path="s{training_seed}.zip", training_seeds=(-1,)), "integers >= 0"),
    ],
)
def test_training_seeds_that_cannot_name_their_files_are_refused(spec, match):
    with pytest.raises(ValueError, match=match):
        PolicySpec(name="ppo", **spec)
