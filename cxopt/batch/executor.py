"""Executors run task functions and yield each task with its outcome as it finishes.

Every executor has ``run(tasks, init=None) -> iterator of (task, outcome)`` where the outcome is
the task function's return value, or a :class:`Failure` when it raised (``error``), ran past the
time limit (``timeout``) or took its worker down (``crashed``). A failure never stops the run.
``init`` (a picklable callable, no arguments) runs once in each worker process before its first
task (and in a worker that replaces one); it may only save the tasks work, so an ``init`` that
raises is ignored (:func:`run_init`). ``inherits`` tells whether the workers start as copies of
this process (so they inherit its caches).

* ``serial`` (:class:`SerialExecutor`): in this process, one task at a time.
* ``process`` (:class:`~cxopt.batch.pool.ProcessExecutor`): worker processes, each killed and
  replaced when its task passes the limit.
* ``dask`` (:class:`~cxopt.batch.dask_executor.DaskExecutor`): a Dask distributed cluster.
"""

from __future__ import annotations

import multiprocessing as mp
import signal
import sys
import threading
import time
import traceback
from dataclasses import dataclass
from typing import Callable, Iterable, Iterator

from ..errors import InputError
from .work import run_task, worker_id

EXECUTORS = ("serial", "process", "dask")
# workers may be forked from this process (Linux; elsewhere fork is unsafe or missing: spawn)
FORK = sys.platform.startswith("linux") and "fork" in mp.get_all_start_methods()


@dataclass(frozen=True)
class Failure:
    """A task that did not return: ``status`` (error | timeout | crashed), a one-line ``message``,
    the ``worker`` it ran on and its ``wall_time`` [s]."""

    status: str
    message: str
    worker: str
    wall_time: float


def error_message(exc: BaseException) -> str:
    """``Type: message (file:line)`` of the innermost frame, on one line."""
    tb = traceback.extract_tb(exc.__traceback__)
    where = f" ({tb[-1].filename.rsplit('/', 1)[-1]}:{tb[-1].lineno})" if tb else ""
    return f"{type(exc).__name__}: {exc}{where}".replace("\n", " ")


def run_init(init: Callable | None) -> None:
    """Call a worker's ``init`` if any; an exception is ignored (the tasks run without it)."""
    if init is None:
        return
    try:
        init()
    except Exception:                            # noqa: BLE001 - see the module doc
        pass


class _Timeout(BaseException):
    pass


class SerialExecutor:
    """Tasks one after the other in this process. The time limit uses ``SIGALRM`` (main thread
    only): it stops Python code, but a call stuck inside compiled code ends only when it returns."""

    name = "serial"
    workers = 1
    inherits = True

    def __init__(self, time_limit: float | None = None, fn: Callable = run_task):
        self.time_limit, self.fn = time_limit, fn

    def run(self, tasks: Iterable, init: Callable | None = None) -> Iterator[tuple]:
        run_init(init)
        use_alarm = bool(self.time_limit) and threading.current_thread() is threading.main_thread()
        for task in tasks:
            t0 = time.perf_counter()
            old = None
            if use_alarm:
                old = signal.signal(signal.SIGALRM, _raise_timeout)
                signal.setitimer(signal.ITIMER_REAL, self.time_limit)
            try:
                out = self.fn(task)
            except _Timeout:
                out = Failure("timeout", f"ran past the time limit of {self.time_limit:g} s", worker_id(),
                              time.perf_counter() - t0)
            except Exception as exc:             # a failing task is recorded, the batch goes on
                out = Failure("error", error_message(exc), worker_id(), time.perf_counter() - t0)
            finally:
                if use_alarm:
                    signal.setitimer(signal.ITIMER_REAL, 0)
                    signal.signal(signal.SIGALRM, old)
            yield task, out


def _raise_timeout(signum, frame):
    raise _Timeout()


def make_executor(name: str, workers: int, time_limit: float | None, scheduler: str | None = None,
                  fn: Callable = run_task):
    """The executor ``name`` (one of :data:`EXECUTORS`) with ``workers`` workers."""
    if name == "serial":
        return SerialExecutor(time_limit, fn)
    if name == "process":
        from .pool import ProcessExecutor

        return ProcessExecutor(workers, time_limit, fn)
    if name == "dask":
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise InputError("--executor", "", "dask needs dask[distributed] (pip install 'cxopt[dist]')") from None
        from .dask_executor import DaskExecutor

        return DaskExecutor(workers, time_limit, scheduler, fn)
    raise ValueError(f"executor must be one of {EXECUTORS}, got {name!r}")
