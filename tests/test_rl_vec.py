"""ShardedVecEnv: env copies spread over worker processes."""

import time

import gymnasium as gym
import numpy as np
import pytest

import nocgym  # noqa: F401
from nocgym.rl.vec import ShardedVecEnv


class _InterruptedOnce:
    """A worker's pipe whose first reply is interrupted before it is read (Ctrl-C, SIGTERM)."""

    def __init__(self, remote):
        self.remote, self.fired = remote, False

    def recv(self):
        if not self.fired:
            self.fired = True
            raise KeyboardInterrupt
        return self.remote.recv()

    def __getattr__(self, name):
        return getattr(self.remote, name)


def test_close_after_a_step_interrupted_between_two_replies_reads_only_what_is_owed():
    venv = ShardedVecEnv([lambda: gym.make("nocgym/Joint-v0")] * 4, 2)
    venv.reset()
    venv.step_async(np.zeros((4, 1), np.float32))
    venv.remotes[1] = _InterruptedOnce(venv.remotes[1])
    with pytest.raises(KeyboardInterrupt):
        venv.step_wait()  # worker 0's reply read, worker 1's still in its pipe
    start = time.perf_counter()
    venv.close()  # before: waited for a second reply from worker 0 that never comes
    assert time.perf_counter() - start < 5.0
    assert venv.closed and not any(p.is_alive() for p in venv.processes)


def _joints(n):
    return [lambda: gym.make("nocgym/Joint-v0")] * n


def test_parts_step_in_turn_as_a_dummy_vec_env_steps_them_together():
    from stable_baselines3.common.vec_env import DummyVecEnv

    n = 6
    sharded = ShardedVecEnv(_joints(n), 2, parts=2)
    dummy = DummyVecEnv(_joints(n))
    try:
        for v in (sharded, dummy):
            v.seed(3)
        assert np.array_equal(sharded.reset(), dummy.reset())
        assert sharded.part_slices == [slice(0, 3), slice(3, 6)]
        rng = np.random.default_rng(0)
        for _ in range(30):
            actions = rng.uniform(-1, 1, (n, 1)).astype(np.float32)
            sharded.step_part_async(0, actions[:3])
            sharded.step_part_async(1, actions[3:])
            assert sharded.stepping == (0, 1)
            with pytest.raises(RuntimeError, match="part 1 is not the next"):
                sharded.step_part_wait(1)
            with pytest.raises(RuntimeError, match="are stepping"):
                sharded.get_attr("spec")
            first = sharded.step_part_wait(0)
            second = sharded.step_part_wait(1)
            obs, rews, dones, _ = dummy.step(actions)
            assert np.array_equal(np.concatenate([first[0], second[0]]), obs)
            assert np.array_equal(np.concatenate([first[1], second[1]]), rews)
            assert np.array_equal(np.concatenate([first[2], second[2]]), dones)
        # the copies of each part live in both workers; answers come in the global order
        assert sharded.get_attr("np_random_seed") == dummy.get_attr("np_random_seed")
        with pytest.raises(ValueError, match="part 0 has 3 envs, got 2 actions"):
            sharded.step_part_async(0, np.zeros((2, 1), np.float32))
    finally:
        sharded.close()
        dummy.close()


def test_parts_must_fit_the_envs():
    with pytest.raises(ValueError, match="parts must be in"):
        ShardedVecEnv(_joints(2), 1, parts=3)
