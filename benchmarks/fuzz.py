"""Property-based fuzzing of every env and of ``MPCPolicy`` (Hypothesis).

Four kinds of case, each drawn by Hypothesis with NaN, infinities, huge, tiny, negative
and wrong-shaped values mixed in:

- ``action``: one ``step`` of an env with a fuzzed action;
- ``profile``: an env built from its ``nominal`` profile with numeric leaves replaced,
  reset and stepped;
- ``kwargs``: an env built with fuzzed numeric constructor arguments, reset and stepped;
- ``mpc_obs``: ``MPCPolicy.act`` on a fuzzed observation, then on valid ones;
- ``mpc_cost``: an ``MPCPolicy`` built with fuzzed cost entries, then acting.

The property: a ``ValueError`` (refused input) or a finite result; never a hang
(a watchdog ends a case after ``TIMEOUT`` seconds), never NaN/inf out, never another
exception. After a refused or bad input, valid input must work again.

``python -m benchmarks.fuzz [--cases N]`` runs ``N`` cases in all (100,000 by default)
and writes ``benchmarks/results/fuzz.json``; ``tests/test_fuzz.py`` runs a bounded set.
"""

from __future__ import annotations

import argparse
import copy
import faulthandler
import functools
import math
import os
import sys
import time
from collections import Counter
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import gymnasium as gym
import hypothesis
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import nocgym
from nocgym.io import write_json_atomic

RESULTS = Path(__file__).parent / "results" / "fuzz.json"
TIMEOUT = 60.0  # s for one case: far beyond any legitimate construction or step
ENV_IDS = sorted(nocgym.ENVS)
# MPCPolicy's envs: one per model, with the quadruped in the action mode it plans for.
MPC_ENVS = {
    "nocgym/Joint-v0": {},
    "nocgym/Ballbot-Balance-v0": {},
    "nocgym/Hexrotor-Hover-v0": {},
    "nocgym/HyQ-Stand-v0": {"action_mode": "pd_ff"},
}
SPECIAL = [math.nan, math.inf, -math.inf, 1e300, -1e300, 1e-320, 0.0, -0.0, -1.0, 1e9, -1e9]


def numbers() -> st.SearchStrategy[float]:
    """Floats with the special values over-represented."""
    return st.one_of(
        st.sampled_from(SPECIAL),
        st.floats(allow_nan=True, allow_infinity=True),
        st.floats(-10.0, 10.0),
    )


def vectors(shape: tuple[int, ...]) -> st.SearchStrategy[np.ndarray]:
    """Arrays of ``shape`` (mostly) or of a wrong length, with fuzzed entries."""
    n = shape[0]
    good = hnp.arrays(np.float64, shape, elements=numbers())
    sane = hnp.arrays(np.float64, shape, elements=st.floats(-1.5, 1.5))
    wrong = st.integers(0, n + 3).filter(lambda k: k != n).flatmap(
        lambda k: hnp.arrays(np.float64, (k,), elements=st.floats(-1.0, 1.0))
    )
    return st.one_of(sane, good, wrong)


class Watchdog:
    """Ends the process (with a traceback) if a case runs past ``TIMEOUT``: a hang."""

    @contextmanager
    def case(self, seconds: float = TIMEOUT):
        faulthandler.dump_traceback_later(seconds, exit=True)
        try:
            yield
        finally:
            faulthandler.cancel_dump_traceback_later()


def check_finite(what: str, *values: Any) -> None:
    for v in values:
        if not np.all(np.isfinite(np.asarray(v, dtype=np.float64))):
            raise AssertionError(f"{what}: non-finite output {v!r}")


def step_once(env: gym.Env, action: np.ndarray, seed: int) -> str:
    """One fuzzed step; ``refused`` (ValueError) or ``ok`` with finite answers."""
    try:
        obs, reward, terminated, truncated, _ = env.step(action)
    except ValueError:
        return "refused"
    check_finite("step", obs, reward)
    if terminated or truncated:
        env.reset(seed=seed)
    return "ok"


def run_briefly(env: gym.Env, steps: int = 5) -> None:
    """Reset and a few nominal steps: must be finite."""
    obs, _ = env.reset(seed=0)
    check_finite("reset", obs)
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    for _ in range(steps):
        obs, reward, terminated, truncated, _ = env.step(zero)
        check_finite("step", obs, reward)
        if terminated or truncated:
            break


def built(make: Any) -> Any | None:
    """``make()``, or None when it refuses with a ValueError."""
    try:
        return make()
    except ValueError:
        return None


# -- profiles ---------------------------------------------------------------------------
@functools.cache
def nominal_table(robot: str) -> dict[str, Any]:
    """The robot's ``nominal`` profile with its ``extends`` chain merged, as a table."""
    from nocgym.sim.profile import _merge, load_presets

    tables = load_presets(robot).tables
    chain, name = [], "nominal"
    while name is not None:
        chain.append(tables[name])
        name = tables[name].get("extends")
    table: dict[str, Any] = {}
    for t in reversed(chain):
        table = _merge(table, t)
    table.pop("extends", None)
    table.pop("description", None)
    return table


