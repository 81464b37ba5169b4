"""Malformed records and suite files are refused with one clear line, not a traceback."""

import json
import math
import tomllib

import pytest
from bench_helpers import TINY

from nocgym.bench import parse_suite, read_records, run_suite
from nocgym.cli import main

ONE = """
name = "one"
envs = ["nocgym/Joint-v0"]
profiles = ["nominal"]
seeds = [0, 1]

[[policies]]
name = "zero"
kind = "zero"
"""
KEY_ONLY = {
    "env_id": "nocgym/Joint-v0",
    "profile": "nominal",
    "policy": {"name": "zero", "kind": "zero"},
    "latency": "none",
    "seed": 0,
    "episode": 0,
}


def table(text=TINY, **changes):
    t = tomllib.loads(text)
    t.update(changes)
    return t


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    """One whole record, as the runner writes it."""
    out = tmp_path_factory.mktemp("whole") / "one.jsonl"
    run_suite(parse_suite(table(ONE, seeds=[0]), "one"), out, workers=1, progress=False)
    (record,) = read_records(out)
    return record


@pytest.mark.parametrize(
    ("line", "message"),
    [
        (b"{}", r"line 2: not a whole episode record \(missing schema, suite, env_id"),
        (json.dumps(KEY_ONLY).encode(), r"line 2: not a whole episode record \(missing schema"),
        (b"[1, 2]", "line 2: a record must be a JSON object, got list"),
        (b'{"env_id": ', "line 2: not a JSON record"),
        (b'{"a": "\xff"}', "line 2: not a JSON record"),
    ],
)
def test_a_line_that_is_not_a_whole_record_names_the_file_and_line(tmp_path, whole, line, message):
    path = tmp_path / "r.jsonl"
    path.write_bytes(json.dumps(whole).encode() + b"\n" + line + b"\n")
    with pytest.raises(ValueError, match=f"{path}, {message}"):
        read_records(path)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"seed": "0"}, "seed must be an integer >= 0, got '0'"),
        ({"seed": True}, "seed must be an integer >= 0"),
        ({"episode": -1}, "episode must be an integer >= 0"),
        ({"is_success": "yes"}, "is_success must be true or false"),
        ({"return": "1.0"}, "return must be a number or null"),
        ({"policy": {"kind": "zero"}}, "policy must be a table with a non-empty string name"),
        ({"policy": "zero"}, "policy must be a table"),
        ({"latency": -1}, "latency must be 'none', 'measured' or seconds >= 0"),
        ({"schema": 99}, "schema must be an integer <= 1"),
        ({"outcome": []}, "outcome must be a table"),
        ({"measured": None}, "measured must be a table"),
        ({"error": 3}, "error must be a string or null"),
        ({"env_kwargs": [1]}, "env_kwargs must be a table"),
        ({"hardware": {"profile": "nominal"}}, "hardware must be a table with string profile"),
        ({"measured": {"compute_s": [1]}}, r"measured\.compute_s must be a table of numbers"),
        ({"measured": {"compute_s": {"p50": "1"}}}, r"measured\.compute_s must be a table"),
        ({"measured": {"lag": 3}}, r"measured\.lag must be a table of numbers"),
        ({"measured": {"policy_stats": [1]}}, r"measured\.policy_stats must be a table"),
        ({"lag": {"mean_physics_steps": "7"}}, "lag must be a table of numbers or null"),
        ({"outcome": {"tracking_rmse": "0.1"}}, r"outcome\.tracking_rmse must be a number"),
        ({"outcome": {"task_error_metric": "rmse"}}, r"outcome\.task_error_metric 'rmse' names no"),
        (
            {"outcome": {"rmse": "1", "task_error": 1.0, "task_error_metric": "rmse"}},
            r"outcome\.rmse must be a number",
        ),
    ],
)
def test_a_record_with_a_field_of_the_wrong_type_is_refused(tmp_path, whole, change, message):
    path = tmp_path / "r.jsonl"
    path.write_text(json.dumps(whole) + "\n" + json.dumps({**whole, **change}) + "\n")
    with pytest.raises(ValueError, match=f"line 2: {message}"):
        read_records(path)


