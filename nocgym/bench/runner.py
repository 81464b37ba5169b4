"""Runs a suite: checks it, skips what the records file already has, runs the rest.

Backends: ``local`` runs episodes in a process pool on this machine (in this process
for one worker); ``ray`` sends the same tasks to a Ray cluster (``address=None`` starts
a local one). Only the driver writes the records file, one record per finished episode,
so a killed run loses at most the episodes in flight, and a resumed run (the same
command again) runs exactly the missing ones. Every episode's result depends only on
its task, so the records do not depend on the backend, the number of workers or the
order in which episodes finish; only the ``measured`` part of a record (compute and wall
times, the worker) does.

Stopping: SIGINT (Ctrl-C) and SIGTERM stop a run cleanly. The driver stops taking
results, ends its workers (SIGTERM, then SIGKILL after two seconds) and raises
``Interrupted``; a record being appended when the signal comes is finished first, so
the records file holds whole records only and the same command resumes it. Workers
ignore SIGINT (a terminal sends it to the whole process group; the driver decides) and,
on Linux, get SIGTERM when the driver dies, so that not even a SIGKILL of the driver
leaves them running.
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from tqdm import tqdm

from nocgym.bench.episode import run_task
from nocgym.bench.records import RecordStore
from nocgym.bench.suite import Suite, Task, env_options, record_key

BACKENDS = ("local", "ray")
MAX_WORKERS = 1024


@dataclass(frozen=True)
class RunSummary:
    """What a run did: episodes in the suite, already recorded, run now, failed."""

    records: Path
    total: int
    skipped: int
    ran: int
    failed: int
    errors: int


class Interrupted(KeyboardInterrupt):
    """A run stopped by SIGINT or SIGTERM. Every finished episode is in the records file;
    ``summary`` says how many (``ran``: recorded by this run before it stopped)."""

    def __init__(self, signum: int, summary: RunSummary | None = None) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum, self.summary = signum, summary

    @property
    def exit_code(self) -> int:
        """The shell's code for a process ended by the signal: 130 SIGINT, 143 SIGTERM."""
        return 128 + self.signum


STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class _Stop:
    """SIGINT and SIGTERM as one ``Interrupted``, raised at once or, inside ``deferred()``
    (appending a record), right after it; later signals while stopping are ignored."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self.raised = self.deferring = False

    def handler(self, signum: int, frame: Any) -> None:
        if self.signum is not None:
            return  # already stopping: let the cleanup finish
        self.signum = signum
        if not self.deferring:
            self.raised = True
            raise Interrupted(signum)

    @contextlib.contextmanager
    def deferred(self) -> Iterator[None]:
        self.deferring = True
        try:
            yield
        finally:
            self.deferring = False
        if self.signum is not None and not self.raised:
            self.raised = True
            raise Interrupted(self.signum)

    def reinstall(self) -> None:
        """The handlers again, over those a library put in their place (Ray's driver exits
        on SIGTERM), so that the run stops as it does locally."""
        if threading.current_thread() is threading.main_thread():
            for s in STOP_SIGNALS:
                signal.signal(s, self.handler)

    @contextlib.contextmanager
    def installed(self) -> Iterator[_Stop]:
        """The handlers, for the duration (only the main thread can have them)."""
        if threading.current_thread() is not threading.main_thread():
            yield self
            return
        old = {s: signal.signal(s, self.handler) for s in STOP_SIGNALS}
        try:
            yield self
        finally:
            for s, h in old.items():
                signal.signal(s, h)


def _worker_init(driver: int) -> None:
    """Runs first in every pool worker: leave SIGINT to the driver, die with it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != driver:  # the driver died before prctl took effect
        os._exit(1)


def _end_workers(pool: ProcessPoolExecutor) -> None:
    """Ends ``pool`` now: pending episodes cancelled, workers terminated, then killed."""
    procs = list((getattr(pool, "_processes", None) or {}).values())  # no public handle <3.14
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        with contextlib.suppress(OSError, ValueError):
            proc.terminate()
    for proc in procs:
        with contextlib.suppress(OSError, ValueError, AssertionError):
            proc.join(timeout=2.0)
            if proc.is_alive():
                proc.kill()
                proc.join(timeout=1.0)
    pool.shutdown(wait=True)  # joins the executor's own thread, which sees the workers gone


def identity_fields(identity: dict[str, Any]) -> dict[str, Any]:
    """The parts of a policy identity that must match for records to be comparable."""
    keys = ("kind", "class", "kwargs", "sha256", "estimator", "estimator_kwargs")
    return {k: identity.get(k) for k in keys}


def preflight(suite: Suite) -> dict[tuple[str, str], dict[str, Any]]:
    """Builds every env (each profile, each row's env options) and every policy once,
    before any episode.

    Raises ``ValueError`` naming the env, profile or policy that cannot be built: an
    unknown profile or env option, a missing or unloadable policy file, a class that
    does not import. Returns the policy identity per (env id, policy name, training seed).
    """
    identities = {}
    for env_id in suite.envs:
        specs = [s for s in suite.policies if s.applies_to(env_id)]
        for spec in {env_options(s.env_kwargs): s for s in specs}.values():
            for profile in suite.profiles[1:]:  # the first one is built for every policy below
                spec.make_env(env_id, profile).close()
        for spec in specs:
            for seed in range(max(1, len(spec.training_seeds))):  # one per training run
                env = spec.make_env(env_id, suite.profiles[0])
                try:
                    policy = spec.build(env, env_id, seed)
                except ValueError as e:
                    raise ValueError(f"policy {spec.name!r} on {env_id}: {e}") from None
                finally:
                    env.close()
                key = (env_id, spec.name, policy.identity.get("training_seed"))
                identities[key] = policy.identity
    return identities