def numeric_leaves(table: Any, path: tuple = ()) -> list[tuple]:
    if isinstance(table, dict):
        return [p for k, v in table.items() for p in numeric_leaves(v, (*path, k))]
    if isinstance(table, list):
        return [p for i, v in enumerate(table) for p in numeric_leaves(v, (*path, i))]
    if isinstance(table, int | float) and not isinstance(table, bool):
        return [path]
    return []


def with_leaf(table: Any, path: tuple, value: Any) -> Any:
    out = copy.deepcopy(table)
    node = out
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return out


@functools.cache
def robot_of(env_id: str) -> str:
    env = gym.make(env_id).unwrapped
    robot = env.robot
    env.close()
    return robot


# -- MPC ------------------------------------------------------------------------------
@functools.cache
def mpc_setup(env_id: str) -> tuple[gym.Env, Any, list[np.ndarray]]:
    """An env, its MPCPolicy and a few valid observations of one episode."""
    from nocgym.controllers.mpc import MPCPolicy

    env = gym.make(env_id, **MPC_ENVS[env_id])
    policy = MPCPolicy(env)
    obs, _ = env.reset(seed=0)
    policy.reset()
    valid = [obs]
    for _ in range(5):
        obs, *_ = env.step(policy.act(obs))
        valid.append(obs)
    return env, policy, valid


def mpc_act_after(policy: Any, bad: np.ndarray, valid: list[np.ndarray]) -> str:
    """A fuzzed observation, then valid ones: a ValueError or finite actions, recovering."""
    outcome = "ok"
    try:
        check_finite("mpc act", policy.act(bad))
    except ValueError:
        outcome = "refused"
    for obs in valid[-2:]:
        check_finite("mpc act after a bad observation", policy.act(obs))
    return outcome


COST_KEYS = ("Q", "R", "Q_lqr", "H")
SOLVER_KEYS = ("horizon", "dt", "predict_lag", "tolerance", "max_iterations", "substeps")


