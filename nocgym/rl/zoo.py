"""rl-zoo3 hyperparameter files, generated from nocgym's own (``hyperparams/*.toml``).

``python -m nocgym.rl.zoo`` writes ``nocgym/rl/hyperparams/ppo.yml`` and ``sac.yml``
with an entry for every registered env id, so that rl-zoo3 trains nocgym envs with
nocgym's settings::

    python -m rl_zoo3.train --algo ppo --env nocgym/Joint-v0 --gym-packages nocgym \\
        --conf-file nocgym/rl/hyperparams/ppo.yml

Each entry holds rl-zoo3's keys (``n_timesteps``, ``n_envs``, ``policy``,
``normalize``, ``policy_kwargs``, ``env_wrapper``, ``env_kwargs`` with the training
profile) and the algorithm's own keyword arguments. ``env_wrapper`` is
``nocgym.rl.wrappers.UnitActions``, which leaves nocgym's ``[-1, 1]`` actions as they
are and rescales any other bounds, as ``nocgym train`` does; where ``frame_stack`` > 1 it
is followed by ``nocgym.rl.wrappers.History``, the same observation history, and where
an ``observer`` is set it is preceded by ``nocgym.rl.wrappers.Observed``. The files
are committed; a test checks that they equal what this module generates.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from nocgym.rl.hyperparams import ALGOS, FOLDER, load_hyperparams

ZOO_KEYS = (
    "n_timesteps",
    "n_envs",
    "policy",
    "normalize",
    "policy_kwargs",
    "env_wrapper",
    "env_kwargs",
)
ACTIVATION_FN = {"tanh": "nn.Tanh", "relu": "nn.ReLU", "elu": "nn.ELU"}
WRAPPER = "nocgym.rl.wrappers.UnitActions"
HISTORY = "nocgym.rl.wrappers.History"  # where frame_stack > 1, after UnitActions
OBSERVED = "nocgym.rl.wrappers.Observed"  # where an observer is set, before UnitActions
REPEAT = "nocgym.rl.wrappers.ActionRepeat"  # where action_repeat > 1, after UnitActions


def zoo_entry(algo: str, env_id: str, profile: str = "nominal") -> dict[str, Any]:
    """rl-zoo3's hyperparameters of ``algo`` on ``env_id`` (one YAML entry)."""
    hp = load_hyperparams(algo, env_id)
    kw = hp.policy_kwargs()
    arch = kw["net_arch"]
    policy_kwargs = (
        f"dict(net_arch={arch}, activation_fn={ACTIVATION_FN[kw['activation']]}, "
        f"log_std_init={kw['log_std_init']})"
    )
    wrappers: list[Any] = [WRAPPER]
    if hp.observer is not None:
        wrappers.insert(0, {OBSERVED: {"observer": hp.observer}})
    if hp.repeat > 1:
        wrappers.append({REPEAT: {"n": hp.action_repeat}})
    if hp.frame_stack > 1:
        wrappers.append({HISTORY: {"n": hp.frame_stack}})
    return {
        "n_timesteps": hp.timesteps,
        "n_envs": hp.n_envs,
        "policy": "MlpPolicy",
        # rl-zoo3 adds the algorithm's gamma to these VecNormalize keywords itself
        "normalize": {"norm_obs": hp.norm_obs, "norm_reward": hp.norm_reward},
        "policy_kwargs": policy_kwargs,
        "env_wrapper": WRAPPER if len(wrappers) == 1 else wrappers,
        "env_kwargs": {"profile": profile, **(hp.reward_weights or {})},
        **hp.algo_kwargs,
    }


def zoo_hyperparams(algo: str) -> dict[str, dict[str, Any]]:
    """Every registered env id's entry for ``algo``."""
    import nocgym

    return {env_id: zoo_entry(algo, env_id) for env_id in sorted(nocgym.ENVS)}


def zoo_text(algo: str) -> str:
    import yaml

    head = (
        f"# rl-zoo3 hyperparameters of {algo.upper()} for every nocgym env id, generated from\n"
        f"# nocgym/rl/hyperparams/{algo}.toml by `python -m nocgym.rl.zoo`: edit the TOML file,\n"
        f"# then regenerate. Train with:\n"
        f"#   python -m rl_zoo3.train --algo {algo} --env nocgym/Joint-v0 "
        f"--gym-packages nocgym \\\n"
        f"#       --conf-file nocgym/rl/hyperparams/{algo}.yml\n"
    )
    return head + yaml.safe_dump(zoo_hyperparams(algo), sort_keys=False, width=100)


def zoo_file(algo: str) -> Path:
    return FOLDER / f"{algo}.yml"


def write_zoo_files() -> list[Path]:
    from nocgym.io import write_text_atomic

    return [write_text_atomic(zoo_file(algo), zoo_text(algo)) for algo in ALGOS]


if __name__ == "__main__":
    for path in write_zoo_files():
        print(path)
    sys.exit(0)
