"""Train a PPO or SAC baseline on one env: a step budget, checkpoints, resumption.

One run is (algorithm, env id, training profile, seed). It trains until its budget of
env steps (``timesteps``, summed over the env copies) is spent; an optional wall-clock
cap (``max_minutes``) ends one sitting early. Every ``checkpoint_freq`` env steps, at
the end, at the cap and on Ctrl-C the run writes a checkpoint (model, ``VecNormalize``
statistics, SAC's replay buffer, the step count, the evaluations so far); the same
command given again continues from it, and a run whose budget is spent is skipped. A
larger ``timesteps`` continues a finished run. A resumed run is the same algorithm on
the same data stream, but not bit-identical to an uninterrupted one (random generators
restart).

The env copies are spread over one worker process per core (``ShardedVecEnv``); with
one worker they step in this process. Observations (and for PPO rewards) are
normalized by ``VecNormalize``. nocgym envs act in ``[-1, 1]`` and are not wrapped; an
env with other action bounds is wrapped in ``UnitActions`` (``RescaleAction``'s map).
The deterministic policy is evaluated on separate env copies (one per evaluation
episode, stepped together) every ``eval_freq`` env steps (never later than the budget)
and at the end, each time on the same seeded episodes; those evaluations are the
training curve.

Files of a run, under ``out`` (default ``out/train``)::

    runs/ALGO/PROFILE/seedS/ENV/checkpoint/   the latest checkpoint (pickles: yours)
    policies/ALGO/PROFILE/seedS/ENV.zip       SB3's zip, with ENV.json (the sidecar) and
                                              ENV.vecnormalize.pkl (nocgym.rl.artifact)
    training/ALGO/PROFILE/seedS/ENV.json      the training curve
    tensorboard/                              TensorBoard logs, when it is installed

``publish`` copies the policy files and the curve of a finished run into the same
layout under ``leaderboards/policies`` and ``leaderboards/training``.
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import os
import shutil
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from nocgym.io import write_json_atomic
from nocgym.machine import cpu_model
from nocgym.rl.artifact import save_artifact, sidecar_of, vecnormalize_of
from nocgym.rl.hyperparams import Hyperparams, learning_rate, load_hyperparams

OUT = Path("out/train")
LEADERBOARDS = Path("leaderboards")
EVAL_SEED = 10_000  # evaluation episodes are seeded EVAL_SEED + training seed
INFO_KEYS = ("is_success", "outcome", "episode")  # what training reads of a step's info


def env_name(env_id: str) -> str:
    """``nocgym/Joint-v0`` -> ``Joint-v0``, for file names."""
    return env_id.split("/")[-1]


def cores() -> int:
    """The CPUs this process may run on."""
    return len(os.sched_getaffinity(0))


@dataclass(frozen=True)
class Run:
    """One training run: (algorithm, env id, training profile, seed) and overrides."""

    algo: str
    env_id: str
    profile: str = "nominal"
    seed: int = 0
    overrides: dict[str, Any] = field(default_factory=dict, hash=False)

    def __post_init__(self) -> None:
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {self.seed!r}")
        if not isinstance(self.profile, str) or not self.profile:
            raise ValueError(f"profile must be a profile name, got {self.profile!r}")

    @property
    def rel(self) -> Path:
        """``ALGO/PROFILE/seedS``: where this run's files sit under each folder."""
        return Path(self.algo) / self.profile / f"seed{self.seed}"

    def hyperparams(self) -> Hyperparams:
        return load_hyperparams(self.algo, self.env_id, self.overrides)

    def paths(self, out: Path) -> dict[str, Path]:
        name = env_name(self.env_id)
        return {
            "run": out / "runs" / self.rel / name,
            "policy": out / "policies" / self.rel / f"{name}.zip",
            "curve": out / "training" / self.rel / f"{name}.json",
        }

    def label(self) -> str:
        return f"{self.algo} {self.env_id} {self.profile} seed {self.seed}"


