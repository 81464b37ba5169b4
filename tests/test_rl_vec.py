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
