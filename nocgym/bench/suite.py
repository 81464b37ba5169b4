"""Benchmark suites: env ids x profiles x policies x latency modes x seeds x episodes.

A suite is a TOML file::

    name = "leaderboard"                 # records are labelled with it
    envs = ["leaderboard"]               # env ids, or tags of the registrations
    exclude = ["quadruped"]              # optional: ids or tags to leave out
    profiles = ["ideal", "nominal", "harsh"]
    seeds = 10                           # 0..9, or a list such as [0, 4, 7]
    episodes = 1                         # episodes per seed
    latency = "none"                     # "none", "measured", seconds, or a list of them

    [[policies]]
    name = "reference"
    kind = "reference"                   # see nocgym.bench.policy for the kinds

    [[policies]]
    name = "ppo"
    kind = "sb3"
    path = "leaderboards/policies/ppo/nominal/seed{training_seed}/{env}.zip"
    training_seeds = [0, 1, 2]           # suite seed s runs training seed s % 3

    [[policies]]
    name = "mpc"
    kind = "class"
    target = "nocgym.controllers.mpc:MPCPolicy"
    envs = ["quadruped"]
    env_kwargs = { action_mode = "pd_ff" }   # gym.make options of this row's episodes

The name labels the records and names the default records file, so it is a plain file
name: letters, digits, ``.``, ``_`` and ``-``, starting with a letter or digit. A
policy's ``env_kwargs`` are keyword arguments of ``gym.make`` for its episodes (the
profile comes from ``profiles``); they are part of the row: recorded in every record
and shown beside the policy's name on the leaderboard.

Episode 0 of seed ``s`` resets the env (and the policy) with seed ``s``; a later
episode ``e`` with a seed drawn from ``SeedSequence((s, e))``, so every episode can run
on its own, anywhere, and be rerun bit for bit.
"""

from __future__ import annotations

import json
import math
import re
import tomllib
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from nocgym.bench.policy import PolicySpec

BUILTIN = Path(__file__).parent / "suites"
SUITE_KEYS = {
    "name",
    "description",
    "envs",
    "exclude",
    "profiles",
    "seeds",
    "episodes",
    "latency",
    "policies",
}
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")
MAX_SEED = 2**32 - 1  # what every random generator the envs use accepts
MAX_EPISODES = 1_000_000  # episodes in one suite: the task list stays small in memory
MAX_LATENCY = 10.0  # seconds of compute time: longer than any episode's control period


@dataclass(frozen=True)
class Task:
    """One episode to run: everything a worker needs, picklable."""

    suite: str
    env_id: str
    profile: str
    policy: PolicySpec
    latency: str | float
    seed: int
    episode: int

    @property
    def key(self) -> tuple:
        """What makes two records the same episode."""
        return key_of(
            self.env_id,
            self.profile,
            self.policy.name,
            self.latency,
            self.seed,
            self.episode,
            self.policy.env_kwargs,
        )

    @property
    def reset_seed(self) -> int:
        if self.episode == 0:
            return self.seed
        return int(np.random.SeedSequence((self.seed, self.episode)).generate_state(1)[0])


def env_options(env_kwargs: dict[str, Any] | None) -> str:
    """The env options of a row as one canonical string (``""`` for the env's defaults)."""
    return json.dumps(env_kwargs, sort_keys=True) if env_kwargs else ""


def key_of(
    env_id: str,
    profile: str,
    policy: str,
    latency: Any,
    seed: int,
    episode: int,
    env_kwargs: dict[str, Any] | None = None,
) -> tuple:
    return (env_id, profile, policy, str(latency), int(seed), int(episode), env_options(env_kwargs))


def record_key(record: dict[str, Any]) -> tuple:
    return key_of(
        record["env_id"],
        record["profile"],
        record["policy"]["name"],
        record["latency"],
        record["seed"],
        record["episode"],
        record.get("env_kwargs"),
    )


@dataclass(frozen=True)
class Suite:
    """A parsed, validated suite (see the module docstring for the file format)."""

    name: str
    envs: tuple[str, ...]
    profiles: tuple[str, ...]
    seeds: tuple[int, ...]
    episodes: int
    latencies: tuple[str | float, ...]
    policies: tuple[PolicySpec, ...]
    description: str = ""
    source: str = ""

    def trusting_pickles(self) -> Suite:
        """This suite with ``trust_pickle`` set on every ``sb3`` policy."""
        specs = tuple(
            replace(p, trust_pickle=True) if p.kind == "sb3" else p for p in self.policies
        )
        return replace(self, policies=specs)

    def tasks(self) -> list[Task]:
        """Every episode of the suite, in a fixed order."""
        out = []
        for env_id in self.envs:
            for profile in self.profiles:
                for policy in self.policies:
                    if not policy.applies_to(env_id):
                        continue
                    for latency in self.latencies:
                        for seed in self.seeds:
                            for episode in range(self.episodes):
                                out.append(
                                    Task(self.name, env_id, profile, policy, latency, seed, episode)
                                )
        return out


