"""Policy files: weights-only loading, refusals of altered or malformed files, action maps."""

import json
import os
import pickle
import shutil
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import nocgym
from nocgym.rl.artifact import (
    FORMAT,
    env_action_map,
    load_artifact,
    save_artifact,
    sha256_of,
    sidecar_of,
)
from nocgym.rl.wrappers import UnitActions

ENV = "nocgym/Hexrotor-Hover-v0"
SHIPPED = Path(__file__).parent.parent / "leaderboards" / "policies"


def _write(tmp: Path, env: gym.Env, name: str = "p") -> Path:
    """An untrained PPO policy file for ``env`` (in [-1, 1] actions), as train() writes it."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    wrapped = UnitActions(env)
    venv = VecNormalize(DummyVecEnv([lambda: wrapped]))
    venv.obs_rms.mean = np.linspace(-1, 1, env.observation_space.shape[0])
    venv.obs_rms.var = np.linspace(0.5, 2, env.observation_space.shape[0])
    kw = {"net_arch": [16, 16], "activation": "tanh", "log_std_init": -1.0}
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=16, seed=0, device="cpu",
                policy_kwargs={"net_arch": [16, 16], "activation_fn": torch.nn.Tanh,
                               "log_std_init": -1.0})
    meta = {"algo": "ppo", "env_id": ENV, "obs_shape": list(env.observation_space.shape),
            "action_shape": list(env.action_space.shape), "policy_kwargs": kw,
            "action_map": env_action_map(env)}
    path = tmp / f"{name}.zip"
    save_artifact(model, path, meta, venv)
    return path


@pytest.fixture
def policy(tmp_path):
    return _write(tmp_path, gym.make(ENV))


def _edit(path: Path, change) -> None:
    side = sidecar_of(path)
    meta = json.loads(side.read_text())
    meta = change(meta)
    side.write_text(json.dumps(meta))


def test_a_malicious_pth_is_refused_with_a_value_error_and_never_runs(policy, tmp_path):
    marker = tmp_path / "ran"

    class Payload:
        def __reduce__(self):
            return (os.system, (f"touch {marker}",))

    evil = tmp_path / "evil.zip"
    with zipfile.ZipFile(policy) as src, zipfile.ZipFile(evil, "w") as dst:
        for item in src.namelist():
            data = pickle.dumps(Payload(), protocol=2) if item == "policy.pth" else src.read(item)
            dst.writestr(item, data)
    shutil.copy(sidecar_of(policy), sidecar_of(evil))
    _edit(evil, lambda m: {**m, "zip_sha256": sha256_of(evil)})  # the attacker's own hash
    with pytest.raises(ValueError, match=r"refused .*evil\.zip.*never unpickles policy files"):
        load_artifact(evil, gym.make(ENV))
    assert not marker.exists()


def test_the_zip_hash_is_verified_and_a_mismatch_names_both(policy):
    expected = json.loads(sidecar_of(policy).read_text())["zip_sha256"]
    with zipfile.ZipFile(policy, "a") as z:
        z.writestr("extra.txt", "changed")
    with pytest.raises(ValueError) as e:
        load_artifact(policy, gym.make(ENV))
    assert sha256_of(policy) in str(e.value) and expected in str(e.value)


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda m: [m], "a sidecar is a JSON object, got list"),
        (lambda m: {k: v for k, v in m.items() if k != "obs_shape"}, "'obs_shape' is missing"),
        (lambda m: {k: v for k, v in m.items() if k != "zip_sha256"}, "'zip_sha256' is missing"),
        (lambda m: {**m, "policy_kwargs": {**m["policy_kwargs"], "ortho_init": False}},
         "'policy_kwargs.ortho_init' is unknown"),
        (lambda m: {**m, "policy_kwargs": {**m["policy_kwargs"], "net_arch": "64"}},
         "'policy_kwargs.net_arch' must be a list"),
        (lambda m: {**m, "policy_kwargs": {**m["policy_kwargs"], "activation": "gelu"}},
         "'policy_kwargs.activation' must be one of"),
        (lambda m: {**m, "policy_kwargs": "tanh"}, "'policy_kwargs' must be an object"),
        (lambda m: {**m, "obs_shape": [18.5]}, "'obs_shape' must be a non-empty list"),
        (lambda m: {**m, "algo": "dqn"}, "'algo' is 'dqn'"),
        (lambda m: {**m, "format": 7}, "'format' is 7"),
        (lambda m: {**m, "obs_normalization": {**m["obs_normalization"], "mean": [0.0]}},
         "'obs_normalization.mean' must be a list of 18 finite numbers"),
        (lambda m: {**m, "obs_normalization": {**m["obs_normalization"], "var": [-1.0] * 18}},
         "'obs_normalization.var' must be >= 0"),
        (lambda m: {**m, "action_map": {"kind": "magic"}}, "'action_map.kind' must be one of"),
        (lambda m: {**m, "action_map": {**m["action_map"], "low": m["action_map"]["high"]}},
         "'action_map.low' must be below"),
    ],
)
def test_a_malformed_sidecar_is_refused_naming_the_key(policy, change, match):
    _edit(policy, change)
    with pytest.raises(ValueError, match=match):
        load_artifact(policy, gym.make(ENV))


def test_weights_that_do_not_fit_the_sidecar_and_damaged_files_are_refused(policy, tmp_path):
    _edit(policy, lambda m: {**m, "policy_kwargs": {**m["policy_kwargs"], "net_arch": [8]}})
    with pytest.raises(ValueError, match="do not fit the network its sidecar describes"):
        load_artifact(policy, gym.make(ENV))
    sidecar_of(policy).write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        load_artifact(policy, gym.make(ENV))
    with pytest.raises(ValueError, match="observations"):
        load_artifact(_write(tmp_path, gym.make(ENV), "q"), gym.make("nocgym/Joint-v0"))


def test_a_zip_without_a_sidecar_needs_trust_and_the_message_names_what_exists(policy):
    sidecar_of(policy).unlink()
    with pytest.raises(ValueError) as e:
        load_artifact(policy, gym.make(ENV))
    assert "trust_pickle = true" in str(e.value) and "--trust-pickle" not in str(e.value)
    env = gym.make(ENV)
    action = load_artifact(policy, env, trust_pickle=True).predict(env.reset(seed=0)[0])
    assert action.shape == (6,) and env.action_space.contains(action)


def test_physical_and_normalized_envs_get_the_same_command_from_one_file(tmp_path):
    norm_env = gym.make(ENV)
    phys_env = gym.make(ENV, action_units="physical")
    for env in (norm_env, phys_env):  # trained on either kind of env
        path = _write(tmp_path, env, env.unwrapped.action_units)
        meta = json.loads(sidecar_of(path).read_text())
        assert meta["format"] == FORMAT
        assert meta["action_map"]["kind"] == ("normalized" if env is norm_env else "rescale")
        a = load_artifact(path, norm_env)
        b = load_artifact(path, phys_env)
        obs, _ = norm_env.reset(seed=1)
        scaling = norm_env.unwrapped.action_scaling
        u_norm = scaling.to_physical(a.predict(obs))
        u_phys = b.predict(obs).astype(np.float64)
        np.testing.assert_allclose(u_norm, u_phys, rtol=1e-5, atol=1e-4)
        assert norm_env.action_space.contains(a.predict(obs))
        assert phys_env.action_space.contains(b.predict(obs))


def test_unit_actions_passes_normalized_actions_and_rescales_physical_bounds():
    wrapped = UnitActions(gym.make(ENV))
    assert wrapped.identity
    a = np.full(6, 0.25, np.float32)
    assert wrapped.action(a) is a
    phys = UnitActions(gym.make(ENV, action_units="physical"))
    low, high = phys.env.action_space.low, phys.env.action_space.high
    np.testing.assert_allclose(phys.action(-np.ones(6)), low, rtol=1e-6)
    np.testing.assert_allclose(phys.action(np.ones(6)), high, rtol=1e-6)
    with pytest.raises(ValueError, match="Box action space"):
        UnitActions(gym.make("CartPole-v1"))


@pytest.mark.parametrize(
    "path", sorted(SHIPPED.glob("*/*/seed*/*.zip")), ids=lambda p: "-".join(p.parts[-4:])
)
def test_shipped_policies_load_and_act_within_the_env_bounds(path):
    meta = json.loads(sidecar_of(path).read_text())
    env = gym.make(meta["env_id"])
    artifact = load_artifact(path, env)
    obs, _ = env.reset(seed=0)
    for _ in range(3):
        action = artifact.predict(obs)
        assert env.action_space.contains(action)
        obs, *_ = env.step(action)
    assert meta["env_id"] in nocgym.ENVS


def _write_policy(tmp: Path, name: str, venv, use_sde: bool = False, **meta) -> tuple[Path, object]:
    """A PPO policy file on ``venv``'s observations, as train() writes it."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    venv = VecNormalize(venv)
    venv.obs_rms.mean = np.linspace(-1, 1, venv.observation_space.shape[0])
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=16, seed=0, device="cpu",
                use_sde=use_sde, policy_kwargs={"net_arch": [16], "activation_fn": torch.nn.Tanh,
                                                "log_std_init": -2.0})
    kw = {"net_arch": [16], "activation": "tanh", "log_std_init": -2.0}
    meta = {"algo": "ppo", "env_id": ENV, "obs_shape": list(venv.observation_space.shape),
            "action_shape": list(venv.action_space.shape),
            "policy_kwargs": kw | ({"use_sde": True} if use_sde else {}),
            "action_map": env_action_map(gym.make(ENV)), **meta}
    path = tmp / f"{name}.zip"
    save_artifact(model, path, meta, venv)
    return path, model


