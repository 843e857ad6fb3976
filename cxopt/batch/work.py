"""What a worker does with a task, and the record of a task that failed.

:func:`run_task` solves one start with a :class:`~cxopt.pipeline.Pipeline` kept in a
per-process cache (one per instance source, content digest, formulation, K and seed; the
instance is loaded once per process and digest, so a file edited between two batches of one
process is read again), so a worker builds the warm starts and the compiled NLP once, not per
task. A worker checks that what it read has the task's content digest (:func:`check_digest`):
a file edited while the batch runs makes its tasks fail, not write results under the old key.
Warm starts handed over by :func:`install_starts` (computed once by the batch's main process,
see :mod:`cxopt.batch.prepare`) are used instead of computing them: they are deterministic in
(instance, K, seed).
The line it returns is the attempt's grasp record (``Grasp.to_dict()``) plus a ``task``
section: the key fields, ``status`` (``done``, or ``error`` / ``timeout`` / ``crashed`` for
:func:`failure_line`), ``worker`` (host:pid), ``wall_time`` [s], ``finished`` (Unix time [s]),
``max_rss_mb`` (the worker's peak resident memory [MiB]), ``message``, and for solved tasks
``setup_time`` [s], the time this task spent creating the worker's pipeline (None when it was
already cached: at most once per worker and settings; never when the main process built it
before forking the worker), and ``cpu_time`` [s], the worker process's CPU time during the task
(below ``wall_time`` when the machine is busy with other work).
"""

from __future__ import annotations

import os
import resource
import socket
import time
from collections import OrderedDict

from . import faults
from .tasks import Task

PIPELINE_CACHE_SIZE = 8
_INSTANCES: dict[tuple, object] = {}
_PIPELINES: OrderedDict[tuple, object] = OrderedDict()
_STARTS: dict[tuple, list] = {}


def worker_id() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def max_rss_mb() -> float:
    """Peak resident memory of this process [MiB] (Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def instance_of(source: str, digest: str = ""):
    """The instance loaded from ``source``, once per process and content ``digest``."""
    from ..instance import load_instance

    if (source, digest) not in _INSTANCES:
        _INSTANCES[(source, digest)] = load_instance(source)
    return _INSTANCES[(source, digest)]


def starts_key(task: Task) -> tuple:
    """What a task's warm starts depend on: (source, digest, K, seed)."""
    return (task.source, task.digest, task.starts, task.seed)


def warm_starts(task: Task) -> list:
    """The warm starts of the task's settings, computed here (a fresh pipeline, not cached)."""
    from ..pipeline import Pipeline

    return Pipeline(instance_of(task.source, task.digest), task.formulation, task.starts, task.seed).starts


def install_starts(starts: dict[tuple, list]) -> None:
    """Hand this process warm starts computed elsewhere, {:func:`starts_key`: [WarmStart]}:
    pipelines created from now on use them instead of computing their own."""
    _STARTS.update(starts)


def known_starts(task: Task) -> list | None:
    """The task's warm starts if this process has them (installed, or in a cached pipeline)."""
    if starts_key(task) in _STARTS:
        return _STARTS[starts_key(task)]
    for (source, digest, _, k, seed), pipe in _PIPELINES.items():
        if (source, digest, k, seed) == starts_key(task):
            return pipe.starts
    return None


def new_pipeline(task: Task):
    """A :class:`~cxopt.pipeline.Pipeline` for the task's settings, with the installed warm starts
    if any (set as the value of its cached ``starts``)."""
    from ..pipeline import Pipeline

    instance = instance_of(task.source, task.digest)
    check_digest(task, instance)
    pipe = Pipeline(instance, task.formulation, task.starts, task.seed)
    given = _STARTS.get(starts_key(task))
    if given is not None:
        pipe.__dict__["starts"] = given            # a cached_property reads its value from __dict__
    return pipe


def check_digest(task: Task, instance) -> None:
    """Raise :class:`~cxopt.errors.InputError` when what this process read for ``task`` has
    another content digest than the task's (an instance, formulation, URDF or mesh file edited
    since the batch started, or another copy on a remote worker): the task fails instead of
    writing a result under the wrong key. Tasks without a digest are not checked."""
    if not task.digest:
        return
    from ..errors import InputError
    from ..nlp.formulation import load_formulation
    from .digest import content_digest

    now = content_digest(instance, load_formulation(task.formulation))
    if now != task.digest:
        raise InputError(task.source, "", f"its content (or its formulation {task.formulation}'s) changed after "
                                          f"the batch started (digest {now}, the batch's {task.digest}); "
                                          "run the batch again")


def pipeline_for(task: Task) -> tuple[object, float | None]:
    """The process's :class:`~cxopt.pipeline.Pipeline` for the task's settings (LRU cache), and
    the seconds spent creating it (instance, warm starts, NLP build) — None when it was cached."""
    key = (task.source, task.digest, task.formulation, task.starts, task.seed)
    pipe = _PIPELINES.get(key)
    if pipe is not None:
        _PIPELINES.move_to_end(key)
        return pipe, None
    t0 = time.perf_counter()
    pipe = new_pipeline(task)
    if pipe.starts:
        pipe.nlp                                   # noqa: B018 - build (or load) the compiled NLP now
        if pipe.fallback is not None:              # and the fallback formulation's: a task's time is its solves
            pipe.fallback.nlp                      # noqa: B018
    _PIPELINES[key] = pipe
    while len(_PIPELINES) > PIPELINE_CACHE_SIZE:
        _PIPELINES.popitem(last=False)
    return pipe, time.perf_counter() - t0


def task_section(task: Task, status: str, wall_time: float, worker: str, message: str = "") -> dict:
    return {**task.fields(), "status": status, "worker": worker, "wall_time": float(wall_time),
            "finished": time.time(), "max_rss_mb": max_rss_mb(), "message": message}


def run_task(task: Task) -> dict:
    """Solve and verify start ``task.index``; the line for the batch file (see module doc)."""
    t0, c0 = time.perf_counter(), time.process_time()
    faults.inject(task)
    pipe, setup = pipeline_for(task)
    n = len(pipe.starts)
    if task.index >= n:
        raise IndexError(f"start {task.index} does not exist: the warm starter found {n} of {task.starts}")
    attempt = pipe.attempt(task.index)
    line = attempt.grasp.to_dict()
    line["task"] = task_section(task, "done", time.perf_counter() - t0, worker_id())
    line["task"].update(setup_time=setup, cpu_time=time.process_time() - c0)
    return line


def failure_line(instance, task: Task, status: str, message: str, wall_time: float, worker: str) -> dict:
    """The line of a task that raised, timed out or crashed: a failed grasp record at the
    instance's nominal configuration, ``verification.reasons = ["task <status>: <message>"]``."""
    from ..cxspace import CXSpace
    from ..grasp import make_grasp

    space = CXSpace(instance)
    cfg = space.point(space.nominal())
    reason = f"task {status}: {message}"
    grasp = make_grasp(cfg, [], {"measure": instance.quality_measure, "value": 0.0},
                       {"passed": False, "max_penetration": None, "reasons": [reason]},
                       {"method": "nlp", "formulation": task.formulation, "status": f"task_{status}",
                        "success": False, "iterations": 0, "time": float(wall_time), "seed": task.seed,
                        "start": task.index})
    line = grasp.to_dict()
    line["task"] = task_section(task, status, wall_time, worker, message)
    line["task"]["max_rss_mb"] = None      # the parent's memory says nothing about the worker
    return line