def _fail(where: str, message: str) -> ValueError:
    return ValueError(f"suite {where}: {message}")


def expand_env_ids(names: list[str]) -> tuple[str, ...]:
    """Env ids from ids and tags (``leaderboard`` stands for every id with that tag)."""
    import nocgym

    ids: list[str] = []
    for name in names:
        tagged = sorted(i for i, reg in nocgym.ENVS.items() if name in reg.tags)
        if name in nocgym.ENVS:
            ids.append(name)
        elif tagged:
            ids += tagged
        else:
            raise ValueError(f"unknown env id or tag {name!r}; known ids: {sorted(nocgym.ENVS)}")
    return tuple(dict.fromkeys(ids))


def _env_ids(names: Any, where: str) -> tuple[str, ...]:
    if isinstance(names, str):
        names = [names]
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise _fail(where, f"envs must be a list of env ids or tags, got {names!r}")
    try:
        return expand_env_ids(names)
    except ValueError as e:
        raise _fail(where, str(e)) from None


def _latency(value: Any, where: str) -> str | float:
    if value in ("none", "measured"):
        return value
    if (
        isinstance(value, int | float)
        and not isinstance(value, bool)
        and math.isfinite(value)
        and 0 <= value <= MAX_LATENCY
    ):
        return float(value)
    raise _fail(
        where,
        f"latency must be 'none', 'measured' or seconds in [0, {MAX_LATENCY:g}], got {value!r}",
    )


def _env_kwargs(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, dict) or not all(isinstance(k, str) and k for k in value):
        raise _fail(where, f"env_kwargs must be a table with string keys, got {value!r}")
    if "profile" in value:
        raise _fail(where, "env_kwargs must not set profile: the suite's profiles do")
    try:
        json.dumps(value, allow_nan=False)
    except (TypeError, ValueError):
        message = f"env_kwargs must hold TOML values (finite numbers), got {value!r}"
        raise _fail(where, message) from None
    return dict(value)


def _policy(table: Any, where: str, index: int) -> PolicySpec:
    if not isinstance(table, dict):
        raise _fail(where, f"policies[{index}] must be a table, got {table!r}")
    known = {f.name for f in fields(PolicySpec)}
    unknown = sorted(set(table) - known)
    if unknown:
        raise _fail(where, f"policies[{index}]: unknown key(s) {unknown}; known: {sorted(known)}")
    for key in ("name", "kind"):
        if not isinstance(table.get(key), str) or not table[key]:
            raise _fail(where, f"policies[{index}] needs a {key} (a string)")
    kw = dict(table)
    for key in ("kwargs", "estimator_kwargs"):
        if not isinstance(kw.get(key, {}), dict):
            raise _fail(where, f"policies[{index}].{key} must be a table")
    if kw.get("estimator_kwargs") and not kw.get("estimator"):
        raise _fail(where, f"policies[{index}]: estimator_kwargs without an estimator")
    if "env_kwargs" in kw:
        kw["env_kwargs"] = _env_kwargs(kw["env_kwargs"], f"{where}: policies[{index}]")
    if "envs" in kw:
        kw["envs"] = _env_ids(kw["envs"], where)
    for key in ("trust_pickle", "skip_missing"):
        if not isinstance(kw.get(key, False), bool):
            raise _fail(where, f"policies[{index}].{key} must be true or false")
    if "training_seeds" in kw:
        if not isinstance(kw["training_seeds"], list):
            raise _fail(where, f"policies[{index}].training_seeds must be a list of integers")
        kw["training_seeds"] = tuple(kw["training_seeds"])
    try:
        return PolicySpec(**kw)
    except (TypeError, ValueError) as e:
        raise _fail(where, str(e)) from None


