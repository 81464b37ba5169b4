"""A vectorized env whose copies are spread over a few worker processes.

SB3's ``SubprocVecEnv`` gives every env copy its own process, so every control step of
every copy pays a pipe round trip; with a fast env (the 1 kHz joint steps in about
60 us) that round trip and the per-step policy call cost more than the physics.
``ShardedVecEnv`` gives each of ``workers`` processes several copies: one round trip
per worker steps all its copies, and the policy acts on every copy in one batched call.
With one worker per core the training loop keeps both cores stepping physics.

Two things keep the workers busy. Each worker starts with one thread per BLAS and OpenMP
pool: a worker is one core's share, and the two threads numpy's OpenBLAS would otherwise
start in each worker only fight the other worker for the cores (the Hexrotor-Hover
copies, whose observer filters with numpy, stepped at 55-60 % of the rate with them).
And the copies can be split into ``parts`` that step in turn (``step_part_async``,
``step_part_wait``), each part spread over every worker: while the workers step one
part, the policy acts on the other (``nocgym.rl.pipelined``), so neither the workers nor
the policy wait for each other. Worker processes ignore SIGINT: Ctrl-C reaches the
training process only, which can then checkpoint and close the workers itself.
"""

from __future__ import annotations

import collections
import contextlib
import itertools
import multiprocessing as mp
import os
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

# Read by the BLAS and OpenMP libraries when they load, so set before a worker starts.
ONE_THREAD = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


