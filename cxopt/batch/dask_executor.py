"""The ``dask`` executor: the same tasks on a Dask distributed cluster.

With ``scheduler`` (``tcp://host:8786``) it connects to a running cluster (cxopt installed on
its workers, instance files visible to them); without, it starts a ``LocalCluster`` of
``workers`` processes with one thread each, forked from this process where the platform can (so
they start with its imports and caches, e.g. the compiled NLP of :mod:`cxopt.batch.prepare`).
Workers keep the per-process caches of :mod:`cxopt.batch.work`, so each builds the compiled NLP
at most once, not once per task. ``init`` runs on every worker through a worker plugin (also on
a worker that joins or is restarted later).

Time limit: the scheduler learns from worker heartbeats (every ~0.5 s) how long each task has
been running; a task past the limit is cancelled and its worker restarted through its nanny
(a worker without a nanny cannot be restarted: its thread stays busy until the task returns).
A worker that dies takes its task with it; Dask retries such a task on another worker
(``distributed.scheduler.allowed-failures``) and then reports it as crashed.
"""

from __future__ import annotations

import logging
import time
import uuid
from typing import Callable, Iterable, Iterator

import dask
from distributed.diagnostics.plugin import WorkerPlugin

from ..errors import InputError
from .executor import FORK, Failure, error_message, run_init
from .work import run_task

POLL = 0.25   # [s] longest wait for a finished task
CHECK = 1.0   # [s] between checks of overdue tasks
# A local cluster shares the machine with its workers: they skip the sampling profiler (every
# 10 ms) and the GIL monitor, which take CPU and the GIL from the solver thread; the periodic
# housekeeping of scheduler, nannies and workers runs less often (idle, 2 workers: 7.4 % of a
# core -> 1.6 %); no work stealing (one queue of like tasks, handed out as workers free up).
# Workers are forked; the settings are held for the whole run, so a restarted worker is too.
LOCAL_CONFIG = {"distributed.worker.profile.enabled": False,
                "distributed.admin.system-monitor.gil.enabled": False,
                "distributed.admin.system-monitor.interval": "5s",
                "distributed.admin.tick.interval": "500ms",
                "distributed.worker.memory.monitor-interval": "1s",
                "distributed.scheduler.work-stealing": False,
                **({"distributed.worker.multiprocessing-method": "fork"} if FORK else {})}


class InitPlugin(WorkerPlugin):
    """Runs ``init()`` on each worker when it joins (see the module doc)."""

    def __init__(self, init: Callable):
        self.init = init

    def setup(self, worker) -> None:
        run_init(self.init)


def _executing(dask_scheduler) -> dict:
    """On the scheduler: {task key: (worker address, seconds running)} from the last heartbeats."""
    return {ts.key: (ws.address, float(d)) for ws in dask_scheduler.workers.values()
            for ts, d in ws.executing.items()}


class DaskExecutor:
    """Tasks on a Dask cluster at ``scheduler`` or on a new ``LocalCluster`` of ``workers``."""

    name = "dask"

    def __init__(self, workers: int = 2, time_limit: float | None = None, scheduler: str | None = None,
                 fn: Callable = run_task):
        self.workers, self.time_limit, self.scheduler, self.fn = int(workers), time_limit, scheduler, fn
        self.inherits = not scheduler and FORK

    def _client(self):
        from distributed import Client, LocalCluster

        if self.scheduler:
            try:
                return Client(self.scheduler, timeout=30), None
            except (OSError, TimeoutError, ValueError) as exc:
                raise InputError("--scheduler", "", f"cannot connect to {self.scheduler} ({exc})") from None
        cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.CRITICAL)
        return Client(cluster), cluster

    def run(self, tasks: Iterable, init: Callable | None = None) -> Iterator[tuple]:
        tasks = list(tasks)
        if not tasks:
            return
        with dask.config.set({} if self.scheduler else LOCAL_CONFIG):
            yield from self._run(tasks, init)

    def _run(self, tasks: list, init: Callable | None) -> Iterator[tuple]:
        from distributed import wait

        client, cluster = self._client()
        tag = uuid.uuid4().hex[:8]
        plugin = f"cxopt-init-{tag}" if init is not None else None
        try:
            if plugin:
                client.register_plugin(InitPlugin(init), name=plugin)
            futures = {client.submit(self.fn, t, key=f"cxopt-{getattr(t, 'label', i)}-{tag}", pure=False): t
                       for i, t in enumerate(tasks)}
            by_key = {f.key: f for f in futures}
            pending = set(futures)
            checked = time.monotonic()
            while pending:
                try:
                    done, pending = wait(pending, timeout=POLL, return_when="FIRST_COMPLETED")
                except TimeoutError:
                    done = set()
                for f in done:
                    yield futures[f], self._outcome(f)
                    f.release()
                if self.time_limit and pending and time.monotonic() - checked >= CHECK:
                    checked = time.monotonic()
                    for f, failure in self._overdue(client, by_key, pending):
                        pending.discard(f)
                        yield futures[f], failure
        finally:
            if plugin and cluster is None:       # a shared cluster keeps no trace of this batch
                try:
                    client.unregister_worker_plugin(plugin)
                except Exception:                # noqa: BLE001 - best effort on the way out
                    pass
            client.close()
            if cluster is not None:
                cluster.close()

    @staticmethod
    def _outcome(f):
        if f.status == "finished":
            return f.result()
        exc = f.exception() if f.status == "error" else None
        crashed = type(exc).__name__ == "KilledWorker"
        return Failure("crashed" if crashed else "error",
                       error_message(exc) if exc is not None else f"future {f.status}", "dask", 0.0)

    def _overdue(self, client, by_key: dict, pending: set):
        """Cancel the pending tasks running past the limit and restart their workers."""
        out = []
        for key, (address, seconds) in client.run_on_scheduler(_executing).items():
            f = by_key.get(key)
            if f is None or f not in pending or seconds < self.time_limit:
                continue
            f.cancel()
            note = ""
            try:
                client.restart_workers([address], timeout=60)
            except Exception as exc:             # no nanny, or the restart failed: keep going
                note = f"; worker not restarted ({error_message(exc)})"
            out.append((f, Failure("timeout", f"ran past the time limit of {self.time_limit:g} s{note}",
                                   address, seconds)))
        return out