def test_a_record_with_only_key_fields_is_not_counted_as_done(tmp_path, capsys):
    suite = tmp_path / "one.toml"
    suite.write_text(ONE)
    records = tmp_path / "out" / "records" / "one.jsonl"
    records.parent.mkdir(parents=True)
    records.write_text(json.dumps(KEY_ONLY) + "\n")
    before = records.read_bytes()
    assert main(["bench", str(suite), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"nocgym bench: {records}, line 1: not a whole episode record")
    assert err.count("\n") == 1 and "Traceback" not in err
    assert records.read_bytes() == before  # nothing ran, nothing was appended
    # The leaderboard refuses the file too, naming it and the line.
    assert main(["leaderboard", "--records", str(records.parent), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"nocgym leaderboard: {records}, line 1: not a whole episode record")
    assert err.count("\n") == 1
    assert not (tmp_path / "index.html").exists()


@pytest.mark.parametrize(
    "name", ["../escape", "../../escape", "a/b", "/abs", "a\\b", "", ".hidden", "x" * 101, "a b"]
)
def test_a_suite_name_that_is_not_a_plain_file_name_is_refused(name):
    with pytest.raises(ValueError, match="name must be a file name of letters, digits"):
        parse_suite(table(name=name), "s.toml")


def test_plain_suite_names_are_accepted():
    for name in ("quick", "leaderboard-mpc", "run_2.v1", "X" * 100):
        assert parse_suite(table(name=name), "s.toml").name == name


def test_bench_with_a_suite_name_that_climbs_out_writes_nothing(tmp_path, capsys):
    work = tmp_path / "work"
    work.mkdir()
    suite = work / "s.toml"
    suite.write_text(ONE.replace('name = "one"', 'name = "../../escape"'))
    assert main(["bench", str(suite), "--out", str(work / "out"), "--quiet"]) == 2
    assert "name must be a file name" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["s.toml", "work"]


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"latency": math.inf}, r"latency must be 'none', 'measured' or seconds in \[0, 10\]"),
        ({"latency": math.nan}, "latency must be"),
        ({"latency": -0.001}, "latency must be"),
        ({"latency": 11.0}, "latency must be"),
        ({"latency": []}, "latency must not be an empty list"),
        ({"latency": ["none", "none"]}, "repeats a mode"),
        ({"latency": [0.001, 1e-3]}, "repeats a mode"),
        ({"profiles": ["nominal", "nominal"]}, "repeat a profile"),
        ({"seeds": [2**32]}, r"seeds in \[0, 4294967295\]"),
        ({"seeds": 10**12}, r"seeds must be a count in \[1, 1000000\]"),
        ({"seeds": [True]}, "seeds must be"),
        ({"episodes": 10**12}, r"episodes must be an integer in \[1, 1000000\]"),
        ({"seeds": 1000, "episodes": 1000}, "episodes; a suite holds at most 1,000,000"),
        ({"description": 3}, "description must be a string"),
        ({"name": 3}, "name must be a file name"),
        (
            {"policies": [{"name": "a", "kind": "zero", "estimator_kwargs": {"k": 1}}]},
            "estimator_kwargs without an estimator",
        ),
        (
            {"policies": [{"name": "a", "kind": "zero", "envs": ["nocgym/Ballbot-Balance-v0"]}]},
            "no policy applies to any of the suite's envs",
        ),
        ({"policies": [{"name": "a", "kind": "zero", "env_kwargs": 3}]}, "env_kwargs must be a"),
        (
            {"policies": [{"name": "a", "kind": "zero", "env_kwargs": {"profile": "ideal"}}]},
            "env_kwargs must not set profile",
        ),
        (
            {"policies": [{"name": "a", "kind": "zero", "env_kwargs": {"k": math.nan}}]},
            "env_kwargs must hold TOML values",
        ),
        (
            {"policies": [{"name": "a", "kind": "zero", "env_kwargs": {1: "x"}}]},
            "env_kwargs must be a table with string keys",
        ),
        ({"policies": [{"name": "a", "kind": "zero", "trust_pickle": "yes"}]}, "true or false"),
        ({"policies": "zero"}, "policies must be a non-empty array"),
        ({"policies": ["zero"]}, r"policies\[0\] must be a table"),
        ({"envs": []}, "envs must be a list of env ids or tags"),
        ({"envs": [3]}, "envs must be a list"),
        ({"exclude": 3}, "envs must be a list"),
    ],
)
def test_more_malformed_suites_name_the_problem(change, message):
    with pytest.raises(ValueError, match=message):
        parse_suite(table(**change), "s.toml")