# -- envs -----------------------------------------------------------------------------
def make_env(
    env_id: str,
    profile: str,
    frame_stack: int = 1,
    observer: str | None = None,
    reward_weights: dict[str, float] | None = None,
    action_repeat: int = 1,
) -> gym.Env:
    """The training env: ``gym.make`` with the profile and ``reward_weights``, the
    ``observer``'s estimate after each observation (``nocgym.rl.wrappers.Observed``), in
    ``[-1, 1]`` actions, each held ``action_repeat`` control steps
    (``nocgym.rl.wrappers.ActionRepeat``), with the last ``frame_stack`` observations in
    each one (``nocgym.rl.wrappers.History``)."""
    import nocgym  # noqa: F401  (registers the envs in a fresh process)
    from nocgym.rl.wrappers import ActionRepeat, History, Observed, UnitActions, unit_box

    env = gym.make(env_id, profile=profile, **(reward_weights or {}))
    if observer is not None:  # inside UnitActions: the observer hears the env's own units
        env = Observed(env, observer)
    env = env if unit_box(env.action_space) else UnitActions(env)
    env = ActionRepeat(env, action_repeat) if action_repeat > 1 else env
    return History(env, frame_stack) if frame_stack > 1 else env


def _monitored(
    env_id: str,
    profile: str,
    frame_stack: int = 1,
    observer: str | None = None,
    reward_weights: dict[str, float] | None = None,
    action_repeat: int = 1,
) -> gym.Env:
    from stable_baselines3.common.monitor import Monitor

    return Monitor(make_env(env_id, profile, frame_stack, observer, reward_weights, action_repeat))


def vec_env(
    env_id: str,
    profile: str,
    n_envs: int,
    workers: int,
    seed: int,
    frame_stack: int = 1,
    observer: str | None = None,
    parts: int = 1,
    reward_weights: dict[str, float] | None = None,
    action_repeat: int = 1,
) -> Any:
    """``n_envs`` monitored copies over ``workers`` processes (this one for 1), seeded;
    with ``parts`` groups that can step in turn (``ShardedVecEnv``) over 2+ workers."""
    from functools import partial

    from stable_baselines3.common.vec_env import DummyVecEnv

    from nocgym.rl.vec import ShardedVecEnv

    make = partial(
        _monitored, env_id, profile, frame_stack, observer, reward_weights, action_repeat
    )
    fns = [make] * n_envs
    workers = max(1, min(workers, n_envs))
    if workers == 1:
        venv = DummyVecEnv(fns)
    else:
        venv = ShardedVecEnv(fns, workers, parts=min(parts, n_envs), info_keys=INFO_KEYS)
    venv.seed(seed)
    return venv


# -- callbacks ------------------------------------------------------------------------
def _callbacks(
    run: Run,
    hp: Hyperparams,
    state: dict[str, Any],
    evaluate: Callable[[], None],
    checkpoint: Callable[[], None],
    progress: bool,
) -> list[Any]:
    from stable_baselines3.common.callbacks import BaseCallback
    from tqdm import tqdm

    class Schedule(BaseCallback):
        """Evaluations and checkpoints on their schedules; the wall-clock cap; progress."""

        def _on_training_start(self) -> None:
            self.started = time.perf_counter()
            done = self.num_timesteps
            evals = state["evals"]["timesteps"]
            self.next_eval = _next(evals[-1] if evals else 0, state["eval_freq"])
            self.next_checkpoint = _next(done, hp.checkpoint_freq)
            self.bar = tqdm(
                total=hp.timesteps,
                initial=done,
                desc=run.label(),
                unit="step",
                disable=not progress,
                smoothing=0.05,
            )

        def _on_step(self) -> bool:
            n = self.num_timesteps
            self.bar.n = n
            if self.n_calls % 50 == 0:
                self.bar.refresh()
            if n >= self.next_eval:
                evaluate()
                self.next_eval = _next(n, state["eval_freq"])
            if n >= self.next_checkpoint:
                checkpoint()
                self.next_checkpoint = _next(n, hp.checkpoint_freq)
            cap = hp.max_minutes
            if cap is not None and time.perf_counter() - self.started > 60.0 * cap:
                state["stopped_by"] = "max_minutes"
                return False
            return True

        def _on_training_end(self) -> None:
            self.bar.n = self.num_timesteps
            self.bar.close()

    return [Schedule()]


