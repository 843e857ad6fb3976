"""The ``process`` executor: a small pool of worker processes with per-task deadlines.

Each worker is a ``multiprocessing`` process with its own pipe, running one task at a time. It
is forked where the platform can (``fork``: it starts at once with this process's imports and
caches, e.g. the compiled NLP of :mod:`cxopt.batch.prepare`; a replacement too), else spawned;
``init`` (a picklable callable) runs in each worker before its first task. A worker past its
task's deadline is killed (SIGKILL) and replaced; a worker that dies is replaced too; the task is
reported as a :class:`~cxopt.batch.executor.Failure` either way. Pipes are per worker, so
killing one never corrupts another's channel. Workers ignore SIGINT: on Ctrl-C the main process
stops them. A worker keeps its caches (instances, compiled NLPs) for its whole life.
"""

from __future__ import annotations

import multiprocessing as mp
import signal
import socket
import time
from collections import deque
from multiprocessing.connection import wait
from typing import Callable, Iterable, Iterator

from .executor import FORK, Failure, error_message, run_init
from .work import run_task

SHUTDOWN_WAIT = 5.0   # [s] a worker gets to exit before it is killed


def _worker_main(conn, fn: Callable, init: Callable | None = None) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    run_init(init)
    while True:
        try:
            task = conn.recv()
        except EOFError:
            return
        if task is None:
            return
        try:
            msg = ("ok", fn(task))
        except Exception as exc:                 # reported to the main process, worker lives on
            msg = ("error", error_message(exc))
        conn.send(msg)


class _Worker:
    def __init__(self, ctx, fn: Callable, init: Callable | None = None):
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_worker_main, args=(child, fn, init), daemon=True)
        self.proc.start()
        child.close()
        self.task = None
        self.started = 0.0
        self.name = f"{socket.gethostname()}:{self.proc.pid}"

    def give(self, task) -> None:
        self.task, self.started = task, time.perf_counter()
        self.conn.send(task)

    def kill(self) -> None:
        if self.proc.is_alive():
            self.proc.kill()
        self.proc.join()
        self.conn.close()

    def stop(self) -> None:
        try:
            self.conn.send(None)
        except OSError:
            pass
        self.proc.join(SHUTDOWN_WAIT)
        self.kill()


def default_start_method() -> str:
    return "fork" if FORK else "spawn"


class ProcessExecutor:
    """``workers`` worker processes; a task may run ``time_limit`` seconds (None: no limit).
    ``inherits``: the workers are forked, so they inherit what this process prepared."""

    name = "process"

    def __init__(self, workers: int = 2, time_limit: float | None = None, fn: Callable = run_task,
                 start_method: str | None = None):
        self.workers, self.time_limit, self.fn = int(workers), time_limit, fn
        self.start_method = start_method or default_start_method()
        self.ctx = mp.get_context(self.start_method)
        self.inherits = self.start_method == "fork"

    def run(self, tasks: Iterable, init: Callable | None = None) -> Iterator[tuple]:
        queue = deque(tasks)
        new = lambda: _Worker(self.ctx, self.fn, init)  # noqa: E731
        pool = [new() for _ in range(min(self.workers, len(queue)))]
        try:
            while True:
                for i, w in enumerate(pool):
                    if w.task is None and queue:
                        task = queue.popleft()
                        try:
                            w.give(task)
                        except OSError:                   # the worker died idle: the task counts as crashed
                            w.task = None
                            w.kill()
                            pool[i] = new()
                            yield task, Failure("crashed", "worker process ended before taking the task", w.name, 0.0)
                busy = [w for w in pool if w.task is not None]
                if not busy:
                    return
                timeout = None
                if self.time_limit:
                    timeout = max(0.0, min(w.started + self.time_limit for w in busy) - time.perf_counter())
                ready = set(wait([w.conn for w in busy] + [w.proc.sentinel for w in busy], timeout))
                for i, w in enumerate(pool):
                    if w.task is None:
                        continue
                    out, replace = self._outcome(w, ready)
                    if out is None:
                        continue
                    task, w.task = w.task, None
                    if replace:
                        w.kill()
                        pool[i] = new()
                    yield task, out
        finally:
            for w in pool:
                w.stop() if w.task is None else w.kill()

    def _outcome(self, w: _Worker, ready: set) -> tuple:
        """(outcome, replace the worker) of a finished task, or (None, False) while it runs."""
        elapsed = time.perf_counter() - w.started
        if w.conn in ready:
            try:
                status, value = w.conn.recv()
            except (EOFError, OSError):
                pass
            else:
                if status == "ok":
                    return value, False
                return Failure("error", value, w.name, elapsed), False
        if w.conn in ready or w.proc.sentinel in ready:
            w.proc.join(1.0)
            return Failure("crashed", f"worker process ended (exit code {w.proc.exitcode})", w.name, elapsed), True
        if self.time_limit and elapsed >= self.time_limit:
            return Failure("timeout", f"ran past the time limit of {self.time_limit:g} s", w.name, elapsed), True
        return None, False
