"""One benchmark episode: the loop that times the policy, and the record it leaves.

This is what a worker runs, on the local pool or on a Ray node. Envs and policies are
built once per worker and kept for the next episodes of the same row (``build``).
"""

from __future__ import annotations

import functools
import hashlib
import os
import platform
import subprocess
import sys
import time
import traceback
from collections import OrderedDict
from importlib import metadata
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from nocgym.bench.policy import Policy, tell_latency
from nocgym.bench.records import SCHEMA
from nocgym.bench.suite import Task

KEY_PACKAGES = ("numpy", "scipy", "mujoco", "gymnasium", "torch", "stable-baselines3")
_CACHE: OrderedDict[tuple, tuple[gym.Env, Policy]] = OrderedDict()
_CACHE_SIZE = 4


def _git_commit(folder: Path) -> str | None:
    """The commit of a git checkout (with ``+dirty`` for uncommitted changes), else None."""
    try:
        head = subprocess.run(
            ["git", "rev-parse", "--short=12", "HEAD"],
            cwd=folder,
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no", "."],
            cwd=folder,
            capture_output=True,
            text=True,
            timeout=10,
        ).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    return head.strip() + ("+dirty" if dirty.strip() else "")


@functools.cache
def versions() -> dict[str, str | None]:
    """nocgym and its key dependencies, as installed where the episode ran."""
    import nocgym

    out: dict[str, str | None] = {
        "nocgym": nocgym.__version__,
        "nocgym_git": _git_commit(Path(nocgym.__file__).parent),
        "python": platform.python_version(),
    }
    for name in KEY_PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def hardware_of(env: gym.Env) -> dict[str, str]:
    """The resolved hardware profile: its name, description and a digest of every model."""
    profile = env.unwrapped.profile
    return {
        "profile": profile.name,
        "description": profile.description,
        "sha256": hashlib.sha256(repr(profile).encode()).hexdigest()[:16],
    }


def _row(task: Task) -> tuple:
    # the spec holds dicts (no hash); a row with training seeds has a policy per seed
    return (task.env_id, task.profile, repr(task.policy), task.policy.training_seed_for(task.seed))


def build(task: Task) -> tuple[gym.Env, Policy]:
    """The env and policy of ``task``'s row, from this worker's cache or new."""
    key = _row(task)
    if key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    env = task.policy.make_env(task.env_id, task.profile)
    policy = task.policy.build(env, task.env_id, task.seed)
    _CACHE[key] = (env, policy)
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)[1][0].close()
    return env, policy


def forget(task: Task) -> None:
    """Drops a row whose env or policy raised: its state is not to be trusted."""
    entry = _CACHE.pop(_row(task), None)
    if entry is not None:
        entry[0].close()


def _reason(e: BaseException) -> str:
    last = traceback.extract_tb(e.__traceback__)[-1:] if e.__traceback__ else []
    where = f" at {os.path.basename(last[0].filename)}:{last[0].lineno}" if last else ""
    return f"{type(e).__name__}: {e}{where}"


