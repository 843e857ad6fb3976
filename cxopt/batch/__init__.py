"""Batch solving: many (instance, start) tasks on serial, process or Dask executors, streamed
to a resumable JSON Lines file, with a per-instance summary (``cxopt batch``).

The file is append-only: a rerun skips the tasks done and runs once more those that failed
(error, timeout, crash); every reader counts a task once, by its last line
(:func:`cxopt.batch.sink.latest`). A task is known by its names and the content of its instance
and formulation (:mod:`cxopt.batch.digest`): after editing either file, its tasks run again."""

from .executor import EXECUTORS, Failure, make_executor
from .runner import BatchReport, run_batch
from .summary import summarise
from .tasks import Task, make_tasks

__all__ = ["EXECUTORS", "BatchReport", "Failure", "Task", "make_executor", "make_tasks", "run_batch", "summarise"]
