"""`nocgym bench` stopped by SIGTERM or Ctrl-C: workers ended at once, one line, whole
records, and the same command resumes to exactly the records of an uninterrupted run."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from bench_helpers import by_key

from nocgym.bench import load_suite, read_records, run_suite

ROOT = Path(__file__).resolve().parents[1]
SUITE = """
name = "stop"
envs = ["nocgym/Joint-v0"]
profiles = ["nominal"]
seeds = 10

[[policies]]
name = "zero"
kind = "zero"

[[policies]]
name = "reference"
kind = "reference"
"""


@pytest.fixture(scope="module")
def suite_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("stop") / "stop.toml"
    path.write_text(SUITE)
    return path


@pytest.fixture(scope="module")
def uninterrupted(suite_file):
    out = suite_file.parent / "whole.jsonl"
    run_suite(load_suite(suite_file), out, workers=1, progress=False)
    return by_key(read_records(out))


def children(pid: int, deep: bool = False) -> list[int]:
    """The processes ``pid`` started (pool workers, multiprocessing's resource tracker),
    and with ``deep`` theirs too (Ray's raylet, its workers)."""
    out = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        for child in map(int, (task / "children").read_text().split()):
            out += [child, *(children(child, True) if deep else [])]
    return out


def running(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return False
    return state != "Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize(
    ("sig", "group", "code", "backend"),
    [
        (signal.SIGTERM, False, 143, "local"),  # `kill PID`: only the driver gets it
        (signal.SIGINT, True, 130, "local"),  # Ctrl-C in a terminal: the whole process group
        (signal.SIGTERM, False, 143, "ray"),  # ray.init's own SIGTERM handler is replaced
    ],
)
def test_a_stopped_run_ends_its_workers_says_one_line_and_resumes_exactly(
    sig, group, code, backend, suite_file, uninterrupted, tmp_path
):
    if backend == "ray":
        pytest.importorskip("ray")
    records = tmp_path / "stop.jsonl"
    cmd = [sys.executable, "-m", "nocgym.cli", "bench", str(suite_file), "--records"]
    cmd += [str(records), "--workers", "2", "--no-leaderboard", "--quiet", "--backend", backend]
    proc = subprocess.Popen(
        cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True
    )
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if records.exists() and records.read_bytes().count(b"\n") >= 2:
                break
            time.sleep(0.01)
        assert proc.poll() is None, proc.stderr.read().decode()
        kids = children(proc.pid, deep=True)
        if backend == "local":
            # Two workers and the resource tracker, and at times a short-lived process a
            # worker starts: every one of them must be gone after the signal (below).
            assert len(kids) >= 3
        started = time.monotonic()
        (os.killpg if group else os.kill)(proc.pid, sig)
        _, err = proc.communicate(timeout=10)  # EOF: no worker holds the pipes any more
        took = time.monotonic() - started
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    limit = 5 if backend == "local" else 20  # Ray's own shutdown takes seconds
    assert proc.returncode == code and took < limit, (proc.returncode, took, err)
    lines = err.decode().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"nocgym bench: stopped by {sig.name}; ")
    assert lines[0].endswith(f"episodes recorded in {records}; the same command resumes")
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and any(running(k) for k in kids):
        time.sleep(0.05)
    assert not [k for k in kids if running(k)], "a worker or the resource tracker outlived it"
    data = records.read_bytes()
    assert data.endswith(b"\n")  # whole records only
    done = len(read_records(records))
    assert 2 <= done < len(uninterrupted)
    assert f"{done} of {len(uninterrupted)} episodes recorded" in lines[0]
    summary = run_suite(load_suite(suite_file), records, workers=1, progress=False)
    assert (summary.skipped, summary.ran) == (done, len(uninterrupted) - done)
    assert by_key(read_records(records)) == uninterrupted


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG")
def test_workers_do_not_outlive_a_killed_driver(suite_file, tmp_path):
    records = tmp_path / "stop.jsonl"
    cmd = [sys.executable, "-m", "nocgym.cli", "bench", str(suite_file), "--records"]
    cmd += [str(records), "--workers", "2", "--no-leaderboard", "--quiet"]
    proc = subprocess.Popen(
        cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if records.exists() and records.read_bytes().count(b"\n") >= 1:
            break
        time.sleep(0.01)
    kids = children(proc.pid)
    os.kill(proc.pid, signal.SIGKILL)  # no handler runs: the workers must notice alone
    proc.wait()
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and any(running(k) for k in kids):
        time.sleep(0.05)
    left = [k for k in kids if running(k)]
    for k in left:  # do not leave them to the next test
        os.kill(k, signal.SIGKILL)
    assert len(kids) == 3 and not left