def run_episode(
    env: gym.Env, policy: Policy, seed: int, latency: str | float = "none"
) -> dict[str, Any]:
    """Runs one episode; returns what the record says about it (without identity fields).

    ``latency``: ``"none"`` applies each action at once; ``"measured"`` holds the previous
    command for the measured time of ``act`` (``RobotEnv.set_command_lag``); a number is
    a fixed compute time [s]. A policy with ``set_latency(latency)`` is told the mode
    first; if it returns True, the policy charges its compute time itself (an
    asynchronous MPC, whose plans take effect after their compute time) and no command
    is held. A policy that raises, or returns an action the env refuses, ends the
    episode as failed with the reason in ``error``.
    """
    unwrapped = env.unwrapped
    clock = time.perf_counter
    times: list[float] = []
    note = times.append
    lags: list[int] = []
    fixed = latency if isinstance(latency, float) else None
    measured = latency == "measured"
    ret, steps, terminated, truncated = 0.0, 0, False, False
    info: dict[str, Any] = {}
    error = failure = None
    started = clock()
    try:
        obs, info = env.reset(seed=seed)
    except Exception as e:
        error, failure = _reason(e), "env_error"
    else:
        try:
            if tell_latency(policy, latency):
                measured, fixed = False, None  # the policy delays its own plans
            policy.reset(seed)
        except Exception as e:
            error, failure = _reason(e), "policy_error"
    act, step = policy.act, env.step
    while error is None:
        try:
            t0 = clock()
            action = act(obs)
            t1 = clock()
        except Exception as e:
            error, failure = _reason(e), "policy_error"
            break
        note(t1 - t0)
        if measured or fixed is not None:
            lags.append(unwrapped.set_command_lag(t1 - t0 if measured else fixed))
        try:
            obs, reward, terminated, truncated, info = step(action)
        except ValueError as e:  # the env refused the action (shape, NaN): the policy's fault
            error, failure = _reason(e), "invalid_action"
            break
        except Exception as e:
            error, failure = _reason(e), "env_error"
            break
        ret += reward
        steps += 1
        if terminated or truncated:
            break
    wall = clock() - started
    outcome = info.get("outcome", {}) if error is None else {}
    if error is None and not outcome and (terminated or truncated):
        # An env without the outcome summary still says whether it succeeded.
        outcome = {k: info[k] for k in ("is_success", "failure") if k in info}
    sim_time = steps * unwrapped.dt
    t = np.asarray(times) if times else np.zeros(1)
    measured_part: dict[str, Any] = {
        "compute_s": {
            "mean": float(t.mean()),
            "p50": float(np.percentile(t, 50)),
            "p95": float(np.percentile(t, 95)),
            "max": float(t.max()),
            "total": float(t.sum()),
            "over_dt": int((t > unwrapped.dt).sum()),  # steps whose act took longer than dt
        },
        "wall_s": wall,
        "real_time_factor": sim_time / wall if wall > 0 else None,
    }
    stats = getattr(policy, "stats", None)
    if callable(stats) and stats():
        measured_part["policy_stats"] = stats()  # e.g. an MPC's solve times
    lag_part = None
    if lags:
        lag_part = {
            "mean_physics_steps": float(np.mean(lags)),
            "max_physics_steps": int(max(lags)),
            "physics_dt": unwrapped.physics_dt,
        }
        if measured:  # a measured lag depends on this machine's speed; a fixed one does not
            measured_part["lag"] = lag_part
    success = bool(outcome.get("is_success", False)) if error is None else False
    record = {
        "steps": steps,
        "sim_time": sim_time,
        "return": ret,
        "terminated": bool(terminated),
        "truncated": bool(truncated),
        "is_success": success,
        "failure": failure if error else str(outcome.get("failure", "" if success else "unknown")),
        "outcome": outcome,
        "error": error,
        "measured": measured_part,
    }
    if lag_part is not None and not measured:
        record["lag"] = lag_part
    return record


def run_task(task: Task) -> dict[str, Any]:
    """Runs ``task``'s episode in this worker; always returns a record."""
    torch = sys.modules.get("torch")
    if torch is not None and torch.get_num_threads() != 1:
        torch.set_num_threads(1)  # one episode per core: no thread oversubscription
    try:
        env, policy = build(task)
    except Exception as e:  # checked before the run, so this is rare (a node without a file)
        body = {
            "steps": 0,
            "sim_time": 0.0,
            "return": 0.0,
            "terminated": False,
            "truncated": False,
            "is_success": False,
            "failure": "build_error",
            "outcome": {},
            "error": _reason(e),
            "measured": {},
        }
        identity = {"name": task.policy.name, "kind": task.policy.kind}
    else:
        body = run_episode(env, policy, task.reset_seed, task.latency)
        identity = policy.identity
        body["hardware"] = hardware_of(env)
        if body["error"] is not None:
            forget(task)
    body["measured"]["worker"] = f"{platform.node()}:{os.getpid()}"
    return {
        "schema": SCHEMA,
        "suite": task.suite,
        "env_id": task.env_id,
        "profile": task.profile,
        "policy": identity,
        "env_kwargs": dict(task.policy.env_kwargs),
        "latency": task.latency,
        "seed": task.seed,
        "episode": task.episode,
        "reset_seed": task.reset_seed,
        **body,
        "versions": dict(versions()),
    }