def _write_stacked(tmp: Path, env: gym.Env, n: int) -> tuple[Path, object]:
    """A gSDE PPO policy file on the last ``n`` observations."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    from nocgym.rl.wrappers import History

    return _write_policy(tmp, "stacked", DummyVecEnv([lambda: History(env, n)]), use_sde=True,
                         frame_stack=n)


def _network(path: Path, model):
    """The trained network's deterministic action for an observation of its training env."""
    stats = json.loads(sidecar_of(path).read_text())["obs_normalization"]
    mean, std = np.asarray(stats["mean"]), np.sqrt(np.asarray(stats["var"]) + stats["epsilon"])

    def act(seen: np.ndarray) -> np.ndarray:
        x = np.clip((seen - mean) / std, -10, 10).astype(np.float32)
        return model.predict(x, deterministic=True)[0]

    return act


def test_a_policy_on_an_observation_history_acts_as_in_training_and_forgets_it_on_reset(tmp_path):
    from nocgym.rl.wrappers import History

    path, model = _write_stacked(tmp_path, gym.make(ENV), 3)
    env = gym.make(ENV)
    artifact = load_artifact(path, env)
    assert artifact.frame_stack == 3
    venv = History(gym.make(ENV), 3)  # what the network saw in training
    network = _network(path, model)
    for episode in range(2):
        artifact.reset()
        obs, _ = env.reset(seed=episode)
        stacked, _ = venv.reset(seed=episode)
        for _ in range(5):
            want = network(stacked)
            got = artifact.predict(obs)
            np.testing.assert_allclose(got, np.clip(want, -1, 1), rtol=1e-5, atol=1e-6)
            obs, *_ = env.step(got)
            stacked, *_ = venv.step(got)


