"""PipelinedPPO: rollouts in two halves that step in turn, as PPO's lockstep ones."""

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

import nocgym  # noqa: F401
from nocgym.rl.pipelined import PipelinedPPO
from nocgym.rl.vec import ShardedVecEnv
from nocgym.rl.wrappers import UnitActions

N_ENVS, N_STEPS = 8, 16


def _hexrotor():  # terminations and resets within 16 steps of a random policy
    return UnitActions(gym.make("nocgym/Hexrotor-Hover-v0", max_episode_steps=10))


def _collect(cls, venv, **kwargs):
    model = cls("MlpPolicy", venv, n_steps=N_STEPS, batch_size=32, seed=0, device="cpu", **kwargs)
    model._setup_learn(N_ENVS * N_STEPS, callback=None)
    from stable_baselines3.common.callbacks import CallbackList

    callback = CallbackList([])
    callback.init_callback(model)
    assert model.collect_rollouts(venv, callback, model.rollout_buffer, N_STEPS)
    return model


@pytest.mark.parametrize("use_sde", [False, True])
def test_every_pipelined_transition_is_the_lockstep_one_of_its_action(use_sde):
    import torch as th

    kwargs = {"use_sde": use_sde, "sde_sample_freq": 4} if use_sde else {}
    sharded = ShardedVecEnv([_hexrotor] * N_ENVS, 2, parts=2)
    replay = DummyVecEnv([_hexrotor] * N_ENVS)
    try:
        model = _collect(PipelinedPPO, sharded, **kwargs)
        buf = model.rollout_buffer
        assert buf.episode_starts[1:].any()  # copies were reset within the rollout
        assert sharded.stepping == () and model.num_timesteps == N_ENVS * N_STEPS
        # the same actions, stepped together in one process, give the same transitions
        replay.seed(0)
        assert np.array_equal(replay.reset(), buf.observations[0])
        low, high = model.action_space.low, model.action_space.high
        timeouts = 0
        for k in range(N_STEPS):
            obs, rews, dones, infos = replay.step(np.clip(buf.actions[k], low, high))
            for i in np.flatnonzero(dones):  # PPO's bootstrap of a copy cut by its time limit
                if infos[i]["TimeLimit.truncated"]:
                    terminal = model.policy.obs_to_tensor(infos[i]["terminal_observation"])[0]
                    with th.no_grad():
                        rews[i] += model.gamma * model.policy.predict_values(terminal).item()
                    timeouts += 1
            after = buf.observations[k + 1] if k + 1 < N_STEPS else model._last_obs
            starts = buf.episode_starts[k + 1] if k + 1 < N_STEPS else model._last_episode_starts
            assert np.array_equal(obs, after), k
            assert np.allclose(rews, buf.rewards[k], atol=1e-5), k
            assert np.array_equal(dones, starts), k
        assert timeouts > 0
        # values and log-probabilities are the policy's for the stored observations
        obs = th.as_tensor(buf.observations.reshape(N_ENVS * N_STEPS, -1))
        act = th.as_tensor(buf.actions.reshape(N_ENVS * N_STEPS, -1))
        with th.no_grad():
            values, log_prob, _ = model.policy.evaluate_actions(obs, act)
        assert np.allclose(values.numpy().ravel(), buf.values.ravel(), atol=1e-5)
        assert np.allclose(log_prob.numpy(), buf.log_probs.ravel(), atol=1e-4)
        if use_sde:  # each copy kept its own noise matrix: sampling it again gives its action
            with th.no_grad():
                again = model.policy.get_distribution(th.as_tensor(buf.observations[-1]))
                actions = again.get_actions()
            assert np.allclose(actions.numpy(), buf.actions[-1], atol=1e-5)
    finally:
        sharded.close()
        replay.close()


def test_pipelined_rollouts_normalize_each_half_with_vec_normalize():
    sharded = VecNormalize(ShardedVecEnv([_hexrotor] * N_ENVS, 2, parts=2))
    try:
        model = _collect(PipelinedPPO, sharded)
        # every observation of the rollout (and the reset) entered the statistics once
        assert sharded.obs_rms.count == pytest.approx(1e-4 + N_ENVS * (N_STEPS + 1))
        assert sharded.ret_rms.count == pytest.approx(1e-4 + N_ENVS * N_STEPS)
        raw = sharded.get_original_obs()
        assert np.allclose(sharded.normalize_obs(raw), model._last_obs, atol=0.2)
        assert np.abs(model.rollout_buffer.observations).max() <= 10.0  # clipped, normalized
    finally:
        sharded.close()


def test_a_callback_that_stops_the_rollout_leaves_no_step_out():
    from stable_baselines3.common.callbacks import BaseCallback

    class StopAt(BaseCallback):
        def _on_step(self) -> bool:
            return self.n_calls < 3

    sharded = ShardedVecEnv([_hexrotor] * N_ENVS, 2, parts=2)
    try:
        model = PipelinedPPO("MlpPolicy", sharded, n_steps=N_STEPS, batch_size=32, seed=0)
        model.learn(N_ENVS * N_STEPS, callback=StopAt())
        assert sharded.stepping == ()
        assert model.num_timesteps == 3 * N_ENVS
        sharded.get_attr("spec")  # the workers answer again
    finally:
        sharded.close()


def test_update_threads_must_be_positive():
    with pytest.raises(ValueError, match="update_threads must be >= 1"):
        PipelinedPPO("MlpPolicy", DummyVecEnv([_hexrotor]), update_threads=0)


def test_a_pipelined_policy_file_is_a_plain_ppo_file(tmp_path):
    from stable_baselines3 import PPO

    env = DummyVecEnv([_hexrotor])
    model = PipelinedPPO("MlpPolicy", env, n_steps=16, batch_size=16, update_threads=2, seed=0)
    model.learn(16)
    model.save(tmp_path / "m.zip")
    plain = PPO.load(tmp_path / "m.zip", device="cpu")
    obs = env.reset()
    expected, _ = model.predict(obs, deterministic=True)
    assert np.array_equal(plain.predict(obs, deterministic=True)[0], expected)
    again = PipelinedPPO.load(tmp_path / "m.zip", device="cpu")
    assert again.update_threads == 2
