"""The records file: one JSON object per episode, one per line, appended atomically.

Each record is written with a single ``write`` of one complete line on a file opened
for appending, then ``fsync``-ed, so a record is either in the file whole or not at all.
A run killed in the middle of a write can leave a torn last line without its newline;
the next run that opens the file cuts it off before appending. One run at a time may
write a file (an exclusive lock); a second one is refused with a clear error.

Reading checks every record (``check_record``): a line that is not a whole episode
record (``{}``, a record with only its key fields, a field of the wrong type) is refused
with a ``ValueError`` naming the file and the line, so that it is neither counted as a
recorded episode by a resumed run nor read as one by the leaderboard.
"""

from __future__ import annotations

import fcntl
import json
import math
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from nocgym.bench.metrics import LEGACY_TASK_ERRORS

SCHEMA = 1  # the record format that this version writes and reads
_NUMBER = (int, float)


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: Any) -> bool:
    return isinstance(v, _NUMBER) and not isinstance(v, bool)


# Field -> (what it must be, check). ``return`` is None when it was not finite.
_FIELDS: dict[str, tuple[str, Any]] = {
    "schema": (f"an integer <= {SCHEMA}", lambda v: _is_int(v) and 1 <= v <= SCHEMA),
    "suite": ("a string", lambda v: isinstance(v, str)),
    "env_id": ("a non-empty string", lambda v: isinstance(v, str) and bool(v)),
    "profile": ("a non-empty string", lambda v: isinstance(v, str) and bool(v)),
    "policy": (
        "a table with a non-empty string name",
        lambda v: isinstance(v, dict) and isinstance(v.get("name"), str) and bool(v["name"]),
    ),
    "latency": (
        "'none', 'measured' or seconds >= 0",
        lambda v: v in ("none", "measured") or (_is_number(v) and math.isfinite(v) and v >= 0),
    ),
    "seed": ("an integer >= 0", lambda v: _is_int(v) and v >= 0),
    "episode": ("an integer >= 0", lambda v: _is_int(v) and v >= 0),
    "steps": ("an integer >= 0", lambda v: _is_int(v) and v >= 0),
    "return": ("a number or null", lambda v: v is None or _is_number(v)),
    "is_success": ("true or false", lambda v: isinstance(v, bool)),
    "failure": ("a string", lambda v: isinstance(v, str)),
    "error": ("a string or null", lambda v: v is None or isinstance(v, str)),
    "outcome": ("a table", lambda v: isinstance(v, dict)),
    "measured": ("a table", lambda v: isinstance(v, dict)),
}
# Fields a record may lack (records of older versions), checked when present.
_OPTIONAL: dict[str, tuple[str, Any]] = {
    "env_kwargs": (
        "a table with string keys",
        lambda v: isinstance(v, dict) and all(isinstance(k, str) for k in v),
    ),
    "versions": ("a table", lambda v: isinstance(v, dict)),
    "hardware": (
        "a table with string profile and sha256",
        lambda v: (
            isinstance(v, dict)
            and isinstance(v.get("profile"), str)
            and isinstance(v.get("sha256"), str)
        ),
    ),
    "lag": ("a table of numbers or null", lambda v: v is None or _numbers(v)),
}
# Tables inside ``measured`` that the leaderboard reads, checked when present.
_MEASURED: dict[str, tuple[str, Any]] = {
    "compute_s": ("a table of numbers", lambda v: _numbers(v)),
    "lag": ("a table of numbers", lambda v: _numbers(v)),
    "policy_stats": ("a table", lambda v: isinstance(v, dict)),
}


def _numbers(v: Any) -> bool:
    return isinstance(v, dict) and all(x is None or _is_number(x) for x in v.values())


def check_record(record: Any, where: str) -> dict[str, Any]:
    """``record`` if it is a whole episode record; else ``ValueError`` naming ``where``."""
    if not isinstance(record, dict):
        raise ValueError(f"{where}: a record must be a JSON object, got {type(record).__name__}")
    missing = [k for k in _FIELDS if k not in record]
    if missing:
        raise ValueError(
            f"{where}: not a whole episode record (missing {', '.join(missing)}); "
            "remove the line, or the file if it is not a records file"
        )
    for table in (_FIELDS, _OPTIONAL):
        for key, (what, ok) in table.items():
            if key in record and not ok(record[key]):
                raise ValueError(f"{where}: {key} must be {what}, got {record[key]!r}")
    for key, (what, ok) in _MEASURED.items():
        value = record["measured"].get(key)
        if value is not None and not ok(value):
            raise ValueError(f"{where}: measured.{key} must be {what}, got {value!r}")
    outcome = record["outcome"]
    metric = outcome.get("task_error_metric")
    if metric is not None and not (isinstance(metric, str) and metric in outcome):
        raise ValueError(f"{where}: outcome.task_error_metric {metric!r} names no outcome key")
    for key in ("task_error", metric, *LEGACY_TASK_ERRORS):  # what the leaderboard averages
        value = outcome.get(key) if key else None
        if value is not None and not _is_number(value):
            raise ValueError(f"{where}: outcome.{key} must be a number, got {value!r}")
    return record


def jsonable(value: Any) -> Any:
    """``value`` with numpy scalars and arrays as Python ones and non-finite floats as None."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if value is None or isinstance(value, bool | int | float | str):
        return value
    return str(value)


def read_records(path: str | Path) -> list[dict[str, Any]]:
    """Every complete record of ``path`` (a torn last line is not a record).

    Raises ``ValueError`` naming the file and line of a line that is not JSON or not a
    whole episode record (``check_record``).
    """
    path = Path(path)
    if not path.exists():
        return []
    try:
        data = path.read_bytes()
    except OSError as e:
        raise ValueError(f"records file {path}: {e.strerror}") from None
    end = data.rfind(b"\n") + 1  # past the last complete line
    out = []
    for number, line in enumerate(data[:end].splitlines(), 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise ValueError(f"{path}, line {number}: not a JSON record ({e})") from None
        out.append(check_record(record, f"{path}, line {number}"))
    return out


class RecordStore:
    """Appends episode records to one JSON-lines file, for one run at a time."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._fd: int | None = None

    @contextmanager
    def open(self) -> Iterator[RecordStore]:
        """Locks the file for this run and cuts off a torn last line of a killed one."""
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_APPEND, 0o644)
        except OSError as e:
            raise ValueError(f"records file {self.path}: {e.strerror}") from None
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise RuntimeError(f"another run is writing {self.path}; wait for it") from None
            size = os.fstat(fd).st_size
            if size:
                data = self.path.read_bytes()
                keep = data.rfind(b"\n") + 1
                if keep != size:
                    os.ftruncate(fd, keep)
            self._fd = fd
            yield self
        finally:
            self._fd = None
            os.close(fd)  # releases the lock

    def load(self) -> list[dict[str, Any]]:
        return read_records(self.path)

    def append(self, record: dict[str, Any]) -> None:
        """Writes ``record`` as one line, whole, and makes it durable."""
        if self._fd is None:
            raise RuntimeError("open() the store before appending")
        line = (json.dumps(jsonable(record), sort_keys=True, allow_nan=False) + "\n").encode()
        view = memoryview(line)
        while view:  # a regular file takes it in one write; loop in case it does not
            view = view[os.write(self._fd, view) :]
        os.fsync(self._fd)
