"""A vectorized env whose copies are spread over a few worker processes.

SB3's ``SubprocVecEnv`` gives every env copy its own process, so every control step of
every copy pays a pipe round trip; with a fast env (the 1 kHz joint steps in about
60 us) that round trip and the per-step policy call cost more than the physics.
``ShardedVecEnv`` gives each of ``workers`` processes several copies: one round trip
per worker steps all its copies, and the policy acts on every copy in one batched call.
With one worker per core the training loop keeps both cores stepping physics. Worker
processes ignore SIGINT: Ctrl-C reaches the training process only, which can then
checkpoint and close the workers itself.
"""

from __future__ import annotations

import itertools
import multiprocessing as mp
import signal
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import (
    CloudpickleWrapper,
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)


def _worker(remote: Any, parent: Any, fns: CloudpickleWrapper, info_keys: Any) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent.close()
    envs = [fn() for fn in fns.var]
    reset_infos: list[dict[str, Any]] = [{} for _ in envs]
    while True:
        try:
            cmd, data = remote.recv()
        except EOFError:
            break
        if cmd == "step":
            obs, rews, dones, infos = [], np.zeros(len(envs), np.float32), [], []
            for i, (env, action) in enumerate(zip(envs, data, strict=True)):
                o, r, terminated, truncated, info = env.step(action)
                if info_keys is not None:
                    info = {k: info[k] for k in info_keys if k in info}
                done = terminated or truncated
                info["TimeLimit.truncated"] = truncated and not terminated
                if done:  # as DummyVecEnv: the last observation in the info, then reset
                    info["terminal_observation"] = o
                    o, reset_infos[i] = env.reset()
                obs.append(o)
                rews[i] = r
                dones.append(done)
                infos.append(info)
            remote.send((np.stack(obs), rews, np.array(dones), infos, list(reset_infos)))
        elif cmd == "reset":
            obs = []
            for i, (env, seed, options) in enumerate(zip(envs, *data, strict=True)):
                kw = {"options": options} if options else {}
                o, reset_infos[i] = env.reset(seed=seed, **kw)
                obs.append(o)
            remote.send((np.stack(obs), list(reset_infos)))
        elif cmd == "spaces":
            e = envs[0]
            remote.send((e.observation_space, e.action_space, e.render_mode))
        elif cmd == "get_attr":
            remote.send([envs[i].get_wrapper_attr(data[0]) for i in data[1]])
        elif cmd == "has_attr":
            remote.send(all(_has(env, data) for env in envs))
        elif cmd == "set_attr":
            remote.send([setattr(envs[i], data[0], data[1]) for i in data[2]])
        elif cmd == "env_method":
            name, args, kwargs, idx = data
            remote.send([envs[i].get_wrapper_attr(name)(*args, **kwargs) for i in idx])
        elif cmd == "is_wrapped":
            from stable_baselines3.common.env_util import is_wrapped

            remote.send([is_wrapped(envs[i], data[0]) for i in data[1]])
        elif cmd == "images":
            remote.send([env.render() for env in envs])
        elif cmd == "close":
            for env in envs:
                env.close()
            remote.close()
            break


def _has(env: gym.Env, name: str) -> bool:
    try:
        env.get_wrapper_attr(name)
    except AttributeError:
        return False
    return True