def parse_suite(table: dict[str, Any], where: str = "<table>") -> Suite:
    """Validates a suite table; ``ValueError`` names the file and the bad key or value."""
    unknown = sorted(set(table) - SUITE_KEYS)
    if unknown:
        raise _fail(where, f"unknown key(s) {unknown}; known keys are {sorted(SUITE_KEYS)}")
    for key in ("name", "envs", "profiles", "seeds", "policies"):
        if key not in table:
            raise _fail(where, f"missing key {key!r}")
    name = table["name"]
    if not isinstance(name, str) or not NAME.fullmatch(name):
        raise _fail(
            where,
            f"name must be a file name of letters, digits, '.', '_' and '-' (at most 100, "
            f"starting with a letter or digit; it names the records file), got {name!r}",
        )
    description = table.get("description", "")
    if not isinstance(description, str):
        raise _fail(where, f"description must be a string, got {description!r}")
    profiles = table["profiles"]
    if isinstance(profiles, str):
        profiles = [profiles]
    if (
        not isinstance(profiles, list)
        or not profiles
        or not all(isinstance(p, str) for p in profiles)
    ):
        raise _fail(where, f"profiles must be a list of preset names, got {profiles!r}")
    if len(set(profiles)) != len(profiles):
        raise _fail(where, f"profiles {profiles} repeat a profile")
    seeds = table["seeds"]
    if isinstance(seeds, int) and not isinstance(seeds, bool) and 1 <= seeds <= MAX_EPISODES:
        seeds = list(range(seeds))
    if (
        not isinstance(seeds, list)
        or not seeds
        or not all(
            isinstance(s, int) and not isinstance(s, bool) and 0 <= s <= MAX_SEED for s in seeds
        )
    ):
        raise _fail(
            where,
            f"seeds must be a count in [1, {MAX_EPISODES}] or a list of seeds in "
            f"[0, {MAX_SEED}], got {seeds!r}",
        )
    if len(set(seeds)) != len(seeds):
        raise _fail(where, f"seeds {seeds} repeat a seed")
    episodes = table.get("episodes", 1)
    if (
        not isinstance(episodes, int)
        or isinstance(episodes, bool)
        or not 1 <= episodes <= MAX_EPISODES
    ):
        raise _fail(where, f"episodes must be an integer in [1, {MAX_EPISODES}], got {episodes!r}")
    latency = table.get("latency", "none")
    latencies = tuple(
        _latency(v, where) for v in (latency if isinstance(latency, list) else [latency])
    )
    if not latencies:
        raise _fail(where, "latency must not be an empty list")
    if len({str(v) for v in latencies}) != len(latencies):
        raise _fail(where, f"latency {list(latencies)} repeats a mode")
    policies = table["policies"]
    if not isinstance(policies, list) or not policies:
        raise _fail(where, "policies must be a non-empty array of [[policies]] tables")
    specs = tuple(_policy(p, where, i) for i, p in enumerate(policies))
    names = [p.name for p in specs]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise _fail(where, f"policy names must be unique; repeated: {repeated}")
    envs = _env_ids(table["envs"], where)
    if "exclude" in table:
        left_out = set(_env_ids(table["exclude"], where))
        envs = tuple(e for e in envs if e not in left_out)
        if not envs:
            raise _fail(where, "exclude leaves no env")
    per_env = len(profiles) * len(latencies) * len(seeds) * episodes
    total = per_env * sum(1 for e in envs for p in specs if not p.envs or e in p.envs)
    if total == 0:
        raise _fail(where, "no policy applies to any of the suite's envs")
    if total > MAX_EPISODES:
        raise _fail(where, f"{total:,} episodes; a suite holds at most {MAX_EPISODES:,}")
    return Suite(
        name=name,
        envs=envs,
        profiles=tuple(profiles),
        seeds=tuple(seeds),
        episodes=episodes,
        latencies=latencies,
        policies=specs,
        description=description,
        source=where,
    )


def load_suite(path: str | Path) -> Suite:
    """Reads a suite file; a bare name (``quick``) is one of the suites nocgym ships."""
    path = Path(path)
    if not path.exists() and path.suffix == "" and (BUILTIN / f"{path}.toml").exists():
        path = BUILTIN / f"{path}.toml"
    if not path.is_file():
        shipped = sorted(p.stem for p in BUILTIN.glob("*.toml"))
        raise ValueError(f"suite file {path} does not exist (shipped suites: {shipped})")
    try:
        table = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"suite {path}: not valid TOML: {e}") from None
    except UnicodeDecodeError as e:
        raise ValueError(f"suite {path}: not UTF-8 text ({e.reason} at byte {e.start})") from None
    return parse_suite(table, str(path))
