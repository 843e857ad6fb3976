"""The batch's JSON Lines file: resumable, append-only, one whole line per finished task.

Lines are appended by the batch's main process only, each with one ``write`` followed by
``fsync`` (:func:`cxopt.grasp.append_jsonl`). On opening, the lines already there are read; a
torn last line (the writer was killed mid-write) is cut off so the file stays valid. A task may
have several lines (a failed task run again appends a new one): its *last* line is its record
(:func:`latest`), and decides whether the task is ``done`` or ``failed`` (status ``error``,
``timeout`` or ``crashed``, see :func:`is_failure`). An exclusive lock (``flock``) keeps two batches from writing the same file; a forked
worker closes its copy of the lock's descriptor, so a worker outliving a killed batch never
keeps the next run out.
"""

from __future__ import annotations

import fcntl
import json
import os
import weakref
from pathlib import Path

from ..errors import InputError, ResultFileError
from ..grasp import append_jsonl
from ..textfile import parse_json
from ..values import is_finite, shown
from .tasks import key_of, without_digest

# the types of a ``task`` section's key fields (None: a line of an older version without a digest)
_FIELD_TYPES = {"instance": (str,), "formulation": (str,), "starts": (int,), "seed": (int,),
                "digest": (str, type(None)), "index": (int,), "status": (str,)}
_FIELD_LOWEST = {"starts": 1, "seed": 0, "index": 0}
# a task line's status: a solved attempt (verified or not), or a task that did not finish
STATUSES = ("done", "error", "timeout", "crashed")


def read_lines(path: Path, repair: bool = False) -> list[dict]:
    """The complete lines of ``path`` (none if it does not exist). A last line without its
    newline is torn: dropped, and cut from the file when ``repair``. A bad complete line is a
    :class:`ResultFileError` naming its number: not JSON, or not of a batch line's structure
    (:func:`line_problem`)."""
    if not path.exists():
        return []
    if not path.is_file():                   # a folder, or a device (/dev/full reads without end)
        raise ResultFileError(path, "", "not a regular file: a batch file is read back and appended to")
    data = path.read_bytes()
    lines = data.split(b"\n")
    tail = lines.pop()                       # after the last newline: b"" unless torn
    out, good_end = [], 0
    for n, raw in enumerate(lines, 1):
        if raw.strip():
            try:
                text = raw.decode("utf-8")
            except UnicodeDecodeError as exc:
                raise ResultFileError(path, f"line {n}", f"not valid JSON ({exc})") from None
            line = parse_json(text, path, ResultFileError, f"line {n}")
            problem = line_problem(line)
            if problem:
                raise ResultFileError(path, f"line {n}", problem)
            out.append(line)
        good_end += len(raw) + 1
    if tail and repair:
        with open(path, "r+b") as f:
            f.truncate(good_end)
            os.fsync(f.fileno())
    return out


def line_problem(line) -> str | None:
    """What is wrong with the structure of a batch line (None if nothing): it must be a JSON
    object, and its ``task`` section, if any, an object whose key fields (those it has) are of
    their types: ``instance``, ``formulation`` strings, ``digest`` a string, ``starts`` ≥ 1,
    ``seed`` and ``index`` ≥ 0 whole numbers, ``status`` one of :data:`STATUSES`, ``wall_time``
    a finite number ≥ 0 [s]."""
    if not isinstance(line, dict):
        return f"must be a JSON object, got {_kind(line)}"
    if "task" not in line:
        return None
    task = line["task"]
    if not isinstance(task, dict):
        return f"task: must be a JSON object, got {_kind(task)}"
    for k, types in _FIELD_TYPES.items():
        if k not in task:
            continue
        v = task[k]
        if isinstance(v, bool) or not isinstance(v, types):
            what = "a whole number" if int in types else "a string"
            return f"task.{k}: must be {what}, got {json.dumps(v)[:60]}"
        if k in _FIELD_LOWEST and v < _FIELD_LOWEST[k]:
            return f"task.{k}: must be >= {_FIELD_LOWEST[k]}, got {shown(v)}"
    if "status" in task and task["status"] not in STATUSES:
        return f"task.status: must be one of {', '.join(STATUSES)}, got {shown(task['status'])}"
    if "wall_time" in task and not (is_finite(task["wall_time"]) and task["wall_time"] >= 0):
        return f"task.wall_time: must be a finite number >= 0 [s], got {shown(task['wall_time'])}"
    return None


def _kind(value) -> str:
    return {dict: "an object", list: "a list", str: "a string", type(None): "null", bool: "a boolean"}.get(
        type(value), "a number")


def line_key(line: dict) -> tuple | None:
    """The task key of a batch line, or None for a line without a (complete) ``task`` section."""
    try:
        return key_of(line["task"])
    except (KeyError, TypeError):
        return None


def name_key(line: dict) -> tuple | None:
    """A batch line's task key without its content digest (None for a line without a task):
    the same task by name, whatever the content."""
    k = line_key(line)
    return None if k is None else without_digest(k)


def is_failure(line: dict) -> bool:
    """Whether a line records a task that did not finish (error, timeout, crash): a placeholder
    without a grasp (:func:`cxopt.batch.work.failure_line`), not a solved attempt that failed."""
    task = line.get("task")
    return isinstance(task, dict) and task.get("status", "done") != "done"


def last_index(lines: list[dict], key=None) -> dict[tuple, int]:
    """Task key -> the index of its last line, in the order the keys first appear; lines
    without a key are left out. ``key``: the key of a line (default :func:`line_key`)."""
    key = key or line_key
    last: dict[tuple, int] = {}
    for i, ln in enumerate(lines):
        k = key(ln)
        if k is not None:
            last[k] = i                      # a dict keeps the key's first position
    return last


def latest(lines: list[dict]) -> list[dict]:
    """The last line of each task key (:func:`last_index`)."""
    return [lines[i] for i in last_index(lines).values()]


_OPEN: "weakref.WeakSet[Sink]" = weakref.WeakSet()


def _drop_locks_in_child() -> None:
    for sink in list(_OPEN):
        if sink._lock is not None:
            sink._lock.close()               # this process's descriptor only: the parent keeps the lock
            sink._lock = None


os.register_at_fork(after_in_child=_drop_locks_in_child)


class Sink:
    """The output file of one batch: ``done`` and ``failed`` keys (by each task's last line),
    :meth:`write` a line; a context manager holding the file's lock."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._lock = None
        self.lines: list[dict] = []
        self.done: set[tuple] = set()
        self.failed: set[tuple] = set()

    def __enter__(self) -> "Sink":
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._lock = open(self.path, "ab")
        except OSError as exc:
            raise InputError(self.path, "--out", f"cannot write ({exc.strerror or exc})") from None
        try:
            fcntl.flock(self._lock.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._lock.close()
            raise InputError(self.path, "--out", "another batch is writing this file") from None
        _OPEN.add(self)
        self.lines = read_lines(self.path, repair=True)
        for ln in latest(self.lines):
            (self.failed if is_failure(ln) else self.done).add(line_key(ln))
        return self

    def write(self, line: dict) -> None:
        append_jsonl(self.path, line)
        self.lines.append(line)
        key = line_key(line)
        self.done.discard(key)
        self.failed.discard(key)
        (self.failed if is_failure(line) else self.done).add(key)

    def __exit__(self, *exc) -> None:
        if self._lock is not None:
            self._lock.close()
            self._lock = None
