"""PPO whose rollouts keep the env workers and the policy busy at the same time.

SB3's PPO steps every env copy in lockstep: the workers wait while the policy computes
the next actions, and the policy waits while the workers step. On two cores that idles
the workers for a third to a half of each rollout (and a worker woken from idle steps
slower for a while). ``PipelinedPPO`` splits the copies of a ``ShardedVecEnv`` of two
``parts`` into those two halves, each spread over every worker, and collects them in
turn: while the workers step one half, the policy acts on the other.

What changes against lockstep collection: ``VecNormalize``'s statistics are updated with
each half as it arrives (as if the env had that half's copies), so one half's
observations are normalized before the other half's of the same step enter the
statistics. The rollout buffer, the timeout bootstrap, gSDE's per-copy noise, the
callbacks and the updates are SB3's. With any other env it collects as PPO does.

The workers sleep while the policy is updated, so the update may use ``update_threads``
torch threads (one per core); the rollouts keep the process's own setting (one thread:
its cores are the workers').
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.utils import obs_as_tensor
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from nocgym.rl.vec import ShardedVecEnv


def _pipeline(env: VecEnv) -> tuple[VecNormalize | None, ShardedVecEnv] | None:
    """(the VecNormalize, if any, and the ShardedVecEnv of two parts) under ``env``."""
    norm = env if isinstance(env, VecNormalize) else None
    inner = norm.venv if norm is not None else env
    if not isinstance(inner, ShardedVecEnv) or len(inner.part_slices) != 2:
        return None
    if not isinstance(env.observation_space, spaces.Box):
        return None
    return norm, inner


def _normalize(norm: VecNormalize | None, sl: slice, obs, rewards, dones, infos) -> tuple:
    """``VecNormalize.step_wait`` for the copies ``sl`` alone."""
    if norm is None:
        return obs, rewards
    if norm.training and norm.norm_obs:
        norm.obs_rms.update(obs)
    normalized = norm.normalize_obs(obs)
    if norm.training:
        norm.returns[sl] = norm.returns[sl] * norm.gamma + rewards
        norm.ret_rms.update(norm.returns[sl])
    scaled = norm.normalize_reward(rewards)
    for idx in np.flatnonzero(dones):
        if "terminal_observation" in infos[idx]:
            infos[idx]["terminal_observation"] = norm.normalize_obs(
                infos[idx]["terminal_observation"]
            )
    norm.returns[sl][dones] = 0
    return normalized, scaled


class PipelinedPPO(PPO):
    """SB3's PPO, its rollouts collected in two halves that step in turn (module doc)."""

    def __init__(self, *args: Any, update_threads: int = 1, **kwargs: Any) -> None:
        if update_threads < 1:
            raise ValueError(f"update_threads must be >= 1, got {update_threads}")
        self.update_threads = update_threads
        super().__init__(*args, **kwargs)

    def train(self) -> None:
        threads = th.get_num_threads()
        th.set_num_threads(getattr(self, "update_threads", 1))
        try:
            super().train()
        finally:
            th.set_num_threads(threads)

    def _act(self, sl: slice, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray, Any, Any]:
        """The policy on the copies ``sl``: actions, the actions sent, values, log-probs."""
        dist = self.policy.action_dist
        full = getattr(dist, "exploration_matrices", None) if self.use_sde else None
        if full is not None:  # each copy keeps its own gSDE noise matrix
            dist.exploration_matrices = full[sl]
        try:
            with th.no_grad():
                actions, values, log_probs = self.policy(obs_as_tensor(obs, self.device))
        finally:
            if full is not None:
                dist.exploration_matrices = full
        actions = actions.cpu().numpy()
        sent = actions
        if isinstance(self.action_space, spaces.Box):
            if self.policy.squash_output:
                sent = self.policy.unscale_action(actions)
            else:
                sent = np.clip(actions, self.action_space.low, self.action_space.high)
        return actions, sent, values, log_probs

    def _bootstrap_timeouts(self, rewards: np.ndarray, dones: np.ndarray, infos: list) -> None:
        """As PPO: a copy cut by its time limit gets the value of its last observation."""
        for idx in np.flatnonzero(dones):
            info = infos[idx]
            if info.get("terminal_observation") is not None and info.get("TimeLimit.truncated"):
                terminal_obs = self.policy.obs_to_tensor(info["terminal_observation"])[0]
                with th.no_grad():
                    terminal_value = self.policy.predict_values(terminal_obs)[0]
                rewards[idx] += self.gamma * terminal_value

    def collect_rollouts(
        self,
        env: VecEnv,
        callback: BaseCallback,
        rollout_buffer: RolloutBuffer,
        n_rollout_steps: int,
    ) -> bool:
        pipe = _pipeline(env)
        if pipe is None:
            return super().collect_rollouts(env, callback, rollout_buffer, n_rollout_steps)
        norm, sharded = pipe
        assert self._last_obs is not None, "No previous observation was provided"
        self.policy.set_training_mode(False)
        rollout_buffer.reset()
        if self.use_sde:
            self.policy.reset_noise(env.num_envs)
        callback.on_rollout_start()
        halves = sharded.part_slices

        def resample(step: int) -> None:
            if self.use_sde and self.sde_sample_freq > 0 and step % self.sde_sample_freq == 0:
                self.policy.reset_noise(env.num_envs)

        resample(0)
        acted = [self._act(sl, self._last_obs[sl]) for sl in halves]
        for p, a in enumerate(acted):
            sharded.step_part_async(p, a[1])
        for step in range(n_rollout_steps):
            last = step + 1 == n_rollout_steps
            parts, following = [], []
            for p, sl in enumerate(halves):
                raw_obs, raw_rewards, dones, infos = sharded.step_part_wait(p)
                obs, rewards = _normalize(norm, sl, raw_obs, raw_rewards, dones, infos)
                self._bootstrap_timeouts(rewards, dones, infos)
                parts.append((obs, rewards, dones, infos, raw_obs, raw_rewards))
                if not last:  # this half steps on while the other one arrives
                    if p == 0:
                        resample(step + 1)
                    following.append(self._act(sl, obs))
                    sharded.step_part_async(p, following[-1][1])
            new_obs = np.concatenate([q[0] for q in parts])
            rewards = np.concatenate([q[1] for q in parts])
            dones = np.concatenate([q[2] for q in parts])
            infos = [i for q in parts for i in q[3]]
            actions = np.concatenate([a[0] for a in acted])
            clipped_actions = np.concatenate([a[1] for a in acted])
            values = th.cat([a[2] for a in acted])
            log_probs = th.cat([a[3] for a in acted])
            if norm is not None:  # what VecNormalize keeps of the last step
                norm.old_obs = np.concatenate([q[4] for q in parts])
                norm.old_reward = np.concatenate([q[5] for q in parts])
            self.num_timesteps += env.num_envs
            callback.update_locals(locals())
            if not callback.on_step():
                self._drain(norm, sharded, new_obs, dones)
                return False
            self._update_info_buffer(infos, dones)
            if isinstance(self.action_space, spaces.Discrete):
                actions = actions.reshape(-1, 1)
            rollout_buffer.add(
                self._last_obs,  # type: ignore[arg-type]
                actions,
                rewards,
                self._last_episode_starts,  # type: ignore[arg-type]
                values,
                log_probs,
            )
            self._last_obs = new_obs  # type: ignore[assignment]
            self._last_episode_starts = dones
            acted = following
        with th.no_grad():
            values = self.policy.predict_values(obs_as_tensor(new_obs, self.device))
        rollout_buffer.compute_returns_and_advantage(last_values=values, dones=dones)
        callback.update_locals(locals())
        callback.on_rollout_end()
        return True

    def _drain(
        self, norm: VecNormalize | None, sharded: ShardedVecEnv, obs: np.ndarray, dones: np.ndarray
    ) -> None:
        """A rollout stopped by a callback: take the steps still out (their transitions are
        dropped, as the rest of the rollout) so that the workers are free and the next
        rollout starts from every copy's latest observation."""
        self._last_obs, self._last_episode_starts = obs, dones
        for p in sharded.stepping:
            sl = sharded.part_slices[p]
            o, r, d, i = sharded.step_part_wait(p)
            o, _ = _normalize(norm, sl, o, r, d, i)
            self._last_obs[sl], self._last_episode_starts[sl] = o, d
