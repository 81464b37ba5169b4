"""The one interface every benchmarked policy has, and adapters onto it.

A ``Policy`` is bound to one env instance. The runner calls ``reset(seed)`` before
every episode and ``act(obs)`` once per control step, and measures how long ``act``
takes. Its ``identity`` (a JSON-able dict) goes into every record: kind, what was
loaded, and the file hash or class version that makes a row reproducible.

Adapters, each built by a ``PolicySpec`` of a suite file:

- ``zero``: the zero action, clipped to the action bounds;
- ``random``: uniform in the action bounds, from a generator seeded per episode;
- ``reference``: the env's registered classic controller (``Registration.reference``);
- ``class``: any ``module:Class`` with ``reset()`` and ``act(obs)``, built as
  ``Class.from_env(env, **kwargs)`` where it has ``from_env`` (nocgym's controllers and
  composed policies, which are built from a layout and a spec sheet), else as
  ``Class(env, **kwargs)``: MPC (``nocgym.controllers.mpc:MPCPolicy``), the reference
  controllers with other gains, and user controllers;
- ``sb3``: a Stable-Baselines3 policy file (``nocgym.rl.artifact``: loaded without
  unpickling when it has its JSON sidecar; otherwise only with ``trust_pickle``);
- an ``estimator`` (``module:Class`` built as ``Class(env, **estimator_kwargs)``, with
  ``reset()`` and ``update(obs) -> obs``) may sit in front of any of them: the
  controller then acts on what the estimator makes of the measurements.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np

KINDS = ("zero", "random", "reference", "class", "sb3")


@runtime_checkable
class Policy(Protocol):
    """What the runner needs of a policy."""

    identity: dict[str, Any]

    def reset(self, seed: int) -> None:
        """Forgets the last episode; ``seed`` seeds any randomness of the policy."""

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The action for observation ``obs``, in the env's action space."""


class ZeroPolicy:
    """The zero action (clipped into the bounds): a floor every controller must beat."""

    def __init__(self, env: gym.Env) -> None:
        space = env.action_space
        self._action = np.clip(np.zeros(space.shape), space.low, space.high)
        self.identity = {"kind": "zero"}

    def reset(self, seed: int) -> None:
        pass

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self._action.copy()


class RandomPolicy:
    """Uniform random actions in the bounds, reproducible per episode seed."""

    def __init__(self, env: gym.Env) -> None:
        self._low, self._high = env.action_space.low, env.action_space.high
        self._rng = np.random.default_rng(0)
        self.identity = {"kind": "random"}

    def reset(self, seed: int) -> None:
        self._rng = np.random.default_rng(seed)

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self._rng.uniform(self._low, self._high)


def import_object(target: str, what: str) -> Any:
    """``module:Name`` -> the object; ``ValueError`` naming what could not be found."""
    module, sep, name = target.partition(":")
    if not sep or not module or not name:
        raise ValueError(f"{what} must be 'module:Class', got {target!r}")
    try:
        mod = importlib.import_module(module)
    except ImportError as e:
        raise ValueError(f"{what} {target!r}: cannot import {module!r} ({e})") from None
    try:
        return getattr(mod, name)
    except AttributeError:
        raise ValueError(f"{what} {target!r}: module {module!r} has no {name!r}") from None


def _version_of(obj: Any) -> str | None:
    """The ``__version__`` of the top-level package an object's class comes from."""
    root = type(obj).__module__.split(".")[0]
    return getattr(importlib.import_module(root), "__version__", None)


def tell_latency(policy: Any, latency: str | float) -> bool:
    """Passes the runner's latency mode to ``policy.set_latency`` if it has one; True if
    the policy charges its compute time itself (an asynchronous MPC), so that the runner
    holds none of its commands."""
    own = getattr(policy, "set_latency", None)
    return bool(own(latency)) if callable(own) else False


class ControllerPolicy:
    """A controller object with ``reset()`` and ``act(obs)`` (reference, MPC, user)."""

    def __init__(self, controller: Any, identity: dict[str, Any]) -> None:
        for method in ("reset", "act"):
            if not callable(getattr(controller, method, None)):
                raise ValueError(f"{identity.get('class')} has no {method}() method")
        self.controller = controller
        self.identity = identity

    def reset(self, seed: int) -> None:
        self.controller.reset()

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.controller.act(obs)

    def set_latency(self, latency: str | float) -> bool:
        return tell_latency(self.controller, latency)

    def stats(self) -> dict[str, Any]:
        """The controller's own statistics (an MPC's solve times), if it keeps any."""
        get = getattr(self.controller, "stats", None)
        return dict(get()) if callable(get) else {}


