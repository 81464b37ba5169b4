"""Trained SB3 policies as files: ``NAME.zip`` (SB3's own), ``NAME.json`` (how to run it)
and ``NAME.vecnormalize.pkl`` (SB3's ``VecNormalize`` statistics, for plain SB3).

SB3 zip files hold pickled Python objects (spaces, schedules) next to the network
weights, and unpickling a file runs whatever code it names. nocgym therefore loads its
policies without unpickling anything: the weights come from the zip's ``policy.pth``
read with ``torch.load(weights_only=True)``, and the network is rebuilt from the JSON
sidecar (algorithm, layer widths, activation), which also holds the observation
normalization and the action map the policy was trained with, and the zip's SHA-256,
checked before the zip is read. A zip without a sidecar (one trained elsewhere) is only
loaded, with SB3's unpickling ``load``, when the caller passes ``trust_pickle=True`` (in
a suite file: ``trust_pickle = true`` on the policy): do that only for files you trust.

In plain SB3 the same policy acts the same way (the pickle is then yours to trust)::

    venv = DummyVecEnv([lambda: gym.make("nocgym/Joint-v0")])  # meta["sb3_env_wrapper"]
    venv = VecNormalize.load("Joint-v0.vecnormalize.pkl", venv)
    venv.training, venv.norm_reward = False, False
    model = PPO.load("Joint-v0.zip")
    action, _ = model.predict(venv.reset(), deterministic=True)

Action maps (the sidecar's ``action_map``): ``{"kind": "normalized", low, high,
nominal}`` - the network acts in the env's own ``[-1, 1]`` around ``nominal`` (nocgym's
default action units); ``{"kind": "rescale", low, high}`` - the network's ``[-1, 1]``
was mapped linearly onto the physical bounds (``RescaleAction``; files of format 1,
trained before nocgym's actions were normalized, are read this way with the env's
actuator limits). Either way ``predict`` returns the action in the units of the env
the file is loaded for, physical or normalized.

A sidecar's ``observer`` (``nocgym.rl.wrappers.OBSERVERS``) names the onboard estimate the
network saw after each observation in training; ``predict`` runs the same observer on
the env the file is loaded for, from the episode's first observation (``reset``) on. An
observer that flies the robot (``autopilot``) also takes the network's actions, its own
commands in ``[-1, 1]`` (the sidecar's ``action_map`` says their units), and gives the
env's. A sidecar's ``action_repeat`` (default 1) is how many control steps each of the
network's actions was held in training (``nocgym.rl.wrappers.ActionRepeat``): ``predict``
asks the network every that many calls and holds its action in between, while the
observer, and an autopilot flying the held command, still run at every call.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
import pickle
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from nocgym.rl.wrappers import ObservationHistory

FORMAT = 2
FORMATS = (1, 2)
POLICY_KWARGS = {"net_arch": list, "activation": str, "log_std_init": float}
OPTIONAL_POLICY_KWARGS = {"use_sde": bool}  # gSDE exploration: another shape of log_std
MAX_FRAME_STACK = 64
MAX_REPEAT = 100
ACTIVATIONS = ("tanh", "relu", "elu")


def sha256_of(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def sidecar_of(path: Path) -> Path:
    return Path(path).with_suffix(".json")


def vecnormalize_of(path: Path) -> Path:
    """``NAME.zip`` -> ``NAME.vecnormalize.pkl`` (SB3's ``VecNormalize.save`` format)."""
    return Path(path).with_suffix(".vecnormalize.pkl")


@dataclass
class PolicyArtifact:
    """A loaded policy: ``predict(obs)`` gives an action in the env's own units."""

    path: Path
    meta: dict[str, Any]
    sha256: str
    policy: Any  # an SB3 BasePolicy
    obs_mean: np.ndarray | None
    obs_std: np.ndarray | None
    clip_obs: float
    to_env: Any  # network action in [-1, 1] -> the env's action
    frame_stack: int = 1  # the policy sees the last frame_stack observations
    observer: Any = None  # its estimate follows each observation (wrappers.OBSERVERS)
    action_repeat: int = 1  # the network decides every action_repeat steps

    def __post_init__(self) -> None:
        self._history: ObservationHistory | None = None
        self._started = False
        self._held: np.ndarray | None = None
        self._age = 0

    def reset(self) -> None:
        """Forgets the episode (observation history, observer): call it when one starts."""
        self._history = None
        self._started = False
        self._held, self._age = None, 0

    def predict(self, obs: np.ndarray) -> np.ndarray:
        """The action for ``obs``, the newest observation of the running episode."""
        x = np.asarray(obs, dtype=np.float32)
        if self.observer is not None:  # at every step: the estimate runs at the control rate
            seen = self.observer.observe(obs) if self._started else self.observer.start(obs)
            x = np.concatenate([x, seen])
        self._started = True
        if self._held is None or self._age >= self.action_repeat:
            self._held, self._age = self._decide(x), 0
        self._age += 1  # as trained (wrappers.ActionRepeat): the command is held
        action = self.to_env(self._held)
        if self.observer is not None:
            self.observer.sent(action)
        return action

    def _decide(self, x: np.ndarray) -> np.ndarray:
        """The network's action in [-1, 1] for the features ``x`` of this step."""
        if self.frame_stack > 1:
            if self._history is None:
                self._history = ObservationHistory(self.frame_stack, x.size)
                x = self._history.start(x)
            else:
                x = self._history.push(x)
        if self.obs_mean is not None:
            x = np.clip((x - self.obs_mean) / self.obs_std, -self.clip_obs, self.clip_obs)
        a, _ = self.policy.predict(x.astype(np.float32), deterministic=True)
        return np.clip(np.asarray(a, dtype=np.float32), -1.0, 1.0)


# -- the sidecar ----------------------------------------------------------------------
def _fail(side: Path, key: str, why: str) -> ValueError:
    return ValueError(f"{side}: {key!r} {why}")


def _number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _numbers(side: Path, key: str, v: Any, n: int) -> list[float]:
    if not (isinstance(v, list) and len(v) == n and all(_number(x) for x in v)):
        raise _fail(side, key, f"must be a list of {n} finite numbers")
    return v


def _shape(side: Path, key: str, v: Any) -> list[int]:
    if not (
        isinstance(v, list)
        and v
        and all(isinstance(x, int) and not isinstance(x, bool) and x > 0 for x in v)
    ):
        raise _fail(side, key, f"must be a non-empty list of positive integers, got {v!r}")
    return v


def validate_sidecar(meta: Any, side: Path) -> dict[str, Any]:
    """Checks a sidecar's content; raises ``ValueError`` naming the first bad key."""
    if not isinstance(meta, dict):
        raise ValueError(f"{side}: a sidecar is a JSON object, got {type(meta).__name__}")
    required = ("format", "algo", "obs_shape", "action_shape", "policy_kwargs", "zip_sha256")
    for key in required:
        if key not in meta:
            raise _fail(side, key, "is missing")
    if meta["format"] not in FORMATS or isinstance(meta["format"], bool):
        raise _fail(side, "format", f"is {meta['format']!r}; this nocgym reads {FORMATS}")
    if meta["algo"] not in ("ppo", "sac"):
        raise _fail(side, "algo", f"is {meta['algo']!r}; expected 'ppo' or 'sac'")
    if not isinstance(meta.get("env_id"), str | None):
        raise _fail(side, "env_id", "must be a string")
    obs_n = math.prod(_shape(side, "obs_shape", meta["obs_shape"]))
    act_n = math.prod(_shape(side, "action_shape", meta["action_shape"]))
    sha = meta["zip_sha256"]
    if not (isinstance(sha, str) and len(sha) == 64 and all(c in "0123456789abcdef" for c in sha)):
        raise _fail(side, "zip_sha256", "must be 64 lowercase hex digits")
    kw = meta["policy_kwargs"]
    if not isinstance(kw, dict):
        raise _fail(side, "policy_kwargs", "must be an object")
    known = {**POLICY_KWARGS, **OPTIONAL_POLICY_KWARGS}
    unknown = sorted(set(kw) - set(known))
    if unknown:
        raise _fail(side, f"policy_kwargs.{unknown[0]}", f"is unknown; known: {sorted(known)}")
    if not isinstance(kw.get("use_sde", False), bool):
        raise _fail(side, "policy_kwargs.use_sde", "must be true or false")
    stack = meta.get("frame_stack", 1)
    if isinstance(stack, bool) or not (isinstance(stack, int) and 1 <= stack <= MAX_FRAME_STACK):
        raise _fail(side, "frame_stack", f"must be an integer in [1, {MAX_FRAME_STACK}]")
    if obs_n % stack:
        raise _fail(side, "frame_stack", f"does not divide obs_shape {meta['obs_shape']}")
    repeat = meta.get("action_repeat", 1)
    if isinstance(repeat, bool) or not (isinstance(repeat, int) and 1 <= repeat <= MAX_REPEAT):
        raise _fail(side, "action_repeat", f"must be an integer in [1, {MAX_REPEAT}]")
    from nocgym.rl.wrappers import OBSERVERS

    if meta.get("observer") is not None and meta["observer"] not in OBSERVERS:
        raise _fail(side, "observer", f"is {meta['observer']!r}; known: {sorted(OBSERVERS)}")
    for key in POLICY_KWARGS:
        if key not in kw:
            raise _fail(side, f"policy_kwargs.{key}", "is missing")
    arch = kw["net_arch"]
    if not (
        isinstance(arch, list)
        and arch
        and all(isinstance(n, int) and not isinstance(n, bool) and 0 < n <= 4096 for n in arch)
    ):
        raise _fail(side, "policy_kwargs.net_arch", "must be a list of layer widths in [1, 4096]")
    if kw["activation"] not in ACTIVATIONS:
        raise _fail(side, "policy_kwargs.activation", f"must be one of {ACTIVATIONS}")
    if not _number(kw["log_std_init"]):
        raise _fail(side, "policy_kwargs.log_std_init", "must be a finite number")
    norm = meta.get("obs_normalization")
    if norm is not None:
        if not isinstance(norm, dict):
            raise _fail(side, "obs_normalization", "must be an object or null")
        for key in ("mean", "var", "epsilon", "clip"):
            if key not in norm:
                raise _fail(side, f"obs_normalization.{key}", "is missing")
        _numbers(side, "obs_normalization.mean", norm["mean"], obs_n)
        var = _numbers(side, "obs_normalization.var", norm["var"], obs_n)
        if min(var) < 0:
            raise _fail(side, "obs_normalization.var", "must be >= 0")
        for key in ("epsilon", "clip"):
            if not (_number(norm[key]) and norm[key] > 0):
                raise _fail(side, f"obs_normalization.{key}", "must be a positive number")
    amap = meta.get("action_map")
    if meta["format"] >= 2 or amap is not None:
        if not isinstance(amap, dict):
            raise _fail(side, "action_map", "must be an object")
        kinds = {"normalized": ("low", "high", "nominal"), "rescale": ("low", "high")}
        if amap.get("kind") not in kinds:
            raise _fail(side, "action_map.kind", f"must be one of {sorted(kinds)}")
        for key in kinds[amap["kind"]]:
            _numbers(side, f"action_map.{key}", amap.get(key), act_n)
        low, high = np.asarray(amap["low"]), np.asarray(amap["high"])
        if not np.all(low < high):
            raise _fail(side, "action_map.low", "must be below action_map.high")
        if amap["kind"] == "normalized":
            nominal = np.asarray(amap["nominal"])
            if not np.all((low < nominal) & (nominal < high)):
                raise _fail(side, "action_map.nominal", "must lie strictly inside [low, high]")
    return meta


def _check_env(meta: dict[str, Any], env: gym.Env, path: Path, observer: Any) -> None:
    obs_shape = tuple(env.observation_space.shape)
    if observer is not None:  # the observer's estimate follows each observation
        obs_shape = (math.prod(obs_shape) + observer.size,)
    stack = meta.get("frame_stack", 1)
    if stack > 1:  # the policy's input is that many of the env's observations
        obs_shape = (math.prod(obs_shape) * stack,)
    act_shape = tuple(env.action_space.shape)
    if hasattr(observer, "command"):  # the policy commands the observer's autopilot
        act_shape = (observer.commands,)
    if tuple(meta["obs_shape"]) != obs_shape or tuple(meta["action_shape"]) != act_shape:
        raise ValueError(
            f"{path} was trained on {meta.get('env_id')} with observations {meta['obs_shape']} "
            f"and actions {meta['action_shape']}; this env has {list(obs_shape)} and "
            f"{list(act_shape)}"
        )


# -- actions --------------------------------------------------------------------------
def env_action_map(env: gym.Env) -> dict[str, Any]:
    """The ``action_map`` of a policy that acts in ``[-1, 1]`` on ``env`` as trained.

    ``env`` is the training env before any [-1, 1] wrapper: a nocgym env in normalized
    units gives ``normalized``; an env with other bounds (which training wraps in
    ``UnitActions``) gives ``rescale`` onto those bounds.
    """
    from nocgym.rl.wrappers import unit_box

    scaling = getattr(env.unwrapped, "action_scaling", None)
    if unit_box(env.action_space):
        if scaling is None or not scaling.normalized:
            raise ValueError("an env with [-1, 1] actions needs its action_scaling")
        return normalized_map(scaling)
    return {
        "kind": "rescale",
        "low": np.asarray(env.action_space.low, dtype=np.float64).tolist(),
        "high": np.asarray(env.action_space.high, dtype=np.float64).tolist(),
    }


def normalized_map(scaling: Any) -> dict[str, Any]:
    """The ``action_map`` of actions normalized by ``scaling`` (an ``ActionScaling``)."""
    return {
        "kind": "normalized",
        "low": scaling.low.tolist(),
        "high": scaling.high.tolist(),
        "nominal": scaling.nominal.tolist(),
    }


def _to_env(amap: dict[str, Any] | None, env: gym.Env) -> Any:
    """The map from the network's ``[-1, 1]`` to ``env``'s action, as a function."""
    from nocgym.rl.wrappers import unit_box

    scaling = getattr(env.unwrapped, "action_scaling", None)
    dtype = env.action_space.dtype
    if amap is None:  # format 1: RescaleAction onto the actuator limits
        if scaling is not None:
            amap = {"kind": "rescale", "low": scaling.low, "high": scaling.high}
        else:
            amap = {"kind": "rescale", "low": env.action_space.low, "high": env.action_space.high}
    low = np.asarray(amap["low"], dtype=np.float64)
    high = np.asarray(amap["high"], dtype=np.float64)
    if amap["kind"] == "normalized":
        from nocgym.sim.actions import ActionScaling

        trained = ActionScaling(low, high, np.asarray(amap["nominal"], dtype=np.float64))
        same = (
            scaling is not None
            and scaling.normalized
            and unit_box(env.action_space)
            and all(
                np.allclose(getattr(scaling, k), getattr(trained, k), rtol=1e-9, atol=1e-12)
                for k in ("low", "high", "nominal")
            )
        )
        if same:
            return lambda a: a.astype(dtype)
        physical = trained.to_physical
    else:

        def physical(a: np.ndarray) -> np.ndarray:
            return low + (np.asarray(a, dtype=np.float64) + 1.0) * 0.5 * (high - low)

    if scaling is not None:
        return lambda a: scaling.to_env(physical(a)).astype(dtype)
    return lambda a: physical(a).astype(dtype)


# -- loading --------------------------------------------------------------------------
def _activation(name: str) -> Any:
    import torch.nn as nn

    return {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU}[name]


def _policy_class(algo: str) -> Any:
    if algo == "ppo":
        from stable_baselines3.common.policies import ActorCriticPolicy

        return ActorCriticPolicy
    from stable_baselines3.sac.policies import SACPolicy

    return SACPolicy


def _weights(path: Path) -> dict[str, Any]:
    import torch

    try:
        with zipfile.ZipFile(path) as z:
            data = z.read("policy.pth")
    except KeyError:
        raise ValueError(f"{path} has no policy.pth: not an SB3 policy file") from None
    except (zipfile.BadZipFile, OSError) as e:
        raise ValueError(f"{path} is not a readable zip: {e}") from None
    try:
        state = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as e:
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ValueError(
            f"refused {path}: its policy.pth holds objects other than tensors, which only "
            f"unpickling could build, and nocgym never unpickles policy files "
            f"(torch weights_only: {first})"
        ) from None
    except (RuntimeError, EOFError, OSError) as e:
        raise ValueError(f"{path}: policy.pth is not a torch weights file: {e}") from None
    if not isinstance(state, dict):
        raise ValueError(f"{path}: policy.pth holds {type(state).__name__}, not a state dict")
    return state


def load_artifact(path: str | Path, env: gym.Env, *, trust_pickle: bool = False) -> PolicyArtifact:
    """Loads the policy file ``path`` (a ``.zip``) for ``env``.

    With a sidecar ``.json`` nothing is unpickled: the sidecar is validated, the zip's
    SHA-256 compared with its ``zip_sha256``, and the weights read as tensors only.
    Without a sidecar, ``trust_pickle=True`` is required and SB3's ``load`` unpickles
    the zip. Raises ``ValueError`` with the reason when a file is missing, damaged,
    altered, malformed or made for other observation or action shapes.
    """
    path = Path(path)
    if path.suffix != ".zip":
        raise ValueError(f"{path}: a policy file is an SB3 .zip")
    if not path.is_file():
        raise ValueError(f"policy file {path} does not exist")
    digest = sha256_of(path)
    side = sidecar_of(path)
    if side.is_file():
        try:
            meta = json.loads(side.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise ValueError(f"{side}: not valid JSON: {e}") from None
        validate_sidecar(meta, side)
        if meta["zip_sha256"] != digest:
            raise ValueError(
                f"{path} does not match its sidecar: the zip's SHA-256 is {digest}, the "
                f"sidecar {side.name} expects {meta['zip_sha256']}; the file was altered or "
                f"replaced"
            )
        observer = None
        if meta.get("observer") is not None:
            from nocgym.rl.wrappers import make_observer

            observer = make_observer(meta["observer"], env)
        _check_env(meta, env, path, observer)
        state = _weights(path)
        kw = dict(meta["policy_kwargs"])
        kw["activation_fn"] = _activation(kw.pop("activation"))
        kw["log_std_init"] = float(kw["log_std_init"])
        obs_space = gym.spaces.Box(-np.inf, np.inf, tuple(meta["obs_shape"]), np.float32)
        act_space = gym.spaces.Box(-1.0, 1.0, tuple(meta["action_shape"]), np.float32)
        try:
            policy = _policy_class(meta["algo"])(obs_space, act_space, lambda _: 0.0, **kw)
            policy.load_state_dict(state)
        except (RuntimeError, TypeError, ValueError) as e:
            raise ValueError(
                f"{path}: the weights do not fit the network its sidecar describes: {e}"
            ) from None
        policy.set_training_mode(False)
        norm = meta.get("obs_normalization")
        mean = std = None
        if norm:
            mean = np.asarray(norm["mean"], dtype=np.float32)
            std = np.sqrt(np.asarray(norm["var"], dtype=np.float32) + norm["epsilon"])
        # an autopilot observer turns the network's commands into the env's actions
        to_env = getattr(observer, "command", None) or _to_env(meta.get("action_map"), env)
        clip = float((norm or {}).get("clip", 10.0))
        stack, repeat = meta.get("frame_stack", 1), meta.get("action_repeat", 1)
        return PolicyArtifact(
            path, meta, digest, policy, mean, std, clip, to_env, stack, observer, repeat
        )
    if not trust_pickle:
        raise ValueError(
            f"{path} has no {side.name} sidecar, so loading it means unpickling it, which runs "
            f"any code the file names; only for a file you trust, set trust_pickle = true on "
            f"the policy in the suite file (load_artifact(..., trust_pickle=True) in Python)"
        )
    from stable_baselines3 import PPO, SAC, TD3, A2C, DDPG  # noqa: I001
    from nocgym.rl.wrappers import unit_box

    errors = []
    for cls in (PPO, SAC, TD3, A2C, DDPG):
        try:
            model = cls.load(path, device="cpu")
            break
        except Exception as e:  # the zip names its class only inside the pickles
            errors.append(f"{cls.__name__}: {e}")
    else:
        raise ValueError(f"cannot load {path} with SB3: {'; '.join(errors)}")
    meta = {"algo": type(model).__name__.lower(), "env_id": None, "trusted_pickle": True}
    if unit_box(model.action_space) and not unit_box(env.action_space):
        to_env = _to_env(None, env)
    else:
        dtype = env.action_space.dtype
        low, high = env.action_space.low, env.action_space.high
        to_env = lambda a: np.clip(a, low, high).astype(dtype)  # noqa: E731
    return PolicyArtifact(path, meta, digest, model.policy, None, None, 10.0, to_env)


# -- saving ---------------------------------------------------------------------------
def save_artifact(model: Any, path: Path, meta: dict[str, Any], vec_normalize: Any) -> Path:
    """Writes ``path`` (SB3's zip), ``NAME.vecnormalize.pkl`` and the sidecar.

    The sidecar is written after the pickle of the statistics and the zip renamed into
    place last, so that a reader never finds a zip without its sidecar (which it would
    refuse to unpickle). Returns the sidecar's path.
    """
    from nocgym.io import write_json_atomic

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp.zip")
    model.save(tmp)
    norm = None
    if vec_normalize is not None:
        pkl = vecnormalize_of(path)
        tmp_pkl = pkl.with_name(f".{pkl.name}.tmp")
        vec_normalize.save(tmp_pkl)
        os.replace(tmp_pkl, pkl)
        if vec_normalize.norm_obs:
            rms = vec_normalize.obs_rms
            norm = {
                "mean": rms.mean.tolist(),
                "var": rms.var.tolist(),
                "epsilon": float(vec_normalize.epsilon),
                "clip": float(vec_normalize.clip_obs),
            }
    side = write_json_atomic(
        sidecar_of(path),
        {**meta, "format": FORMAT, "obs_normalization": norm, "zip_sha256": sha256_of(tmp)},
    )
    os.replace(tmp, path)
    return side
