"""A sweep of training runs: algorithms x env ids x training profiles x seeds.

Backends, as for ``nocgym bench``: ``local`` trains the runs one after another, each on
every core (its env copies over one worker process per core); ``ray`` sends each run
to a Ray cluster as a task of ``cpus_per_run`` CPUs (default 1: the run's env copies
step in the task's own process), so a cluster trains as many runs at once as it has
CPUs. ``address=None`` starts a local cluster of ``workers`` CPUs.

A sweep is resumable as the bench runner is: a run whose budget is spent is skipped
before anything is sent, and an interrupted run continues from its checkpoint. A Ray
task writes checkpoints under ``out`` on its node (on a remote cluster, give ``out`` on
a shared file system for interrupted runs to continue) and returns its policy files
and curve, which the driver writes under its own ``out``.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from nocgym.io import write_text_atomic
from nocgym.rl.artifact import sidecar_of, vecnormalize_of
from nocgym.rl.hyperparams import ALGOS
from nocgym.rl.train import OUT, Run, cores, publish, status, train

BACKENDS = ("local", "ray")
MIN_PUBLISHED_SEEDS = 3


@dataclass(frozen=True)
class SweepSummary:
    """What a sweep did: runs in it, already finished, trained now."""

    total: int
    skipped: int
    trained: int
    results: list[dict[str, Any]]


def sweep_runs(
    algos: Sequence[str],
    env_ids: Sequence[str],
    profiles: Sequence[str] = ("nominal",),
    seeds: Sequence[int] = (0, 1, 2),
    overrides: dict[str, Any] | None = None,
) -> list[Run]:
    """Every (algorithm, env id, profile, seed), with the hyperparameters checked first."""
    for name, values in (
        ("algos", algos),
        ("env_ids", env_ids),
        ("profiles", profiles),
        ("seeds", seeds),
    ):
        if not values:
            raise ValueError(f"a sweep needs at least one of {name}")
    for algo in algos:
        if algo not in ALGOS:
            raise ValueError(f"unknown algorithm {algo!r}; use one of {ALGOS}")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds repeat: {list(seeds)}")
    runs = [
        Run(a, e, p, s, dict(overrides or {}))
        for a, e, p, s in itertools.product(
            dict.fromkeys(algos), dict.fromkeys(env_ids), dict.fromkeys(profiles), seeds
        )
    ]
    for run in runs:
        run.hyperparams()  # a bad key fails here, before any run starts
    return runs


def _files(run: Run, out: Path) -> dict[str, bytes]:
    paths = run.paths(out)
    policy = paths["policy"]
    order = [sidecar_of(policy), vecnormalize_of(policy), paths["curve"], policy]
    return {str(p.relative_to(out)): p.read_bytes() for p in order}


def _train_run(run: Run, out: str | Path, workers: int, progress: bool) -> dict[str, Any]:
    return train(
        run.algo,
        run.env_id,
        profile=run.profile,
        seed=run.seed,
        overrides=run.overrides,
        out=out,
        workers=workers,
        progress=progress,
    )


def _train_task(run: Run, out: str, workers: int) -> tuple[dict[str, Any], dict[str, bytes]]:
    """A sweep's unit of work (in a Ray worker): trains ``run``, returns meta and files."""
    return _train_run(run, out, workers, False), _files(run, Path(out))


def _local(runs: list[Run], out: Path, workers: int, progress: bool) -> Iterator[dict]:
    for run in runs:
        yield _train_run(run, out, workers, progress)


def _ray(
    runs: list[Run], out: Path, workers: int, address: str | None, cpus_per_run: int
) -> Iterator[dict]:
    from nocgym.cluster import connect_ray

    ray, started_here = connect_ray(workers, address)
    remote = ray.remote(num_cpus=cpus_per_run, max_retries=0)(_train_task)
    try:
        pending = [remote.remote(run, str(out.resolve()), cpus_per_run) for run in runs]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            meta, files = ray.get(done[0])
            for rel, data in files.items():  # the zip last, after its sidecar
                path = out / rel
                if not (path.is_file() and path.read_bytes() == data):
                    write_text_atomic(path, data)
            yield meta
    finally:
        if started_here:
            ray.shutdown()


def run_sweep(
    runs: Sequence[Run],
    out: str | Path = OUT,
    *,
    backend: str = "local",
    workers: int | None = None,
    address: str | None = None,
    cpus_per_run: int = 1,
    publish_to: str | Path | None = None,
    progress: bool = True,
    on_result: Callable[[dict[str, Any]], None] | None = None,
) -> SweepSummary:
    """Trains the runs of a sweep that are not finished yet; optionally publishes all.

    ``workers``: for ``local``, the worker processes of each run (default: the cores);
    for ``ray`` without ``address``, the CPUs of the local cluster (default: the cores).
    ``publish_to`` (a leaderboards folder) copies every run's files there once the whole
    sweep is finished; it needs at least 3 seeds per (algorithm, env, profile).
    """
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; use one of {BACKENDS}")
    workers = cores() if workers is None else workers
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if cpus_per_run < 1:
        raise ValueError(f"cpus_per_run must be >= 1, got {cpus_per_run}")
    out = Path(out)
    runs = list(runs)
    if publish_to is not None:
        groups: dict[tuple, set[int]] = {}
        for r in runs:
            groups.setdefault((r.algo, r.env_id, r.profile), set()).add(r.seed)
        few = {k: v for k, v in groups.items() if len(v) < MIN_PUBLISHED_SEEDS}
        if few:
            (algo, env_id, profile), seeds = next(iter(few.items()))
            raise ValueError(
                f"publishing needs >= {MIN_PUBLISHED_SEEDS} training seeds per (algorithm, "
                f"env, profile); {algo} {env_id} {profile} has {sorted(seeds)} (--seeds 0 1 2)"
            )
    todo = [r for r in runs if status(r, out) != "done"]
    results: list[dict[str, Any]] = []
    bar = tqdm(
        total=len(runs),
        initial=len(runs) - len(todo),
        unit="run",
        desc="sweep",
        disable=not progress or backend == "local",
        smoothing=0.1,
    )
    stream = (
        _local(todo, out, workers, progress)
        if backend == "local"
        else _ray(todo, out, workers, address, cpus_per_run)
    )
    with bar:
        for meta in stream:
            results.append(meta)
            if on_result is not None:
                on_result(meta)
            bar.update()
    if publish_to is not None:
        for run in runs:
            publish(run, out, publish_to)
    return SweepSummary(len(runs), len(runs) - len(todo), len(todo), results)