class ShardedVecEnv(VecEnv):
    """``len(env_fns)`` env copies in ``workers`` processes (the copies split evenly).

    Behaves as SB3's ``DummyVecEnv`` of the same env functions (same auto-reset, the
    same ``terminal_observation`` and ``TimeLimit.truncated`` infos, the same seeding),
    so results do not depend on the number of workers. ``info_keys``, when given, keeps
    only those keys of each step's info (SB3's own are always kept): sending every
    step's full info between processes costs more than a fast env's physics.
    """

    def __init__(
        self,
        env_fns: Sequence[Callable[[], gym.Env]],
        workers: int,
        *,
        info_keys: Sequence[str] | None = None,
        start_method: str = "forkserver",
    ) -> None:
        n = len(env_fns)
        if n < 1:
            raise ValueError("ShardedVecEnv needs at least one env function")
        if not 1 <= workers <= n:
            raise ValueError(f"workers must be in [1, {n}] (the number of envs), got {workers}")
        bounds = np.linspace(0, n, workers + 1).round().astype(int)
        self._shards = [range(int(a), int(b)) for a, b in itertools.pairwise(bounds)]
        ctx = mp.get_context(start_method)
        self.remotes, self.processes = [], []
        self.waiting = self.closed = False
        self._owed: set[int] = set()  # workers whose reply to a step is still to be read
        for shard in self._shards:
            remote, work = ctx.Pipe()
            fns = CloudpickleWrapper([env_fns[i] for i in shard])
            keys = None if info_keys is None else tuple(info_keys)
            p = ctx.Process(target=_worker, args=(work, remote, fns, keys), daemon=True)
            p.start()
            work.close()
            self.remotes.append(remote)
            self.processes.append(p)
        self.remotes[0].send(("spaces", None))
        obs_space, act_space, self._render_mode = self.remotes[0].recv()
        super().__init__(n, obs_space, act_space)

    @property
    def render_mode(self) -> str | None:  # type: ignore[override]
        return self._render_mode

    @render_mode.setter
    def render_mode(self, value: str | None) -> None:
        self._render_mode = value

    def _targets(self, indices: VecEnvIndices) -> list[tuple[int, list[int]]]:
        """(worker, local indices) for the global ``indices``."""
        wanted = set(self._get_indices(indices))
        out = []
        for w, shard in enumerate(self._shards):
            local = [i - shard.start for i in shard if i in wanted]
            if local:
                out.append((w, local))
        return out

    def step_async(self, actions: np.ndarray) -> None:
        for i, (remote, shard) in enumerate(zip(self.remotes, self._shards, strict=True)):
            remote.send(("step", actions[shard.start : shard.stop]))
            self._owed.add(i)
        self.waiting = True

    def step_wait(self) -> VecEnvStepReturn:
        results = []
        for i, remote in enumerate(self.remotes):
            results.append(remote.recv())
            self._owed.discard(i)  # an interruption between two replies leaves the rest owed
        self.waiting = False
        obs, rews, dones, infos, resets = zip(*results, strict=True)
        self.reset_infos = [i for part in resets for i in part]
        return (
            np.concatenate(obs),
            np.concatenate(rews),
            np.concatenate(dones),
            [i for part in infos for i in part],
        )

    def reset(self) -> VecEnvObs:
        for remote, shard in zip(self.remotes, self._shards, strict=True):
            remote.send(
                ("reset", ([self._seeds[i] for i in shard], [self._options[i] for i in shard]))
            )
        results = [remote.recv() for remote in self.remotes]
        obs, resets = zip(*results, strict=True)
        self.reset_infos = [i for part in resets for i in part]
        self._reset_seeds()
        self._reset_options()
        return np.concatenate(obs)

    def close(self) -> None:
        if self.closed:
            return
        for i in sorted(self._owed):  # only the step replies not yet taken: no wait on the rest
            if self.remotes[i].poll(10):
                self.remotes[i].recv()
        for remote in self.remotes:
            try:
                remote.send(("close", None))
            except (BrokenPipeError, OSError):
                pass
        for p in self.processes:
            p.join(timeout=10)
            if p.is_alive():
                p.terminate()
        for remote in self.remotes:
            remote.close()
        self.closed = True

    def _ask(self, cmd: str, indices: VecEnvIndices, make: Callable[[list[int]], Any]) -> list:
        targets = self._targets(indices)
        for w, local in targets:
            self.remotes[w].send((cmd, make(local)))
        return [x for w, _ in targets for x in self.remotes[w].recv()]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return self._ask("get_attr", indices, lambda local: (attr_name, local))

    def has_attr(self, attr_name: str) -> bool:
        for remote in self.remotes:
            remote.send(("has_attr", attr_name))
        return all(remote.recv() for remote in self.remotes)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        targets = self._targets(indices)
        for w, local in targets:
            self.remotes[w].send(("set_attr", (attr_name, value, local)))
        for w, _ in targets:
            self.remotes[w].recv()

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **kwargs: Any
    ) -> list[Any]:
        return self._ask(
            "env_method", indices, lambda local: (method_name, method_args, kwargs, local)
        )

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return self._ask("is_wrapped", indices, lambda local: (wrapper_class, local))

    def get_images(self) -> Sequence[np.ndarray | None]:
        for remote in self.remotes:
            remote.send(("images", None))
        return [img for remote in self.remotes for img in remote.recv()]