@contextlib.contextmanager
def child_environment(values: dict[str, str]):
    """``os.environ`` updated with ``values`` inside the block, restored after it: what
    processes spawned in the block start with."""
    saved = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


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
        if cmd == "step":  # the copies from local index `start` on, one action each
            start, actions = data
            part = range(start, start + len(actions))
            obs, rews, dones, infos = [], np.zeros(len(part), np.float32), [], []
            for j, (i, action) in enumerate(zip(part, actions, strict=True)):
                o, r, terminated, truncated, info = envs[i].step(action)
                if info_keys is not None:
                    info = {k: info[k] for k in info_keys if k in info}
                done = terminated or truncated
                info["TimeLimit.truncated"] = truncated and not terminated
                if done:  # as DummyVecEnv: the last observation in the info, then reset
                    info["terminal_observation"] = o
                    o, reset_infos[i] = envs[i].reset()
                obs.append(o)
                rews[j] = r
                dones.append(done)
                infos.append(info)
            resets = [reset_infos[i] for i in part]
            remote.send((np.stack(obs), rews, np.array(dones), infos, resets))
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
            remote.send([envs[i].render() for i in data])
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
    step's full info between processes costs more than a fast env's physics. The
    workers are spawned (``start_method``), so that each one starts with
    ``ONE_THREAD``'s environment: a fork server started earlier would hand on its own.

    ``parts`` splits the copies into that many contiguous groups of global indices,
    ``part_slices``, each spread over every worker. ``step_part_async(p, actions)``
    steps group ``p`` alone and ``step_part_wait(p)`` returns its results; groups are
    waited for in the order they were sent, and nothing else may be asked of the
    workers while a group is stepping. ``step_async``/``step_wait`` step every group.
    """

    def __init__(
        self,
        env_fns: Sequence[Callable[[], gym.Env]],
        workers: int,
        *,
        parts: int = 1,
        info_keys: Sequence[str] | None = None,
        start_method: str = "spawn",
    ) -> None:
        n = len(env_fns)
        if n < 1:
            raise ValueError("ShardedVecEnv needs at least one env function")
        if not 1 <= workers <= n:
            raise ValueError(f"workers must be in [1, {n}] (the number of envs), got {workers}")
        if not 1 <= parts <= n:
            raise ValueError(f"parts must be in [1, {n}] (the number of envs), got {parts}")
        edges = np.linspace(0, n, parts + 1).round().astype(int)
        self.part_slices = [slice(int(a), int(b)) for a, b in itertools.pairwise(edges)]
        # cuts[p][w]: the global indices of part p that worker w steps
        self._cuts = [_split(range(sl.start, sl.stop), workers) for sl in self.part_slices]
        self._local = [[g for cut in self._cuts for g in cut[w]] for w in range(workers)]
        self._starts = [  # local index of each part's first copy in each worker
            [sum(len(self._cuts[q][w]) for q in range(p)) for w in range(workers)]
            for p in range(parts)
        ]
        ctx = mp.get_context(start_method)
        self.remotes, self.processes = [], []
        self.waiting = self.closed = False
        self._owed = [0] * workers  # step replies each worker still has to send
        self._pending: collections.deque[int] = collections.deque()  # parts sent, not read
        keys = None if info_keys is None else tuple(info_keys)
        for local in self._local:
            remote, work = ctx.Pipe()
            fns = CloudpickleWrapper([env_fns[g] for g in local])
            p = ctx.Process(target=_worker, args=(work, remote, fns, keys), daemon=True)
            with child_environment(ONE_THREAD):  # a spawned child copies the environment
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

    @property
    def stepping(self) -> tuple[int, ...]:
        """The parts sent a step and not yet waited for, in the order they arrive."""
        return tuple(self._pending)

    def _idle(self, what: str) -> None:
        if self._pending:
            raise RuntimeError(
                f"ShardedVecEnv.{what} while part(s) {list(self._pending)} are stepping: "
                "wait for them with step_part_wait first"
            )

    def _targets(self, indices: VecEnvIndices) -> tuple[list[int], list[tuple[int, list[int]]]]:
        """The global ``indices`` and (worker, their local indices) for each worker."""
        wanted = list(self._get_indices(indices))
        chosen = set(wanted)
        out = []
        for w, local in enumerate(self._local):
            mine = [i for i, g in enumerate(local) if g in chosen]
            if mine:
                out.append((w, mine))
        return wanted, out

    def step_part_async(self, part: int, actions: np.ndarray) -> None:
        """Send part ``part``'s copies their ``actions`` (one row per copy, in order)."""
        sl = self.part_slices[part]
        if len(actions) != sl.stop - sl.start:
            raise ValueError(
                f"part {part} has {sl.stop - sl.start} envs, got {len(actions)} actions"
            )
        for w, cut in enumerate(self._cuts[part]):
            if len(cut):
                rows = actions[cut.start - sl.start : cut.stop - sl.start]
                self.remotes[w].send(("step", (self._starts[part][w], rows)))
                self._owed[w] += 1
        self._pending.append(part)

    def step_part_wait(self, part: int) -> VecEnvStepReturn:
        """Part ``part``'s observations, rewards, dones and infos, as ``step_wait``'s."""
        if not self._pending or self._pending[0] != part:
            raise RuntimeError(
                f"part {part} is not the next to arrive (stepping, in order: {list(self._pending)})"
            )
        results = []
        for w, cut in enumerate(self._cuts[part]):
            if len(cut):
                results.append(self.remotes[w].recv())
                self._owed[w] -= 1  # an interruption between two replies leaves the rest owed
        self._pending.popleft()
        obs, rews, dones, infos, resets = zip(*results, strict=True)
        sl = self.part_slices[part]
        self.reset_infos[sl] = [i for r in resets for i in r]
        return (
            np.concatenate(obs),
            np.concatenate(rews),
            np.concatenate(dones),
            [i for part_infos in infos for i in part_infos],
        )

    def step_async(self, actions: np.ndarray) -> None:
        self._idle("step_async")
        for p, sl in enumerate(self.part_slices):
            self.step_part_async(p, actions[sl])
        self.waiting = True

    def step_wait(self) -> VecEnvStepReturn:
        results = [self.step_part_wait(p) for p in range(len(self.part_slices))]
        self.waiting = False
        obs, rews, dones, infos = zip(*results, strict=True)
        return (
            np.concatenate(obs),
            np.concatenate(rews),
            np.concatenate(dones),
            [i for part_infos in infos for i in part_infos],
        )

    def reset(self) -> VecEnvObs:
        self._idle("reset")
        for remote, local in zip(self.remotes, self._local, strict=True):
            remote.send(
                ("reset", ([self._seeds[g] for g in local], [self._options[g] for g in local]))
            )
        obs: np.ndarray | None = None
        for remote, local in zip(self.remotes, self._local, strict=True):
            o, resets = remote.recv()
            if obs is None:
                obs = np.empty((self.num_envs, *o.shape[1:]), o.dtype)
            obs[local] = o
            for g, info in zip(local, resets, strict=True):
                self.reset_infos[g] = info
        self._reset_seeds()
        self._reset_options()
        assert obs is not None
        return obs

    def close(self) -> None:
        if self.closed:
            return
        for remote, owed in zip(self.remotes, self._owed, strict=True):
            for _ in range(owed):  # only the step replies not yet taken: no wait on the rest
                if remote.poll(10):
                    remote.recv()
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
        """Each worker's answers for its copies among ``indices``, in ``indices``' order."""
        self._idle(cmd)
        wanted, targets = self._targets(indices)
        for w, mine in targets:
            self.remotes[w].send((cmd, make(mine)))
        answers = {}
        for w, mine in targets:
            for i, x in zip(mine, self.remotes[w].recv(), strict=True):
                answers[self._local[w][i]] = x
        return [answers[g] for g in wanted]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return self._ask("get_attr", indices, lambda local: (attr_name, local))

    def has_attr(self, attr_name: str) -> bool:
        self._idle("has_attr")
        for remote in self.remotes:
            remote.send(("has_attr", attr_name))
        return all(remote.recv() for remote in self.remotes)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        self._ask("set_attr", indices, lambda local: (attr_name, value, local))

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **kwargs: Any
    ) -> list[Any]:
        return self._ask(
            "env_method", indices, lambda local: (method_name, method_args, kwargs, local)
        )

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return self._ask("is_wrapped", indices, lambda local: (wrapper_class, local))

    def get_images(self) -> Sequence[np.ndarray | None]:
        return self._ask("images", None, lambda local: local)


def _split(indices: range, parts: int) -> list[range]:
    """``indices`` in ``parts`` contiguous runs of nearly equal length (some may be empty)."""
    edges = np.linspace(indices.start, indices.stop, parts + 1).round().astype(int)
    return [range(int(a), int(b)) for a, b in itertools.pairwise(edges)]