def _local(tasks: list[Task], workers: int) -> Iterator[dict[str, Any]]:
    workers = min(workers, len(tasks))  # no idle processes
    if workers <= 1:
        for task in tasks:
            yield run_task(task)
        return
    # spawn: a fresh interpreter per worker, safe with torch and MuJoCo already loaded here
    ctx = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(
        max_workers=workers, mp_context=ctx, initializer=_worker_init, initargs=(os.getpid(),)
    )
    try:
        queue = iter(tasks)
        pending = set()
        for task in queue:  # keep every worker busy, a few tasks ahead, not all at once
            pending.add(pool.submit(run_task, task))
            if len(pending) >= 4 * workers:
                break
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                yield future.result()
                nxt = next(queue, None)
                if nxt is not None:
                    pending.add(pool.submit(run_task, nxt))
    except BaseException:  # a signal, a closed generator, a dead worker: end them all now
        _end_workers(pool)
        raise
    pool.shutdown(wait=True)


def _ray(
    tasks: list[Task], workers: int, address: str | None, on_init: Callable[[], None]
) -> Iterator[dict[str, Any]]:
    from nocgym.cluster import connect_ray

    ray, started_here = connect_ray(workers, address)
    if started_here:
        on_init()  # ray.init put its own SIGTERM handler in place of the run's
    remote = ray.remote(num_cpus=1, max_retries=0)(run_task)
    pending = []
    try:
        queue = iter(tasks)
        limit = 4 * max(1, int(ray.cluster_resources().get("CPU", workers)))
        pending = [remote.remote(t) for _, t in zip(range(limit), queue, strict=False)]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            yield ray.get(done[0])
            nxt = next(queue, None)
            if nxt is not None:
                pending.append(remote.remote(nxt))
    finally:
        if started_here:
            # Shutting down the cluster started here ends its workers. Cancelling first
            # would race Ray's own completion callbacks, a race that aborts the driver.
            ray.shutdown()
        else:  # someone else's cluster: end the episodes still running, leave the rest
            for ref in pending:
                with contextlib.suppress(Exception):
                    ray.cancel(ref, force=True)


def run_suite(
    suite: Suite,
    records: str | Path,
    *,
    backend: str = "local",
    workers: int | None = None,
    address: str | None = None,
    progress: bool = True,
    on_record: Callable[[dict[str, Any]], None] | None = None,
) -> RunSummary:
    """Runs the episodes of ``suite`` that ``records`` does not hold yet, appending each.

    Everything is checked before the first episode: the suite's envs, profiles and
    policies build, and the records already in the file were made by the same policies
    (same file hash or class), so that a resumed run never mixes two of them. SIGINT and
    SIGTERM (in the main thread) raise ``Interrupted`` once the workers are ended, with
    the records file holding every episode finished until then.
    """
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; use one of {BACKENDS}")
    if workers is None:
        workers = min(len(os.sched_getaffinity(0)), 8)
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= MAX_WORKERS:
        raise ValueError(f"workers must be an integer in [1, {MAX_WORKERS}], got {workers!r}")
    with _Stop().installed() as stop:
        identities = preflight(suite)
        tasks = suite.tasks()
        store = RecordStore(records)
        with store.open():
            done = {}
            for r in store.load():
                done[record_key(r)] = r
            wanted = {t.key for t in tasks}
            for key, r in done.items():
                if key not in wanted:
                    continue
                policy = r["policy"]
                now = identities.get((r["env_id"], policy["name"], policy.get("training_seed")))
                if now is not None and identity_fields(now) != identity_fields(r["policy"]):
                    raise ValueError(
                        f"{store.path} holds episodes of policy {r['policy']['name']!r} on "
                        f"{r['env_id']} made with {identity_fields(r['policy'])}, but the suite "
                        f"now builds {identity_fields(now)}; write to a new records file"
                    )
            todo = [t for t in tasks if t.key not in done]
            summary = RunSummary(Path(records), len(tasks), len(tasks) - len(todo), 0, 0, 0)
            runs: Iterator[dict[str, Any]] = (
                _local(todo, workers)
                if backend == "local"
                else _ray(todo, workers, address, stop.reinstall)
            )
            bar = tqdm(
                total=len(tasks),
                initial=len(tasks) - len(todo),
                unit="episode",
                desc=suite.name,
                disable=not progress,
                smoothing=0.1,
            )
            try:
                with bar, contextlib.closing(runs):  # closing ends the workers on any exit
                    for record in runs:
                        with stop.deferred():  # a signal now waits for the record to be whole
                            store.append(record)
                            summary = replace(
                                summary,
                                ran=summary.ran + 1,
                                failed=summary.failed + (not record["is_success"]),
                                errors=summary.errors + (record["error"] is not None),
                            )
                        if on_record is not None:
                            on_record(record)
                        bar.update()
                        if record["error"] is not None:
                            bar.write(
                                f"{record['env_id']} {record['policy']['name']} seed "
                                f"{record['seed']}: {record['error']}"
                            )
            except Interrupted as e:
                e.summary = summary
                raise
            except BrokenProcessPool:
                if stop.signum is None:  # a worker died by itself (out of memory, a crash)
                    raise
                raise Interrupted(stop.signum, summary) from None  # the signal reached it too
    return summary
