"""``run_batch``: every (instance, start) task once, streamed to a resumable JSON Lines file.

    report = run_batch(["paper_utah_mit_sphere"], starts=32, out="grasps.jsonl", executor="process")
    report.instances      # per-instance summaries (cxopt.batch.summary)

Tasks already done in ``out`` (same key: the same names and content digest,
:mod:`cxopt.batch.tasks`) are skipped. Lines of the same tasks by name but of another digest (an
instance or formulation file edited since, or lines of an older cxopt, without a digest) are not
reused: those tasks run again, and :attr:`BatchReport.stale` counts them. Lines of tasks this run
does not have by name (another ``--starts``, ``--seed``, formulation or instance) stay as they
are; :attr:`BatchReport.unmatched` counts them by the key fields that differ
(:mod:`cxopt.batch.unmatched`). Each finished task is
appended as one whole line, failures included, so a batch stopped at any moment finishes when
run again. A task whose last line is a failure (error, timeout, crash: its cause may have been
fixed since) is run again, once per run (``retry_failed=False``: skipped too); its new line
follows the old one, and every reader takes a task's last line
(:func:`cxopt.batch.sink.latest`), so each task counts once. A solved attempt that fails
verification is done, never run again. Before the workers take tasks, this process prepares the
first instance's warm starts (and, for workers forked from it, its compiled NLP):
:mod:`cxopt.batch.prepare`.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path

from ..errors import InputError
from .digest import content_digest
from .executor import Failure, make_executor
from .prepare import prepare
from .progress import Progress
from .sink import Sink, latest, line_key
from .summary import is_verified, summarise
from .tasks import make_tasks, without_digest
from .unmatched import unmatched
from .work import failure_line, install_starts, run_task


@dataclass
class BatchReport:
    """One run of a batch: task counts (``skipped``: in ``out`` already and not run now;
    ``retried``: those of ``ran`` that had failed before), this run's ``wall_time`` [s] and rate,
    the largest worker memory seen [MiB] (None when no task ran), one summary per instance (the
    last line of each task of the batch in ``out``, earlier runs included), and ``prepare_time``
    [s], the part of ``wall_time`` this process spent preparing the workers' warm starts and NLP;
    ``stale``: tasks this run solves again because their record in ``out`` is of another content
    digest (not reused, not in the summaries; 0 on a later run with nothing to do); ``unmatched``:
    the earlier tasks in ``out`` that no task of this run has by name, grouped by the key fields
    that differ (:func:`cxopt.batch.unmatched.unmatched`; not in the summaries either, on every
    run while they are in the file)."""

    out: str
    executor: str
    workers: int
    tasks: int
    skipped: int
    ran: int
    failed: int
    wall_time: float
    tasks_per_second: float
    worker_max_rss_mb: float | None
    instances: list[dict] = field(default_factory=list)
    prepare_time: float = 0.0
    retried: int = 0
    stale: int = 0
    unmatched: list[dict] = field(default_factory=list)

    def to_dict(self) -> dict:
        """Every field by name (times [s], memory [MiB]), JSON-ready."""
        return asdict(self)


def load_sources(sources: list[str]) -> dict[str, object]:
    """{source: Instance} for every instance argument; two sources of one name are an error."""
    from ..instance import load_instance

    loaded, names = {}, {}
    for src in sources:
        inst = load_instance(src)
        if inst.name in names and names[inst.name] != src:
            raise InputError(src, "", f"instance name {inst.name!r} is also the name of {names[inst.name]}")
        names[inst.name] = src
        loaded[src] = inst
    return loaded


def stale_records(lines: list[dict], keys: set[tuple]) -> int:
    """How many task records (last lines) in ``lines`` have the key of one of ``keys`` but for
    the digest: another one, or none (written before digests)."""
    names = {without_digest(k) for k in keys}
    return sum(1 for k in map(line_key, latest(lines)) if k not in keys and without_digest(k) in names)


def run_batch(sources: list[str], starts: int, out: str | Path, *, formulation: str = "optimal", seed: int = 0,
              executor: str = "process", workers: int = 2, scheduler: str | None = None,
              time_limit: float | None = 600.0, progress: bool = True, retry_failed: bool = True,
              fn=run_task) -> BatchReport:
    """Run the batch; see the module doc. ``fn`` is the task function (tests swap it)."""
    from ..nlp.formulation import load_formulation

    instances = load_sources(list(dict.fromkeys(sources)))
    form = load_formulation(formulation)               # a bad formulation fails here, not per task
    digests = {inst.name: content_digest(inst, form) for inst in instances.values()}
    tasks = make_tasks({inst.name: src for src, inst in instances.items()}, formulation, starts, seed, digests)
    keys = {t.key for t in tasks}
    t0 = time.perf_counter()
    ran = failed = 0
    rss: list[float] = []
    with Sink(out) as sink:
        todo = [t for t in tasks if t.key not in sink.done and (retry_failed or t.key not in sink.failed)]
        retried = sum(t.key in sink.failed for t in todo)
        stale = stale_records(sink.lines, {t.key for t in todo})
        others = unmatched(sink.lines, tasks)
        bar = Progress(len(tasks), len(tasks) - len(todo), enabled=progress)
        ex = make_executor(executor, workers, time_limit, scheduler, fn)
        t_prep = time.perf_counter()
        starts = prepare(todo, build=ex.inherits) if fn is run_task else {}
        t_prep = time.perf_counter() - t_prep
        ok = False
        try:
            for task, outcome in ex.run(todo, init=partial(install_starts, starts) if starts else None):
                if isinstance(outcome, Failure):
                    outcome = failure_line(instances[task.source], task, outcome.status, outcome.message,
                                           outcome.wall_time, outcome.worker)
                    failed += 1
                sink.write(outcome)
                ran += 1
                if outcome["task"].get("max_rss_mb") is not None:
                    rss.append(outcome["task"]["max_rss_mb"])
                bar.update(is_verified(outcome), outcome["task"]["status"] != "done")
            ok = True
        finally:
            bar.close(ok)
        mine = [ln for ln in latest(sink.lines) if line_key(ln) in keys]
    wall = time.perf_counter() - t0
    return BatchReport(str(out), ex.name, getattr(ex, "workers", workers), len(tasks), len(tasks) - len(todo), ran,
                       failed, wall, ran / wall if wall > 0 else 0.0, max(rss) if rss else None, summarise(mine),
                       prepare_time=t_prep, retried=retried, stale=stale,
                       unmatched=others)
