"""Preparing a batch in its main process, before the workers take tasks.

The warm starts of the batch's first (instance, K, seed) group are computed once here, not once
per worker, and handed to every worker (:func:`cxopt.batch.work.install_starts`, run by the
executor's worker initialiser): they are deterministic in (instance, K, seed), so the grasps are
the same. When the workers are forked from this process (``serial``; ``process`` and the local
``dask`` cluster with the ``fork`` start method) the group's compiled NLP is built here as well,
while a forked helper computes the warm starts on another core: the workers inherit both and
start solving at once. Later groups are prepared by each worker, as before, so the start-up
stays bounded on a long list of instances. Best effort: on any error nothing is prepared and
each task meets (and reports) the error itself. Ctrl-C is not an error: the helper ignores
SIGINT (as the pool's workers do), this process stops it and the ``KeyboardInterrupt`` goes up
to the command, which prints one line and exits with 130, as in the solve phase.
"""

from __future__ import annotations

import multiprocessing as mp
import signal
from typing import Callable

from ..errors import CxoptError
from ..nlp.build import build_nlp
from . import work
from .executor import FORK, error_message
from .tasks import Task


class PrepareError(CxoptError):
    """The helper process computing the warm starts failed."""


def _child(send, fn: Callable, args: tuple) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # Ctrl-C reaches the whole process group: the parent handles it
    try:
        out = ("ok", fn(*args))
    except Exception as exc:                     # reported to the parent, which falls back
        out = ("error", error_message(exc))
    send.send(out)


class Forked:
    """``fn(*args)`` in a forked process that ignores SIGINT; :meth:`result` waits for its
    (pickled) value, :meth:`close` ends the process (killed if still running)."""

    def __init__(self, fn: Callable, *args):
        ctx = mp.get_context("fork")
        self._recv, send = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(target=_child, args=(send, fn, args), daemon=True)
        self._proc.start()
        send.close()

    def result(self):
        try:
            status, value = self._recv.recv()
        except EOFError:
            self._proc.join(1.0)
            raise PrepareError(f"helper process ended (exit code {self._proc.exitcode})") from None
        if status != "ok":
            raise PrepareError(value)
        return value

    def close(self) -> None:
        self._proc.join(1.0)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join()
        self._recv.close()


def prepare(tasks: list[Task], build: bool) -> dict[tuple, list]:
    """Prepare the group of ``tasks[0]`` (see the module doc); ``build``: also its compiled NLP
    and pipeline in this process (workers forked later inherit them). Returns the warm starts
    for the workers, {:func:`~cxopt.batch.work.starts_key`: [WarmStart]} (empty on failure)."""
    if not tasks:
        return {}
    task, helper = tasks[0], None
    key = work.starts_key(task)
    try:
        starts = work.known_starts(task)
        if starts is None and build and FORK:
            helper = Forked(work.warm_starts, task)
            pipe = work.new_pipeline(task)
            pipe.nlp                             # noqa: B018 - the compiled NLP, cached in this process
            if pipe.formulation.fallback:        # and the fallback's (not pipe.fallback: it reads the starts)
                build_nlp(pipe.instance, pipe.formulation.fallback, jit=pipe.jit)
            starts = helper.result()
        elif starts is None:
            starts = work.warm_starts(task)
        work.install_starts({key: starts})
        if build:
            work.pipeline_for(task)
    except Exception:                            # noqa: BLE001 - best effort (module doc)
        return {}
    finally:
        if helper is not None:
            helper.close()
    return {key: starts}
