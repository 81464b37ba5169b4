"""Per-policy env options: passed to gym.make for that row, recorded, and part of the row."""

import tomllib

import pytest

from nocgym.bench import parse_suite, read_records, run_suite
from nocgym.bench.leaderboard import write_leaderboard
from nocgym.bench.metrics import aggregate, policy_label

SUITE = """
name = "options"
envs = ["nocgym/Joint-v0"]
profiles = ["nominal"]
seeds = [0, 1]

[[policies]]
name = "zero"
kind = "zero"

[[policies]]
name = "reference"
kind = "reference"

[[policies]]
name = "probe"
kind = "class"
target = "test_bench_env_options:Probe"

[[policies]]
name = "probe-physical"
kind = "class"
target = "test_bench_env_options:Probe"
env_kwargs = { action_units = "physical" }
"""


class Probe:
    """Holds the env's mid-range action; its statistics say what env it was given."""

    def __init__(self, env) -> None:
        space = env.action_space
        self.high = float(space.high[0])
        self.units = env.unwrapped.action_scaling.units
        self.action = (0.1 * space.high).astype(space.dtype)

    def reset(self) -> None:
        pass

    def act(self, obs):
        return self.action

    def stats(self):
        return {"action_high": self.high, "units": self.units}


@pytest.fixture(scope="module")
def records(tmp_path_factory):
    out = tmp_path_factory.mktemp("options") / "records" / "options.jsonl"
    run_suite(parse_suite(tomllib.loads(SUITE), "options.toml"), out, workers=1, progress=False)
    return out


def test_a_row_s_env_kwargs_reach_gym_make_and_every_record(records):
    rs = read_records(records)
    assert len(rs) == 8
    by_name = {}
    for r in rs:
        by_name.setdefault(r["policy"]["name"], []).append(r)
    for r in by_name["probe-physical"]:
        assert r["env_kwargs"] == {"action_units": "physical"}
        assert r["measured"]["policy_stats"] == {"action_high": 150.0, "units": "physical"}
    for r in by_name["probe"]:
        assert r["env_kwargs"] == {}
        assert r["measured"]["policy_stats"] == {"action_high": 1.0, "units": "normalized"}
    # 0.1 of the bounds is 15 N in physical units but 0.1 of the range around the nominal
    # command otherwise: two different episodes.
    assert by_name["probe"][0]["return"] != by_name["probe-physical"][0]["return"]


def test_env_options_are_part_of_the_row_on_the_leaderboard(records, tmp_path):
    rows = {r.policy: r for r in aggregate(read_records(records))}
    assert set(rows) == {"zero", "reference", "probe", "probe-physical [action_units=physical]"}
    assert rows["probe-physical [action_units=physical]"].env_kwargs == {"action_units": "physical"}
    # The same policy name with other env options is another row, not a duplicate.
    assert policy_label("mpc", {"b": 2, "a": "x"}) == "mpc [a=x, b=2]"
    assert policy_label("mpc", {}) == "mpc"
    write_leaderboard(records.parent, tmp_path, curves=None)
    md = (tmp_path / "README.md").read_text()
    assert "| probe-physical [action_units=physical] | nominal | none |" in md
    assert "probe-physical [action_units=physical]" in (tmp_path / "index.html").read_text()


def test_resuming_with_other_env_options_runs_them_as_new_episodes(records, tmp_path):
    table = tomllib.loads(SUITE)
    table["policies"] = [
        {"name": "zero", "kind": "zero", "env_kwargs": {"action_units": "physical"}}
    ]
    out = tmp_path / "r.jsonl"
    out.write_bytes(records.read_bytes())
    summary = run_suite(parse_suite(table, "s.toml"), out, workers=1, progress=False)
    assert (summary.skipped, summary.ran) == (0, 2)  # the default-options zero rows differ
    zero = [r["env_kwargs"] for r in read_records(out) if r["policy"]["name"] == "zero"]
    assert zero == [{}, {}, {"action_units": "physical"}, {"action_units": "physical"}]


def test_an_env_option_the_env_does_not_take_is_refused_before_any_episode(tmp_path):
    table = tomllib.loads(SUITE)
    table["policies"] = [{"name": "zero", "kind": "zero", "env_kwargs": {"colour": "red"}}]
    out = tmp_path / "r.jsonl"
    with pytest.raises(
        ValueError,
        match=r"nocgym/Joint-v0 with profile 'nominal' with env_kwargs \{'colour': 'red'\}: "
        "TypeError: .*unexpected keyword argument 'colour'",
    ):
        run_suite(parse_suite(table, "s.toml"), out, workers=1, progress=False)
    assert not out.exists()
    table["policies"] = [{"name": "zero", "kind": "zero", "env_kwargs": {"action_units": "km"}}]
    with pytest.raises(ValueError, match="action_units"):
        run_suite(parse_suite(table, "s.toml"), out, workers=1, progress=False)