@pytest.mark.parametrize(
    "change, match",
    [
        (lambda m: {**m, "frame_stack": 0}, "'frame_stack' must be an integer in"),
        (lambda m: {**m, "frame_stack": True}, "'frame_stack' must be an integer in"),
        (lambda m: {**m, "frame_stack": 5}, "'frame_stack' does not divide obs_shape"),
        (lambda m: {**m, "policy_kwargs": {**m["policy_kwargs"], "use_sde": "yes"}},
         "'policy_kwargs.use_sde' must be true or false"),
        (lambda m: {**m, "policy_kwargs": {**m["policy_kwargs"], "use_sde": False}},
         "do not fit the network"),
    ],
)
def test_a_malformed_history_or_exploration_entry_is_refused(tmp_path, change, match):
    path, _ = _write_stacked(tmp_path, gym.make(ENV), 3)
    _edit(path, change)
    with pytest.raises(ValueError, match=match):
        load_artifact(path, gym.make(ENV))


def test_a_history_policy_refuses_an_env_with_other_observations(tmp_path):
    path, _ = _write_stacked(tmp_path, gym.make(ENV), 3)
    with pytest.raises(ValueError, match="observations"):
        load_artifact(path, gym.make("nocgym/Hexrotor-GoTo-v0"))


def test_shipped_policies_come_in_three_training_runs_that_each_passed_their_evaluation():
    runs = {}
    for path in SHIPPED.glob("*/*/seed*/*.zip"):
        algo, profile, _, name = path.parts[-4:]
        runs.setdefault((algo, profile, name), []).append(json.loads(sidecar_of(path).read_text()))
    assert runs, "no policies are shipped"
    for key, metas in runs.items():
        assert len(metas) >= 3, key
        for meta in metas:  # a finished budget, and its last evaluation on record
            assert meta["budget"]["timesteps_done"] >= meta["budget"]["timesteps"], key
            assert meta["final_eval"]["success_rate"] is not None, key


