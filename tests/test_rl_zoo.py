"""rl-zoo3 hyperparameter files: generated from the TOML files, in rl-zoo3's schema,
and read by rl-zoo3's own training script (the ``zoo`` extra installs it).
"""

import inspect
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
import yaml

import nocgym
from nocgym.rl.hyperparams import ALGOS, load_hyperparams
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
        hp = load_hyperparams(algo, env_id)  # the training reward's weights go to gym.make
        assert entry["env_kwargs"] == {"profile": "nominal", **(hp.reward_weights or {})}
        observer, repeat = hp.observer, hp.repeat
        if observer is None and repeat == 1:
            assert entry["env_wrapper"] == "nocgym.rl.wrappers.UnitActions"
        else:  # the observer's estimate first, then the held actions, as nocgym train wraps
            assert entry["env_wrapper"] == [
                *([{"nocgym.rl.wrappers.Observed": {"observer": observer}}] if observer else []),
                "nocgym.rl.wrappers.UnitActions",
                *([{"nocgym.rl.wrappers.ActionRepeat": {"n": repeat}}] if repeat > 1 else []),
            ]


def test_rl_zoo3_builds_the_observed_env_that_nocgym_trains_on():
    from rl_zoo3.utils import get_wrapper_class

    from nocgym.rl.train import make_env

    env_id = "nocgym/Hexrotor-Hover-v0"
    entry = yaml.safe_load(zoo_file("ppo").read_text())[env_id]
    theirs = get_wrapper_class(entry)(gym.make(env_id))
    hp = load_hyperparams("ppo", env_id)
    ours = make_env(env_id, "nominal", observer=hp.observer, action_repeat=hp.action_repeat)
    assert hp.action_repeat > 1  # both hold each command that many control steps
    assert theirs.observation_space == ours.observation_space
    a, _ = theirs.reset(seed=1)
    b, _ = ours.reset(seed=1)
    np.testing.assert_array_equal(a, b)
    command = np.full(theirs.action_space.shape, 0.1, np.float32)
    (a, *_, info_a), (b, *_, info_b) = theirs.step(command), ours.step(command)
    np.testing.assert_array_equal(a, b)
    assert info_a["time"] == info_b["time"] == pytest.approx(hp.action_repeat * 0.01)


def test_rl_zoo3_trains_a_nocgym_env_from_the_shipped_file_and_the_result_loads(tmp_path):
    """The documented command, with a small budget and fewer env copies."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize

    from nocgym.rl.wrappers import UnitActions

    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", "nocgym/Joint-v0",
           "--gym-packages", "nocgym", "--conf-file", str(zoo_file("ppo")), "-n", "512",
           "--log-folder", str(tmp_path), "--eval-freq", "-1", "--seed", "0",
           "--hyperparams", "n_envs:2", "n_steps:128", "batch_size:64"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    (run,) = (tmp_path / "ppo").iterdir()
    # rl-zoo3 writes the settings it used as a pickled OrderedDict: our own file, just written
    used = dict(yaml.unsafe_load((run / "nocgym-Joint-v0" / "config.yml").read_text()))
    assert used["gamma"] == 0.995  # the env's own entry was read, not rl-zoo3's defaults
    assert used["env_wrapper"] == "nocgym.rl.wrappers.UnitActions"
    venv = make_vec_env(lambda: gym.make("nocgym/Joint-v0"), n_envs=1, wrapper_class=UnitActions)
    venv = VecNormalize.load(str(run / "nocgym-Joint-v0" / "vecnormalize.pkl"), venv)
    venv.training = False
    model = PPO.load(run / "nocgym-Joint-v0.zip", device="cpu")
    assert model.num_timesteps >= 512
    action, _ = model.predict(venv.reset(), deterministic=True)
    assert action.shape == (1, 1) and venv.action_space.contains(action[0])
