"""rl-zoo3 hyperparameter files: generated from the TOML files, in rl-zoo3's schema.

rl-zoo3 itself is not installed (its pins conflict with the project's constraints), so
these tests check the files against the schema its ExperimentManager reads, and build
an SB3 model from one entry the way it does.
"""

import inspect

import gymnasium as gym
import pytest
import yaml

import nocgym
from nocgym.rl.hyperparams import ALGOS
from nocgym.rl.zoo import ZOO_KEYS, zoo_file, zoo_text


def _algo_class(algo):
    from stable_baselines3 import PPO, SAC

    return {"ppo": PPO, "sac": SAC}[algo]


@pytest.mark.parametrize("algo", ALGOS)
def test_the_committed_zoo_files_are_generated_from_the_toml_files(algo):
    assert zoo_file(algo).read_text() == zoo_text(algo), "run python -m nocgym.rl.zoo"


@pytest.mark.parametrize("algo", ALGOS)
def test_every_env_id_has_an_entry_with_only_keys_rl_zoo3_or_sb3_reads(algo):
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.sac.policies import SACPolicy
    from torch import nn  # rl-zoo3 evaluates policy_kwargs with torch.nn as nn

    table = yaml.safe_load(zoo_file(algo).read_text())
    assert set(table) == set(nocgym.ENVS)
    sb3_keys = set(inspect.signature(_algo_class(algo).__init__).parameters) - {"self", "env"}
    policy_keys = set(inspect.signature(
        (ActorCriticPolicy if algo == "ppo" else SACPolicy).__init__).parameters)
    for env_id, entry in table.items():
        assert set(entry) - set(ZOO_KEYS) <= sb3_keys, env_id
        assert isinstance(entry["n_timesteps"], int) and entry["n_timesteps"] > 0
        assert isinstance(entry["normalize"], dict) and set(entry["normalize"]) <= {
            "norm_obs", "norm_reward"}
        kwargs = eval(entry["policy_kwargs"], {"nn": nn})  # as rl-zoo3 does
        assert set(kwargs) <= policy_keys
        assert entry["env_kwargs"] == {"profile": "nominal"}
        assert entry["env_wrapper"] == "nocgym.rl.wrappers.UnitActions"


def test_an_entry_builds_and_trains_an_sb3_model_as_rl_zoo3_would():
    from importlib import import_module

    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize
    from torch import nn

    entry = dict(yaml.safe_load(zoo_file("ppo").read_text())["nocgym/Hexrotor-Hover-v0"])
    module, name = entry.pop("env_wrapper").rsplit(".", 1)
    wrapper = getattr(import_module(module), name)
    env_kwargs = entry.pop("env_kwargs")
    n_envs = entry.pop("n_envs")
    entry.pop("n_timesteps")
    normalize = {**entry.pop("normalize"), "gamma": entry["gamma"]}
    policy_kwargs = eval(entry.pop("policy_kwargs"), {"nn": nn})
    venv = VecNormalize(make_vec_env(lambda: gym.make("nocgym/Hexrotor-Hover-v0", **env_kwargs),
                                     n_envs=2, wrapper_class=wrapper), **normalize)
    assert n_envs >= 2
    entry.update(n_steps=32, batch_size=64)
    model = _algo_class("ppo")(env=venv, policy_kwargs=policy_kwargs, device="cpu", **entry)
    model.learn(64)
    assert model.num_timesteps >= 64