def _write_observed(tmp: Path) -> tuple[Path, object]:
    """A PPO policy file on the mocap observer's estimate."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    from nocgym.rl.wrappers import Observed

    venv = DummyVecEnv([lambda: Observed(gym.make(ENV), "mocap")])
    return _write_policy(tmp, "observed", venv, observer="mocap")


@pytest.mark.parametrize("units", ["normalized", "physical"])
def test_a_policy_on_the_mocap_observer_acts_as_in_training_in_either_action_units(
    tmp_path, units
):
    from nocgym.rl.wrappers import Observed

    path, model = _write_observed(tmp_path)
    env = gym.make(ENV, action_units=units)
    artifact = load_artifact(path, env)
    trained = Observed(gym.make(ENV), "mocap")  # what the network saw in training
    network, scaling = _network(path, model), env.unwrapped.action_scaling
    for episode in range(2):
        artifact.reset()
        obs, _ = env.reset(seed=episode)
        seen, _ = trained.reset(seed=episode)
        for _ in range(30):
            want = network(seen)
            got = artifact.predict(obs)
            np.testing.assert_allclose(scaling.to_physical(got),
                                       trained.unwrapped.action_scaling.to_physical(want),
                                       rtol=1e-4, atol=1e-3)
            obs, *_ = env.step(got)
            seen, *_ = trained.step(want)
        # the estimate moved: a velocity the frames do not hold
        assert np.any(seen[-18:-15] != 0.0)


def test_an_observer_policy_refuses_an_env_its_observer_cannot_read_and_unknown_observers(
    tmp_path,
):
    path, _ = _write_observed(tmp_path)
    with pytest.raises(ValueError, match="the mocap observer needs a motion-capture hexrotor"):
        load_artifact(path, gym.make("nocgym/Joint-v0"))
    _edit(path, lambda m: {**m, "observer": "lidar"})
    known = "\\['autopilot', 'heading', 'mocap'\\]"
    with pytest.raises(ValueError, match=f"'observer' is 'lidar'; known: {known}"):
        load_artifact(path, gym.make(ENV))


def test_the_heading_observer_turns_the_ballbot_errors_into_its_heading_frame():
    from nocgym.rl.wrappers import Observed

    env = Observed(gym.make("nocgym/Ballbot-GoTo-v0"), "heading")
    s = {b.name: b.slice for b in env.unwrapped.obs_layout}
    n = env.unwrapped.observation_space.shape[0]
    obs, _ = env.reset(seed=2)
    rng = np.random.default_rng(0)
    for _ in range(200):
        raw, seen = obs[:n], obs[n:]
        yaw, goal = raw[s["attitude"]][2], raw[s["goal"]]
        error = goal[:2] - raw[s["ball_position"]]
        c, si = np.cos(yaw), np.sin(yaw)
        np.testing.assert_allclose(seen[:2], [c * error[0] + si * error[1],
                                              -si * error[0] + c * error[1]], atol=1e-5)
        np.testing.assert_allclose(np.linalg.norm(seen[2:4]),
                                   np.linalg.norm(raw[s["ball_velocity"]]), atol=1e-5)
        np.testing.assert_allclose(seen[6:], [np.sin(goal[2] - yaw), np.cos(goal[2] - yaw)],
                                   atol=1e-5)
        obs, *_ = env.step(rng.uniform(-0.3, 0.3, 3).astype(np.float32))
    with pytest.raises(ValueError, match="the heading observer needs a ballbot env"):
        Observed(gym.make(ENV), "heading")


def test_a_policy_that_holds_its_commands_flies_as_trained_and_a_bad_repeat_is_refused(tmp_path):
    from stable_baselines3.common.vec_env import DummyVecEnv

    from nocgym.rl.artifact import normalized_map
    from nocgym.rl.wrappers import ActionRepeat, Observed

    def trained_env():  # what the network saw in training: a decision every 3 steps
        return ActionRepeat(Observed(gym.make(ENV), "autopilot"), 3)

    scaling = Observed(gym.make(ENV), "autopilot").observer.action_scaling
    path, model = _write_policy(tmp_path, "held", DummyVecEnv([trained_env]),
                                observer="autopilot", action_repeat=3,
                                action_map=normalized_map(scaling))
    env = gym.make(ENV)
    artifact = load_artifact(path, env)
    assert artifact.action_repeat == 3
    trained, network = trained_env(), _network(path, model)
    for episode in range(2):
        artifact.reset()
        obs, _ = env.reset(seed=episode)
        seen, _ = trained.reset(seed=episode)
        for _ in range(6):
            want, rewards = network(seen), 0.0
            for _ in range(3):  # the artifact asks the network once and holds its command
                obs, reward, *_ = env.step(artifact.predict(obs))
                rewards += reward
            seen, reward, *_ = trained.step(want)
            np.testing.assert_allclose(seen[: obs.size], obs, rtol=1e-5, atol=1e-6)
            assert reward == pytest.approx(rewards, rel=1e-6)
    for bad in (0, True, 101):
        _edit(path, lambda m, bad=bad: {**m, "action_repeat": bad})
        with pytest.raises(ValueError, match="'action_repeat' must be an integer in \\[1, 100\\]"):
            load_artifact(path, gym.make(ENV))