def _next(done: int, every: int) -> int:
    """The first multiple of ``every`` above ``done``."""
    return (done // every + 1) * every


# -- checkpoints ----------------------------------------------------------------------
def _write_checkpoint(folder: Path, model: Any, venv: Any, state: dict[str, Any]) -> None:
    """Writes the checkpoint into a fresh folder, then swaps it in (old one kept until then)."""
    tmp, old = folder.with_name("checkpoint.tmp"), folder.with_name("checkpoint.old")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    model.save(tmp / "model.zip")
    venv.save(tmp / "vecnormalize.pkl")
    if hasattr(model, "replay_buffer") and model.replay_buffer is not None:
        model.save_replay_buffer(tmp / "replay_buffer.pkl")
    write_json_atomic(tmp / "state.json", state)
    shutil.rmtree(old, ignore_errors=True)
    if folder.exists():
        folder.rename(old)
    tmp.rename(folder)
    shutil.rmtree(old, ignore_errors=True)


def _checkpoint_folder(run_dir: Path) -> Path | None:
    for name in ("checkpoint", "checkpoint.old"):  # .old: a swap that was interrupted
        if (run_dir / name / "state.json").is_file():
            return run_dir / name
    return None


def read_state(run_dir: Path) -> dict[str, Any] | None:
    """The state of a run's latest checkpoint, or None."""
    folder = _checkpoint_folder(run_dir)
    return json.loads((folder / "state.json").read_text()) if folder else None


def status(run: Run, out: Path = OUT) -> str:
    """``"done"`` (budget spent, policy written), ``"partial"`` (a checkpoint) or ``"new"``."""
    hp = run.hyperparams()
    paths = run.paths(Path(out))
    state = read_state(paths["run"])
    if state is None or state["identity"] != hp.identity():
        return "new"
    if state["timesteps_done"] >= hp.timesteps and sidecar_of(paths["policy"]).is_file():
        return "done"
    return "partial"


# -- the run --------------------------------------------------------------------------
def _policy_kwargs(hp: Hyperparams) -> dict[str, Any]:
    import torch

    kw = hp.policy_kwargs()
    return {
        "net_arch": kw["net_arch"],
        "activation_fn": {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU, "elu": torch.nn.ELU}[
            kw["activation"]
        ],
        "log_std_init": kw["log_std_init"],
    }


def _schedules(hp: Hyperparams) -> dict[str, Any]:
    """The file's scheduled settings as SB3 takes them (``lin_3e-4``: a linear decay)."""
    if "learning_rate" not in hp.algo_kwargs:
        return {}
    return {"learning_rate": learning_rate(hp.algo_kwargs["learning_rate"])}


def _evaluations(model: Any, venv: Any, eval_env: Any, seed: int, episodes: int) -> tuple:
    """Returns and successes of ``episodes`` deterministic episodes on the same seeds."""
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import sync_envs_normalization

    sync_envs_normalization(venv, eval_env)
    eval_env.seed(EVAL_SEED + seed)
    successes: list[float] = []

    def on_step(local: dict[str, Any], _: dict[str, Any]) -> None:
        if local["done"]:
            successes.append(float(bool(local["info"].get("is_success", False))))

    returns, _ = evaluate_policy(
        model,
        eval_env,
        n_eval_episodes=episodes,
        deterministic=True,
        return_episode_rewards=True,
        warn=False,
        callback=on_step,
    )
    return [float(r) for r in returns], successes[:episodes]


def _loadavg() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def train(
    algo: str,
    env_id: str,
    *,
    profile: str = "nominal",
    seed: int = 0,
    overrides: dict[str, Any] | None = None,
    out: str | Path = OUT,
    workers: int | None = None,
    tensorboard: bool = True,
    progress: bool = True,
) -> dict[str, Any]:
    """Trains (or continues, or skips) one run; writes its policy files and curve.

    ``workers``: processes stepping the env copies (default: one per core, at most
    ``n_envs``). Returns the sidecar's content (budget, sittings with wall time, load
    and cores, final evaluation, hyperparameters); ``meta["skipped"]`` is true when the
    run was already finished. Raises ``ValueError`` for an unknown env, algorithm,
    profile or hyperparameter, or a checkpoint of a run with other settings.
    """
    import nocgym

    if env_id not in nocgym.ENVS:
        raise ValueError(f"unknown env {env_id!r}; known: {sorted(nocgym.ENVS)}")
    run = Run(algo, env_id, profile, seed, dict(overrides or {}))
    hp = run.hyperparams()
    out = Path(out)
    paths = run.paths(out)
    workers = cores() if workers is None else workers
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    try:
        gym.make(env_id, profile=profile).close()
    except ValueError as e:
        raise ValueError(f"{env_id} with profile {profile!r}: {e}") from None
    state = read_state(paths["run"])
    if state is not None and state["identity"] != hp.identity():
        diff = sorted(
            k
            for k in set(state["identity"]) | set(hp.identity())
            if state["identity"].get(k) != hp.identity().get(k)
        )
        raise ValueError(
            f"{paths['run']} holds a checkpoint of {run.label()} with other settings "
            f"({', '.join(diff)} differ); write to another --out to train these settings"
        )
    if state is not None and state["timesteps_done"] >= hp.timesteps:
        side = sidecar_of(paths["policy"])
        if side.is_file():
            return {**json.loads(side.read_text()), "skipped": True}

    import stable_baselines3 as sb3
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from nocgym.rl.pipelined import PipelinedPPO

    torch.set_num_threads(1)  # small networks, and the cores are the env workers'
    cls = {"ppo": PipelinedPPO, "sac": SAC}[algo]
    # PPO's rollouts step two halves of the copies in turn; its updates use every core
    pipelined = {"update_threads": min(workers, cores())} if algo == "ppo" else {}
    gamma = hp.algo_kwargs.get("gamma", 0.99)
    parts = 2 if algo == "ppo" else 1
    repeat = hp.repeat
    base = vec_env(
        env_id, profile, hp.n_envs, workers, seed, hp.frame_stack, hp.observer, parts,
        hp.reward_weights, repeat,
    )  # fmt: skip
    # evaluated as the leaderboard scores it: the task's own reward
    evaluated = [lambda: _monitored(env_id, profile, hp.frame_stack, hp.observer, None, repeat)]
    eval_env = VecNormalize(  # one copy per episode, stepped together in this process
        DummyVecEnv(evaluated * hp.eval_episodes),
        norm_obs=hp.norm_obs,
        norm_reward=False,
        training=False,
        gamma=gamma,
    )
    tb = out / "tensorboard" if tensorboard and importlib.util.find_spec("tensorboard") else None
    folder = _checkpoint_folder(paths["run"])
    try:
        if folder is not None:  # our own checkpoint: unpickled, as SB3 does
            venv = VecNormalize.load(str(folder / "vecnormalize.pkl"), base)
            venv.training = True
            model = cls.load(
                folder / "model.zip",
                env=venv,
                device="cpu",
                tensorboard_log=str(tb) if tb else None,
            )
            if (folder / "replay_buffer.pkl").is_file():
                model.load_replay_buffer(folder / "replay_buffer.pkl")
        else:
            venv = VecNormalize(base, norm_obs=hp.norm_obs, norm_reward=hp.norm_reward, gamma=gamma)
            model = cls(
                "MlpPolicy",
                venv,
                seed=seed,
                device="cpu",
                verbose=0,
                policy_kwargs=_policy_kwargs(hp),
                tensorboard_log=str(tb) if tb else None,
                **pipelined,
                **{**hp.algo_kwargs, **_schedules(hp)},
            )
            state = {
                "run": {"algo": algo, "env_id": env_id, "profile": profile, "seed": seed},
                "identity": hp.identity(),
                "timesteps_done": 0,
                "wall_seconds": 0.0,
                "sittings": [],
                "evals": {"timesteps": [], "returns": [], "successes": []},
            }
        assert state is not None
        state["eval_freq"] = min(hp.eval_freq, hp.timesteps)  # at least one in the budget
        state["stopped_by"] = "timesteps"
        sitting = {
            "started_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "from_timesteps": int(model.num_timesteps),
            "workers": min(workers, hp.n_envs),
            "cores": cores(),
            "loadavg_start": _loadavg(),
        }
        started = time.perf_counter()

        def evaluate() -> None:
            returns, successes = _evaluations(model, venv, eval_env, seed, hp.eval_episodes)
            ev = state["evals"]
            ev["timesteps"].append(int(model.num_timesteps))
            ev["returns"].append(returns)
            ev["successes"].append(successes)

        def checkpoint() -> None:
            now = time.perf_counter()
            sit = {
                **sitting,
                "to_timesteps": int(model.num_timesteps),
                "wall_seconds": round(now - started, 1),
                "loadavg_end": _loadavg(),
            }
            snapshot = {
                **state,
                "timesteps_done": int(model.num_timesteps),
                "wall_seconds": round(state["wall_seconds"] + now - started, 1),
                "sittings": [*state["sittings"], sit],
            }
            _write_checkpoint(paths["run"] / "checkpoint", model, venv, snapshot)

        remaining = hp.timesteps - int(model.num_timesteps)
        interrupted = False
        try:
            with _sigterm_as_interrupt():
                model.learn(
                    remaining,
                    callback=_callbacks(run, hp, state, evaluate, checkpoint, progress),
                    reset_num_timesteps=folder is None,
                    tb_log_name=f"{algo}_{env_name(env_id)}_{profile}_s{seed}",
                )
        except KeyboardInterrupt:
            interrupted = True
            state["stopped_by"] = "interrupted"
        ev = state["evals"]["timesteps"]
        if not interrupted and (not ev or ev[-1] < model.num_timesteps):
            evaluate()  # the policy that is written is always evaluated
        checkpoint()
        state = read_state(paths["run"])
        assert state is not None
        if interrupted:
            raise KeyboardInterrupt
        meta = _write_outputs(run, hp, state, model, venv, eval_env, paths, sb3, torch, nocgym)
    finally:
        with contextlib.suppress(Exception):
            base.close()
        eval_env.close()
    return meta


@contextlib.contextmanager
def _sigterm_as_interrupt():
    """SIGTERM ends the run as Ctrl-C does: with a checkpoint."""

    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread (a Ray actor, a test runner thread)
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _sb3_wrappers(hp: Hyperparams, unit_actions: bool) -> str | None:
    """The wrappers plain SB3 needs around ``gym.make`` to act as trained, innermost first."""
    chain = [f"nocgym.rl.wrappers.Observed(observer={hp.observer!r})"] if hp.observer else []
    chain += ["nocgym.rl.wrappers.UnitActions"] if unit_actions else []
    if hp.repeat > 1:
        chain += [f"nocgym.rl.wrappers.ActionRepeat(n={hp.action_repeat})"]
    return ", then ".join(chain) or None


def _write_outputs(run, hp, state, model, venv, eval_env, paths, sb3, torch, nocgym) -> dict:
    ev = state["evals"]
    returns, successes = ev["returns"], ev["successes"]
    curve = {
        "algo": run.algo,
        "env_id": run.env_id,
        "profile": run.profile,
        "seed": run.seed,
        "timesteps": ev["timesteps"],
        "return_mean": [float(np.mean(r)) for r in returns],
        "return_std": [float(np.std(r)) for r in returns],
        "success_rate": [float(np.mean(s)) if s else None for s in successes],
        "eval_episodes": hp.eval_episodes,
        "eval_seed": EVAL_SEED + run.seed,
    }
    write_json_atomic(paths["curve"], curve)
    from nocgym.rl.artifact import env_action_map, normalized_map
    from nocgym.rl.wrappers import unit_box

    raw = gym.make(run.env_id, profile=run.profile)
    action_map = env_action_map(raw)
    if hp.observer is not None:  # an autopilot takes the policy's actions: its commands
        from nocgym.rl.wrappers import make_observer

        scaling = getattr(make_observer(hp.observer, raw), "action_scaling", None)
        if scaling is not None:
            action_map = normalized_map(scaling)
    wrapped = not unit_box(raw.action_space)
    raw.close()
    sittings = state["sittings"]
    meta = {
        "algo": run.algo,
        "env_id": run.env_id,
        "profile": run.profile,
        "seed": run.seed,
        "obs_shape": list(venv.observation_space.shape),
        "action_shape": list(venv.action_space.shape),
        "action_map": action_map,
        "sb3_env_wrapper": _sb3_wrappers(hp, wrapped),
        "policy_kwargs": hp.policy_kwargs(),
        "frame_stack": hp.frame_stack,
        "action_repeat": hp.repeat,
        "observer": hp.observer,
        "reward_weights": hp.reward_weights,
        "hyperparams": hp.as_dict(),
        "budget": {
            "timesteps": hp.timesteps,
            "timesteps_done": state["timesteps_done"],
            # the env's own steps: each of the policy's actions is held action_repeat of them
            "control_steps": state["timesteps_done"] * hp.repeat,
            "max_minutes": hp.max_minutes,
            "wall_seconds": state["wall_seconds"],
            "stopped_by": state["stopped_by"],
            "complete": state["timesteps_done"] >= hp.timesteps,
            "sittings": sittings,
            "cores": sittings[-1]["cores"],
            "workers": sittings[-1]["workers"],
            "loadavg": sittings[-1]["loadavg_end"],
            "cpu": cpu_model(),
        },
        "final_eval": {
            "timesteps": ev["timesteps"][-1] if ev["timesteps"] else None,
            "return_mean": curve["return_mean"][-1] if returns else None,
            "success_rate": curve["success_rate"][-1] if successes else None,
            "episodes": hp.eval_episodes,
        },
        "versions": {
            "stable_baselines3": sb3.__version__,
            "torch": torch.__version__,
            "gymnasium": gym.__version__,
            "nocgym": nocgym.__version__,
        },
    }
    save_artifact(model, paths["policy"], meta, venv)
    return {**meta, "skipped": False}


def publish(run: Run, out: str | Path = OUT, to: str | Path = LEADERBOARDS) -> list[Path]:
    """Copies a finished run's policy files and curve into ``to``'s policies and training.

    Raises ``ValueError`` when the run has not spent its budget.
    """
    out, to = Path(out), Path(to)
    if status(run, out) != "done":
        raise ValueError(f"{run.label()} has not spent its budget in {out}; train it first")
    paths = run.paths(out)
    name = env_name(run.env_id)
    policy = paths["policy"]
    copies = [
        (policy.with_suffix(".json"), to / "policies" / run.rel / f"{name}.json"),
        (vecnormalize_of(policy), to / "policies" / run.rel / f"{name}.vecnormalize.pkl"),
        (paths["curve"], to / "training" / run.rel / f"{name}.json"),
        (policy, to / "policies" / run.rel / f"{name}.zip"),  # last: see save_artifact
    ]
    written = []
    for src, dst in copies:
        dst.parent.mkdir(parents=True, exist_ok=True)
        tmp = dst.with_name(f".{dst.name}.tmp")
        shutil.copyfile(src, tmp)
        os.replace(tmp, dst)
        written.append(dst)
    return written
