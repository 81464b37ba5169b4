"""Per-env hyperparameter files of the SB3 baselines (``hyperparams/<algo>.toml``).

These TOML files are the one source of the baselines' settings: ``nocgym train`` reads
them, and the rl-zoo3 files beside them (``<algo>.yml``) are generated from them
(``nocgym.rl.zoo``).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

ALGOS = ("ppo", "sac")
FOLDER = Path(__file__).parent / "hyperparams"
ACTIVATIONS = ("tanh", "relu", "elu")

# Keys this package reads itself; every other key goes to the SB3 algorithm.
OWN_KEYS = {
    "timesteps": int,
    "n_envs": int,
    "checkpoint_freq": int,
    "eval_freq": int,
    "eval_episodes": int,
    "norm_obs": bool,
    "norm_reward": bool,
    "net_arch": list,
    "activation": str,
    "log_std_init": float,
    "frame_stack": int,
}
# Keys that may be left out: ``max_minutes`` caps one sitting's wall-clock time (a run
# stopped by it checkpoints and continues when the same command is given again);
# ``observer`` names the onboard estimate appended to the observation
# (``nocgym.rl.wrappers.OBSERVERS``); ``reward_weights`` sets the training env's reward
# weights (its ``*_weight`` and ``*_penalty`` arguments): the policy learns that reward,
# and is evaluated on the task's own reward and success criterion; ``action_repeat``
# holds each of the policy's actions for that many control steps (it decides at the
# control rate over it; the budget then counts its decisions, of that many steps each).
OPTIONAL_KEYS = {
    "max_minutes": float,
    "observer": str,
    "reward_weights": dict,
    "action_repeat": int,
}
ALGO_KEYS = {
    "ppo": {
        "n_steps",
        "batch_size",
        "n_epochs",
        "learning_rate",
        "gamma",
        "gae_lambda",
        "clip_range",
        "ent_coef",
        "vf_coef",
        "max_grad_norm",
        "target_kl",
        "use_sde",
        "sde_sample_freq",
    },
    "sac": {
        "learning_rate",
        "buffer_size",
        "learning_starts",
        "batch_size",
        "train_freq",
        "gradient_steps",
        "gamma",
        "tau",
        "ent_coef",
        "target_entropy",
    },
}


@dataclass(frozen=True)
class Hyperparams:
    """The settings of one (algorithm, env) training run."""

    algo: str
    env_id: str
    timesteps: int
    n_envs: int
    checkpoint_freq: int
    eval_freq: int
    eval_episodes: int
    norm_obs: bool
    norm_reward: bool
    net_arch: list[int]
    activation: str
    log_std_init: float
    frame_stack: int
    max_minutes: float | None = None
    observer: str | None = None
    reward_weights: dict[str, float] | None = None
    action_repeat: int | None = None
    algo_kwargs: dict[str, Any] = field(default_factory=dict)

    @property
    def repeat(self) -> int:
        """Control steps per decision: ``action_repeat``, 1 when unset.

        The stored key stays ``None`` when unset, so that it is left out of the identity
        of the runs trained before it existed.
        """
        return self.action_repeat or 1

    def policy_kwargs(self) -> dict[str, Any]:
        """The policy network in plain JSON form (the activation by name).

        ``use_sde`` (gSDE exploration, PPO only) is the algorithm's keyword when training
        and the policy's when a policy file is rebuilt: it shapes the saved ``log_std``.
        """
        kw = {
            "net_arch": list(self.net_arch),
            "activation": self.activation,
            "log_std_init": self.log_std_init,
        }
        if self.algo_kwargs.get("use_sde"):
            kw["use_sde"] = True
        return kw

    def as_dict(self) -> dict[str, Any]:
        return {
            **{k: getattr(self, k) for k in ("algo", "env_id", *OWN_KEYS, *OPTIONAL_KEYS)},
            **self.algo_kwargs,
        }

    def identity(self) -> dict[str, Any]:
        """The settings that make two runs the same run: all but the budget and its caps.

        A run may be continued with a larger ``timesteps``, another ``max_minutes``,
        ``checkpoint_freq`` or evaluation schedule; any other change is another run.
        """
        budget = ("timesteps", "max_minutes", "checkpoint_freq", "eval_freq", "eval_episodes")
        unset = {k for k in OPTIONAL_KEYS if getattr(self, k) is None}
        return {k: v for k, v in self.as_dict().items() if k not in budget and k not in unset}


def load_hyperparams(
    algo: str, env_id: str, overrides: dict[str, Any] | None = None, path: Path | None = None
) -> Hyperparams:
    """The hyperparameters of ``algo`` on ``env_id``: defaults, the env's table, overrides.

    Raises ``ValueError`` naming an unknown algorithm, key or a value of the wrong type.
    """
    if algo not in ALGOS:
        raise ValueError(f"unknown algorithm {algo!r}; use one of {ALGOS}")
    path = path or FOLDER / f"{algo}.toml"
    try:
        table = tomllib.loads(Path(path).read_text())
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{path}: not valid TOML: {e}") from None
    if "defaults" not in table:
        raise ValueError(f"{path}: needs a [defaults] table")
    merged: dict[str, Any] = {}
    known = set(OWN_KEYS) | set(OPTIONAL_KEYS) | ALGO_KEYS[algo]
    for where, part in (
        (f"{path} [defaults]", table["defaults"]),
        (f'{path} ["{env_id}"]', table.get(env_id, {})),
        ("overrides", overrides or {}),
    ):
        unknown = sorted(set(part) - known)
        if unknown:
            raise ValueError(f"{where}: unknown key(s) {unknown}; known keys are {sorted(known)}")
        merged.update(part)
    missing = sorted(set(OWN_KEYS) - set(merged))
    if missing:
        raise ValueError(f"{path}: missing key(s) {missing} in [defaults]")
    own = {}
    for key, kind in {**OWN_KEYS, **OPTIONAL_KEYS}.items():
        if key not in merged:
            continue
        value = merged.pop(key)
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
            raise ValueError(f"{algo} {env_id}: {key} must be {kind.__name__}, got {value!r}")
        own[key] = value
    if not np.isfinite(own["log_std_init"]):
        raise ValueError(f"{algo} {env_id}: log_std_init must be finite, got {own['log_std_init']}")
    if own["activation"] not in ACTIVATIONS:
        raise ValueError(f"{algo} {env_id}: activation must be one of {ACTIVATIONS}")
    if not all(isinstance(n, int) and n > 0 for n in own["net_arch"]):
        raise ValueError(f"{algo} {env_id}: net_arch must be a list of layer widths")
    positive = ("timesteps", "n_envs", "eval_freq", "eval_episodes", "checkpoint_freq")
    for key in (*positive, "frame_stack", "action_repeat"):
        if own.get(key, 1) < 1:
            raise ValueError(f"{algo} {env_id}: {key} must be >= 1, got {own[key]}")
    if "max_minutes" in own and not 0 < own["max_minutes"] < float("inf"):
        raise ValueError(
            f"{algo} {env_id}: max_minutes must be > 0 and finite, got {own['max_minutes']}"
        )
    if "observer" in own:
        from nocgym.rl.wrappers import OBSERVERS

        if own["observer"] not in OBSERVERS:
            raise ValueError(
                f"{algo} {env_id}: observer must be one of {sorted(OBSERVERS)}, "
                f"got {own['observer']!r}"
            )
    if "reward_weights" in own:
        own["reward_weights"] = _reward_weights(algo, env_id, own["reward_weights"])
    if "learning_rate" in merged:
        learning_rate(merged["learning_rate"], f"{algo} {env_id}: learning_rate")
    return Hyperparams(algo=algo, env_id=env_id, algo_kwargs=merged, **own)


def learning_rate(value: Any, where: str = "learning_rate") -> Any:
    """SB3's learning rate for a file's ``learning_rate``: a number, or ``"lin_<number>"``
    (rl-zoo3's notation) for a rate that falls linearly from it to 0 over the budget."""
    from stable_baselines3.common.utils import LinearSchedule

    start = value[4:] if isinstance(value, str) and value.startswith("lin_") else value
    try:
        rate = float(start)
    except (TypeError, ValueError):
        rate = math.nan
    if isinstance(start, bool) or not 0 < rate < math.inf:
        raise ValueError(f"{where} must be a number > 0 or 'lin_<number>', got {value!r}")
    return LinearSchedule(rate, 0.0, 1.0) if start is not value else rate


def _reward_weights(algo: str, env_id: str, weights: dict[str, Any]) -> dict[str, float]:
    """``weights`` checked: reward arguments only (the task and its success stay)."""
    import gymnasium as gym

    import nocgym  # noqa: F401  (registers the envs)

    where = f"{algo} {env_id}: reward_weights"
    out = {}
    for key, value in weights.items():
        if not key.endswith(("_weight", "_penalty")):
            raise ValueError(f"{where}: {key!r} is not a reward weight (*_weight, *_penalty)")
        if isinstance(value, bool) or not isinstance(value, int | float) or not value >= 0:
            raise ValueError(f"{where}: {key} must be a number >= 0, got {value!r}")
        out[key] = float(value)
    try:
        gym.make(env_id, **out).close()
    except TypeError as e:
        raise ValueError(f"{where}: {env_id} does not take them: {e}") from None
    return out