# -- the cases ------------------------------------------------------------------------
class Fuzzer:
    """Runs the cases of each kind and counts their verdicts."""

    def __init__(self) -> None:
        self.counts: Counter[str] = Counter()
        self.failures: list[str] = []
        self.dog = Watchdog()
        self._envs: dict[str, gym.Env] = {}

    def env(self, env_id: str) -> gym.Env:
        if env_id not in self._envs:
            env = gym.make(env_id)
            env.reset(seed=0)
            self._envs[env_id] = env
        return self._envs[env_id]

    def _settings(self, n: int) -> settings:
        return settings(
            max_examples=n,
            deadline=None,
            database=None,
            derandomize=False,
            suppress_health_check=list(HealthCheck),
        )

    def _record(self, kind: str, verdict: str) -> None:
        self.counts[f"{kind}:{verdict}"] += 1

    def actions(self, env_id: str, n: int) -> None:
        env = self.env(env_id)
        shape = env.action_space.shape

        @self._settings(n)
        @given(vectors(shape), st.integers(0, 2**16))
        def case(action: np.ndarray, seed: int) -> None:
            with self.dog.case():
                self._record("action", step_once(env, action, seed))

        case()

    def profiles(self, env_id: str, n: int) -> None:
        robot = robot_of(env_id)
        table = nominal_table(robot)
        leaves = numeric_leaves(table)
        if not leaves:
            return

        @self._settings(n)
        @given(st.lists(st.tuples(st.sampled_from(leaves), numbers()), min_size=1, max_size=3))
        def case(changes: list[tuple[tuple, float]]) -> None:
            profile = table
            for path, value in changes:
                profile = with_leaf(profile, path, value)
            with self.dog.case():
                env = built(lambda: gym.make(env_id, profile=profile))
                if env is None:
                    self._record("profile", "refused")
                    return
                run_briefly(env)
                env.close()
                self._record("profile", "ok")

        case()

    def kwargs(self, env_id: str, n: int) -> None:
        import inspect

        # The robot's arguments and its task's (which the env passes on).
        env = gym.make(env_id)
        owners = [type(env.unwrapped), *type(env.unwrapped.task).__mro__]
        env.close()
        params = sorted(
            {
                p.name
                for cls in owners
                if "__init__" in vars(cls)
                for p in inspect.signature(vars(cls)["__init__"]).parameters.values()
                if isinstance(p.default, float) and not isinstance(p.default, bool)
            }
        )
        if not params:
            return

        @self._settings(n)
        @given(st.sampled_from(params), numbers())
        def case(param: str, value: float) -> None:
            with self.dog.case():
                env = built(lambda: gym.make(env_id, **{param: value}))
                if env is None:
                    self._record("kwargs", "refused")
                    return
                run_briefly(env)
                env.close()
                self._record("kwargs", "ok")

        case()

    def mpc_observations(self, env_id: str, n: int) -> None:
        _, policy, valid = mpc_setup(env_id)
        size = valid[0].shape[0]

        @self._settings(n)
        @given(
            st.one_of(
                # a valid observation with a few entries replaced
                st.lists(st.tuples(st.integers(0, size - 1), numbers()), min_size=1, max_size=4),
                vectors((size,)),
            )
        )
        def case(bad: Any) -> None:
            if isinstance(bad, list):
                obs = valid[-1].astype(np.float64)
                for i, v in bad:
                    obs[i] = v
                bad = obs
            with self.dog.case():
                self._record("mpc_obs", mpc_act_after(policy, bad, valid))

        case()

    def mpc_costs(self, env_id: str, n: int) -> None:
        from nocgym.controllers.mpc import MPCPolicy

        env, policy, valid = mpc_setup(env_id)
        cost = policy.config["cost"]
        keys = [k for k in COST_KEYS if k in cost]

        @self._settings(n)
        @given(
            st.sampled_from(["cost", "solver"]),
            st.sampled_from(keys),
            st.sampled_from(SOLVER_KEYS),
            st.integers(0, 64),
            numbers(),
        )
        def case(section: str, key: str, solver_key: str, index: int, value: float) -> None:
            if section == "cost":
                entries = list(cost[key])
                entries[index % len(entries)] = value
                override = {"cost": {key: entries}}
            else:
                override = {"solver": {solver_key: value}}
            with self.dog.case():
                p = built(lambda: MPCPolicy(env, cost=override))
                if p is None:
                    self._record("mpc_cost", "refused")
                    return
                p.reset()
                for obs in valid[:3]:
                    check_finite("mpc act with a fuzzed cost", p.act(obs))
                self._record("mpc_cost", "ok")

        case()

    def run(self, budget: dict[str, int], progress: bool = False) -> None:
        """``budget``: cases per kind, spread over the ids of that kind."""
        plans = [
            ("action", ENV_IDS, self.actions),
            ("profile", ENV_IDS, self.profiles),
            ("kwargs", ENV_IDS, self.kwargs),
            ("mpc_obs", list(MPC_ENVS), self.mpc_observations),
            ("mpc_cost", list(MPC_ENVS), self.mpc_costs),
        ]
        for kind, ids, fn in plans:
            per_id = max(1, -(-budget.get(kind, 0) // len(ids)))  # rounded up
            if not budget.get(kind):
                continue
            for env_id in ids:
                if progress:
                    print(f"{kind:8s} {env_id} x{per_id}", file=sys.stderr, flush=True)
                try:
                    fn(env_id, per_id)
                except Exception as e:  # a falsified property: counted, reported
                    self.counts[f"{kind}:failed"] += 1
                    subs = getattr(e, "exceptions", [e])
                    for sub in subs:
                        notes = " | ".join(getattr(sub, "__notes__", []))
                        self.failures.append(
                            f"{kind} {env_id}: {type(sub).__name__}: {sub} [{notes}]"[:2000]
                        )


def budget_for(cases: int) -> dict[str, int]:
    """Most cases are steps (cheap); constructions and MPC solves get a fixed share."""
    return {
        "action": int(cases * 0.9),
        "profile": int(cases * 0.02),
        "kwargs": int(cases * 0.02),
        "mpc_obs": int(cases * 0.05),
        "mpc_cost": int(cases * 0.01),
    }


def main(quick: bool = False, cases: int = 100_000) -> bool:
    if quick:
        cases = min(cases, 2_000)
    fuzzer = Fuzzer()
    started = time.perf_counter()
    fuzzer.run(budget_for(cases), progress=True)
    wall = time.perf_counter() - started
    tried = sum(v for k, v in fuzzer.counts.items() if not k.endswith(":failed"))
    failed = sum(v for k, v in fuzzer.counts.items() if k.endswith(":failed"))
    result = {
        "benchmark": "fuzz",
        "cases": tried,
        "counts": dict(sorted(fuzzer.counts.items())),
        "falsified": failed,
        "failures": fuzzer.failures,
        "hangs": 0,  # a hang ends this process before it writes: no file means a hang
        "timeout_seconds": TIMEOUT,
        "wall_seconds": round(wall, 1),
        "load": list(os.getloadavg()),
        "targets": {"cases": 100_000, "falsified": 0},
        "passed": {"cases": tried >= 100_000, "falsified": failed == 0},
        "versions": {"nocgym": nocgym.__version__, "hypothesis": hypothesis.__version__},
    }
    write_json_atomic(RESULTS, result)
    print(f"fuzz: {tried} cases, {failed} falsified, {wall:.0f} s -> {RESULTS}")
    return failed == 0


if __name__ == "__main__":
    parser = argparse.ArgumentParser(prog="python -m benchmarks.fuzz", description=__doc__)
    parser.add_argument("--cases", type=int, default=100_000, help="cases in all")
    parser.add_argument("--quick", action="store_true", help="2,000 cases")
    args = parser.parse_args()
    raise SystemExit(0 if main(quick=args.quick, cases=args.cases) else 1)
