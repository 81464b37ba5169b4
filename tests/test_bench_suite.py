"""Bad suites, env ids and policy files are refused with a clear error before any episode."""

import tomllib
from pathlib import Path

import pytest
from bench_helpers import TINY

from nocgym.bench import load_suite, parse_suite, run_suite


def table(**changes):
    t = tomllib.loads(TINY)
    t.update(changes)
    return t


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"colour": "red"}, r"unknown key\(s\) \['colour'\]"),
        ({"envs": ["nocgym/Nope-v0"]}, "unknown env id or tag 'nocgym/Nope-v0'"),
        ({"seeds": 0}, r"seeds must be a count in \[1, "),
        ({"seeds": [1, 1]}, "repeat a seed"),
        ({"episodes": 1.5}, "episodes must be an integer"),
        ({"latency": "fast"}, "latency must be 'none', 'measured' or seconds"),
        ({"profiles": []}, "profiles must be a list"),
        ({"policies": [{"name": "a", "kind": "magic"}]}, "unknown kind 'magic'"),
        (
            {"policies": [{"name": "a", "kind": "zero"}, {"name": "a", "kind": "random"}]},
            r"repeated: \['a'\]",
        ),
        ({"policies": [{"name": "a", "kind": "sb3"}]}, "needs path"),
        ({"policies": [{"name": "a", "kind": "class"}]}, "needs target"),
        (
            {"policies": [{"name": "a", "kind": "zero", "speed": 3}]},
            r"unknown key\(s\) \['speed'\]",
        ),
        ({"policies": [{"kind": "zero"}]}, "needs a name"),
    ],
)
def test_malformed_suites_name_the_problem(change, message):
    with pytest.raises(ValueError, match=message):
        parse_suite(table(**change), "s.toml")


def test_a_missing_key_and_bad_toml_name_the_file(tmp_path):
    bad = table()
    del bad["policies"]
    with pytest.raises(ValueError, match=r"suite s\.toml: missing key 'policies'"):
        parse_suite(bad, "s.toml")
    path = tmp_path / "broken.toml"
    path.write_text("name = \n")
    with pytest.raises(ValueError, match=f"suite {path}: not valid TOML"):
        load_suite(path)
    with pytest.raises(ValueError, match=r"does not exist.*shipped suites.*quick"):
        load_suite(tmp_path / "absent.toml")


def test_the_shipped_suites_load_and_tags_expand_to_every_tagged_env():
    import nocgym

    quick = load_suite("quick")
    tagged = {i for i, r in nocgym.ENVS.items() if "leaderboard" in r.tags}
    # The first command shows MPC against learned policies across the hardware gap.
    assert set(quick.envs) <= tagged and set(quick.profiles) == {"ideal", "nominal", "harsh"}
    assert {p.name for p in quick.policies} == {"mpc", "ppo", "ppo-ideal", "reference", "zero"}
    board = load_suite("leaderboard")
    assert set(board.profiles) == {"ideal", "nominal", "harsh"} and len(board.seeds) >= 10
    assert {p.name for p in board.policies} >= {"reference", "ppo", "ppo-ideal", "zero"}
    # the hardware-gap matrix: each learned row spans three training runs
    assert all(len(p.training_seeds) >= 3 for p in board.policies if p.kind == "sb3")
    assert set(load_suite("leaderboard-mpc").profiles) == set(board.profiles)
    parts = [set(load_suite(n).envs) for n in ("leaderboard-quadruped", "leaderboard-fiducial")]
    assert set(board.envs).union(*parts) == tagged  # together, every leaderboard env
    assert sum(map(len, [board.envs, *parts])) == len(tagged)  # each in one suite
    assert load_suite("leaderboard-mpc").policies[0].kind == "class"
    # MPC with its compute time charged: asynchronous, measured, on every env with a model
    for name in ("leaderboard-mpc-async", "leaderboard-quadruped-mpc"):
        suite = load_suite(name)
        assert suite.latencies == ("measured",) and len(suite.seeds) >= 10, name
        assert all(p.kwargs.get("asynchronous") is True for p in suite.policies), name
    for name in ("leaderboard-mpc-async", "leaderboard-quadruped-mpc"):
        assert {p.kwargs["method"] for p in load_suite(name).policies} == {"ilqr", "gnms"}
    assert set(load_suite("leaderboard-quadruped-mpc").envs) == set(parts[0])
    # every env has its rows under harsh hardware, MPC included
    harsh = ("leaderboard", "leaderboard-mpc", "leaderboard-quadruped", "leaderboard-fiducial",
             "leaderboard-quadruped-mpc", "leaderboard-mpc-async")
    assert all("harsh" in load_suite(n).profiles for n in harsh)
    # the fiducial hover has its MPC row (behind the EKF), the localization task none
    rows = {(t.env_id, t.policy.name) for t in load_suite("leaderboard-fiducial").tasks()}
    assert ("nocgym/Hexrotor-FiducialHover-v0", "mpc") in rows
    assert ("nocgym/Fiducial-Localization-v0", "mpc") not in rows