def test_bench_names_the_suite_option_for_a_zip_without_sidecar(tmp_path, capsys):
    """The refusal of an SB3 zip without sidecar names a setting that exists, and
    ``--trust-pickle`` is that setting on the command line."""
    (tmp_path / "Joint-v0.zip").write_bytes(b"not a zip")
    suite = tmp_path / "s.toml"
    suite.write_text(
        ONE + f'\n[[policies]]\nname = "ppo"\nkind = "sb3"\npath = "{tmp_path}/{{env}}.zip"\n'
    )
    assert main(["bench", str(suite), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "set trust_pickle = true on the policy in the suite file" in err
    assert err.count("\n") == 1
    # With the flag the zip is unpickled: this one is no zip, so SB3 cannot load it.
    argv = ["bench", str(suite), "--out", str(tmp_path / "out"), "--quiet", "--trust-pickle"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "cannot load" in err and "trust_pickle" not in err
    assert not (tmp_path / "out" / "records" / "one.jsonl").exists()


def test_unreadable_suites_records_and_outputs_are_one_line_errors(tmp_path, capsys):
    def error(argv):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err
        return err

    binary = tmp_path / "binary.toml"
    binary.write_bytes(b'name = "\xff"\n')
    assert f"suite {binary}: not UTF-8 text" in error(["bench", str(binary)])
    suite = tmp_path / "one.toml"
    suite.write_text(ONE)
    err = error(["bench", str(suite), "--records", str(tmp_path), "--quiet"])
    assert f"records file {tmp_path}: Is a directory" in err
    for workers in ("0", "2000"):
        err = error(["bench", str(suite), "--out", str(tmp_path), "--workers", workers])
        assert f"workers must be an integer in [1, 1024], got {workers}" in err
    (tmp_path / "a-file").write_text("")
    err = error(["bench", str(suite), "--out", str(tmp_path / "a-file"), "--quiet"])
    assert "a-file" in err


def test_malformed_training_curves_name_the_file(tmp_path, whole, capsys):
    records = tmp_path / "records"
    records.mkdir()
    (records / "one.jsonl").write_text(json.dumps(whole) + "\n")
    curves = tmp_path / "training" / "ppo"
    curves.mkdir(parents=True)
    curve = curves / "Joint-v0.json"
    argv = ["leaderboard", "--records", str(records), "--out", str(tmp_path / "out")]
    argv += ["--curves", str(tmp_path / "training")]
    for text, message in [
        ("{", "not a JSON file"),
        ('{"algo": "ppo", "env_id": "x", "timesteps": [1]}', "return_mean must be a list of 1"),
        ('{"algo": "ppo", "env_id": "x", "timesteps": 5}', "timesteps must be a list"),
        (
            '{"algo": 1, "env_id": "x", "timesteps": [1], "return_mean": [1], "return_std": [0]}',
            "algo must be a string",
        ),
    ]:
        curve.write_text(text)
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"nocgym leaderboard: training curve {curve}: {message}"), err
    curve.write_text('{"algo": "ppo", "env_id": "x"}')  # no evaluation yet: not drawn
    assert main(argv) == 0
    (tmp_path / "b-file").write_text("")
    argv[4] = str(tmp_path / "b-file")
    assert main(argv) == 2
    assert "b-file" in capsys.readouterr().err