class SB3Policy:
    """A trained SB3 policy file, acting deterministically."""

    def __init__(self, artifact: Any, identity: dict[str, Any]) -> None:
        self.artifact = artifact
        self.identity = identity

    def reset(self, seed: int) -> None:
        self.artifact.reset()  # its observation history, if it keeps one

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.artifact.predict(obs)


class EstimatedPolicy:
    """An estimator in front of a policy: ``policy.act(estimator.update(obs))``."""

    def __init__(self, estimator: Any, policy: Policy, identity: dict[str, Any]) -> None:
        self.estimator, self.policy, self.identity = estimator, policy, identity

    def reset(self, seed: int) -> None:
        self.estimator.reset()
        self.policy.reset(seed)

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.policy.act(self.estimator.update(obs))

    def set_latency(self, latency: str | float) -> bool:
        return tell_latency(self.policy, latency)

    def stats(self) -> dict[str, Any]:
        get = getattr(self.policy, "stats", None)
        return get() if callable(get) else {}


@dataclass(frozen=True)
class PolicySpec:
    """One policy row of a suite: how to build it for an env.

    name: the row's label on the leaderboard (unique in a suite).
    kind: one of ``KINDS``.
    target: ``module:Class`` for ``class``.
    path: policy file for ``sb3``; ``{env}`` is replaced by the env's name
        (``Joint-v0``), so one row can name a file per env.
    kwargs: keyword arguments of the ``class`` constructor (after the env).
    estimator, estimator_kwargs: optional ``module:Class`` in front of the policy.
    trust_pickle: allow an SB3 zip without sidecar (unpickles it; trusted files only).
    skip_missing: for ``sb3``, leave out the envs that have no file at ``path`` (a
        policy trained only for some envs) instead of refusing the suite.
    envs: the env ids this row applies to (empty: all of the suite's).
    env_kwargs: keyword arguments of ``gym.make`` for this row's episodes, such as
        ``{"action_mode": "pd_ff"}`` (not ``profile``: the suite's profiles set it).
    training_seeds: for ``sb3``, the training runs of one row: ``path`` holds
        ``{training_seed}``, and the episodes of suite seed ``s`` use training seed
        ``training_seeds[s % len(training_seeds)]``, so that the row's confidence
        intervals span training and evaluation seeds alike.
    """

    name: str
    kind: str
    target: str | None = None
    path: str | None = None
    kwargs: dict[str, Any] = field(default_factory=dict)
    estimator: str | None = None
    estimator_kwargs: dict[str, Any] = field(default_factory=dict)
    trust_pickle: bool = False
    skip_missing: bool = False
    envs: tuple[str, ...] = ()
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    training_seeds: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        where = f"policy {self.name!r}"
        seeds = self.training_seeds
        if not all(isinstance(t, int) and not isinstance(t, bool) and t >= 0 for t in seeds):
            raise ValueError(f"{where}: training_seeds must be integers >= 0, got {seeds!r}")
        if len(set(seeds)) != len(seeds):
            raise ValueError(f"{where}: training_seeds repeat a seed: {list(seeds)}")
        if seeds and (self.kind != "sb3" or "{training_seed}" not in (self.path or "")):
            raise ValueError(f"{where}: training_seeds need kind 'sb3' and a path with "
                             "{training_seed}")
        if not seeds and "{training_seed}" in (self.path or ""):
            raise ValueError(f"{where}: a path with {{training_seed}} needs training_seeds")
        if not isinstance(self.env_kwargs, dict) or not all(
            isinstance(k, str) for k in self.env_kwargs
        ):
            raise ValueError(f"{where}: env_kwargs must be a dict with str keys")
        if "profile" in self.env_kwargs:
            raise ValueError(f"{where}: env_kwargs must not set profile: the suite's profiles do")
        if self.kind not in KINDS:
            raise ValueError(f"{where}: unknown kind {self.kind!r}; use one of {KINDS}")
        if self.kind == "class" and not self.target:
            raise ValueError(f"{where}: kind 'class' needs target = 'module:Class'")
        if self.kind == "sb3" and not self.path:
            raise ValueError(f"{where}: kind 'sb3' needs path = 'file.zip'")
        if self.kind != "class" and (self.target or self.kwargs):
            raise ValueError(f"{where}: target and kwargs are for kind 'class' only")
        if self.kind != "sb3" and (self.path or self.skip_missing):
            raise ValueError(f"{where}: path and skip_missing are for kind 'sb3' only")

    def applies_to(self, env_id: str) -> bool:
        """Whether this row runs on ``env_id`` (its ``envs``, and its file if it skips)."""
        if self.envs and env_id not in self.envs:
            return False
        if not self.skip_missing:
            return True
        return all(self.file_for(env_id, t).is_file() for t in self.training_seeds or (None,))

    def training_seed_for(self, seed: int) -> int | None:
        """The training run whose policy acts in the episodes of suite seed ``seed``."""
        seeds = self.training_seeds
        return seeds[seed % len(seeds)] if seeds else None

    def make_env(self, env_id: str, profile: str) -> gym.Env:
        """``gym.make(env_id, profile=profile, **env_kwargs)``; ``ValueError`` if refused."""
        import nocgym  # noqa: F401  (registers the envs in a fresh worker)

        try:
            return gym.make(env_id, profile=profile, **self.env_kwargs)
        except (TypeError, ValueError) as e:  # an unknown or refused keyword of the env
            options = f" with env_kwargs {self.env_kwargs}" if self.env_kwargs else ""
            raise ValueError(
                f"{env_id} with profile {profile!r}{options}: {type(e).__name__}: {e}"
            ) from None

    def file_for(self, env_id: str, training_seed: int | None = None) -> Path:
        assert self.path is not None
        path = self.path.replace("{env}", env_id.split("/")[-1])
        return Path(path.replace("{training_seed}", str(training_seed)))

    def _construct(self, what: str, make: Any) -> Any:
        """``make()``, any exception turned into a ``ValueError`` that names the row."""
        try:
            return make()
        except Exception as e:  # a constructor may fail in any way; say which and why
            raise ValueError(
                f"policy {self.name!r}: {what} failed: {type(e).__name__}: {e}"
            ) from None

    def build(self, env: gym.Env, env_id: str, seed: int = 0) -> Policy:
        """The policy for ``env`` (an instance of ``env_id``) in the episodes of suite seed
        ``seed``; ``ValueError`` if it cannot be built."""
        import nocgym

        identity: dict[str, Any] = {"name": self.name, "kind": self.kind}
        if self.kind == "zero":
            policy: Policy = ZeroPolicy(env)
        elif self.kind == "random":
            policy = RandomPolicy(env)
        elif self.kind == "reference":
            reg = nocgym.ENVS[env_id]
            if reg.reference is None:
                raise ValueError(f"{env_id} registers no reference controller")
            controller = self._construct(reg.reference, lambda: reg.reference_policy(env))
            identity |= {"class": reg.reference, "version": nocgym.__version__}
            policy = ControllerPolicy(controller, identity)
        elif self.kind == "class":
            cls = import_object(self.target, f"policy {self.name!r} target")
            build = getattr(cls, "from_env", cls)
            call = f"{self.target}{'.from_env' if build is not cls else ''}(env, **kwargs)"
            controller = self._construct(call, lambda: build(env, **self.kwargs))
            identity |= {
                "class": self.target,
                "kwargs": dict(self.kwargs),
                "version": _version_of(controller),
            }
            policy = ControllerPolicy(controller, identity)
        else:
            from nocgym.rl.artifact import load_artifact

            training_seed = self.training_seed_for(seed)
            path = self.file_for(env_id, training_seed)
            artifact = load_artifact(path, env, trust_pickle=self.trust_pickle)
            budget = artifact.meta.get("budget", {})
            identity |= {
                "file": str(path),
                "sha256": artifact.sha256,
                "algo": artifact.meta.get("algo"),
                # env steps (a policy that holds its actions decides fewer times)
                "trained_steps": budget.get("control_steps", budget.get("timesteps_done")),
                "trained_seconds": budget.get("wall_seconds"),
            }
            if training_seed is not None:
                identity["training_seed"] = training_seed
            if artifact.meta.get("env_id") not in (None, env_id):
                raise ValueError(f"{path} was trained on {artifact.meta['env_id']}, not {env_id}")
            policy = SB3Policy(artifact, identity)
        policy.identity = {**identity, **policy.identity}
        if self.estimator:
            cls = import_object(self.estimator, f"policy {self.name!r} estimator")
            estimator = self._construct(
                f"{self.estimator}(env, **estimator_kwargs)",
                lambda: cls(env, **self.estimator_kwargs),
            )
            for method in ("reset", "update"):
                if not callable(getattr(estimator, method, None)):
                    raise ValueError(f"estimator {self.estimator} has no {method}() method")
            identity = {
                **policy.identity,
                "estimator": self.estimator,
                "estimator_kwargs": dict(self.estimator_kwargs),
            }
            policy = EstimatedPolicy(estimator, policy, identity)
        return policy