def _refused_before_any_episode(suite_table, tmp_path, message):
    out = tmp_path / "r.jsonl"
    with pytest.raises(ValueError, match=message):
        run_suite(parse_suite(suite_table, "s.toml"), out, workers=1, progress=False)
    assert not out.exists()  # not one episode ran


def test_an_unloadable_policy_file_is_refused_before_any_episode(tmp_path):
    missing = {"name": "ppo", "kind": "sb3", "path": str(tmp_path / "{env}.zip")}
    _refused_before_any_episode(
        table(policies=[{"name": "zero", "kind": "zero"}, missing]),
        tmp_path,
        "policy 'ppo' on nocgym/Joint-v0: policy file .* does not exist",
    )
    (tmp_path / "Joint-v0.zip").write_bytes(b"not a zip")
    (tmp_path / "Joint-v0.json").write_text('{"format": 1}')
    _refused_before_any_episode(
        table(envs=["nocgym/Joint-v0"], policies=[missing]),
        tmp_path,
        r"policy 'ppo' on nocgym/Joint-v0: .*Joint-v0\.(zip|json)",  # the file it refuses
    )
    (tmp_path / "Joint-v0.json").unlink()
    _refused_before_any_episode(
        table(envs=["nocgym/Joint-v0"], policies=[missing]),
        tmp_path,
        "unpickling it, which runs any code",
    )


def test_unknown_profiles_and_classes_are_refused_before_any_episode(tmp_path):
    _refused_before_any_episode(
        table(profiles=["nominal", "lunar"]),
        tmp_path,
        "nocgym/Joint-v0 with profile 'lunar'.*unknown profile",
    )
    _refused_before_any_episode(
        table(policies=[{"name": "mpc", "kind": "class", "target": "nocgym.nope:MPC"}]),
        tmp_path,
        "cannot import 'nocgym.nope'",
    )
    _refused_before_any_episode(
        table(
            policies=[
                {
                    "name": "x",
                    "kind": "class",
                    "target": "bench_helpers:NaNPolicy",
                    "kwargs": {"gain": 2},
                }
            ]
        ),
        tmp_path,
        "unexpected keyword argument 'gain'",
    )


def test_a_skip_missing_row_leaves_out_the_envs_without_a_file(tmp_path):
    spec = {"name": "ppo", "kind": "sb3", "path": str(tmp_path / "{env}.zip"), "skip_missing": True}
    suite = parse_suite(table(policies=[{"name": "zero", "kind": "zero"}, spec]), "s.toml")
    assert {t.policy.name for t in suite.tasks()} == {"zero"}


def test_resuming_with_another_policy_file_is_refused(tmp_path):
    out = tmp_path / "r.jsonl"
    suite = parse_suite(table(envs=["nocgym/Joint-v0"], seeds=[0], episodes=1), "s.toml")
    run_suite(suite, out, workers=1, progress=False)
    lines = out.read_text().splitlines()
    changed = [line.replace('"kind": "zero"', '"kind": "random"') for line in lines]
    Path(out).write_text("\n".join(changed) + "\n")
    with pytest.raises(ValueError, match="write to a new records file"):
        run_suite(suite, out, workers=1, progress=False)


def test_exclude_leaves_out_ids_and_tags():
    suite = parse_suite(
        table(envs=["leaderboard"], exclude=["quadruped", "nocgym/Joint-v0"]), "s.toml"
    )
    assert "nocgym/Joint-v0" not in suite.envs and "nocgym/Ballbot-Balance-v0" in suite.envs
    assert not any("HyQ" in e or "ANYmal" in e for e in suite.envs)
    with pytest.raises(ValueError, match="exclude leaves no env"):
        parse_suite(table(envs=["nocgym/Joint-v0"], exclude=["paper6"]), "s.toml")


@pytest.mark.parametrize(
    "name", ["quick", "leaderboard-mpc", "leaderboard-mpc-async", "leaderboard-quadruped-mpc"]
)
def test_every_policy_of_the_shipped_mpc_suites_builds_on_each_of_its_envs(name):
    """An env newly tagged into a suite (a tag such as ``ballbot``) needs what the
    suite's policies need, here a published MPC cost: the preflight builds them all."""
    from nocgym.bench.runner import preflight

    suite = load_suite(name)
    built = preflight(suite)
    assert {env for env, _, _ in built} == {t.env_id for t in suite.tasks()}
