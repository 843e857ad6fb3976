"""``cxopt batch INSTANCE... --starts K --out FILE.jsonl``: many grasps, resumable, in parallel."""

from __future__ import annotations

import json
import math
import os
import sys

from ..errors import InputError
from .outputs import check_file, write_text

EXECUTOR_NAMES = ("serial", "process", "dask")


def register(sub):
    p = sub.add_parser(
        "batch", help="solve many starts of many instances in parallel, resumable, to JSON Lines",
        description="Split the work into (instance, start) tasks, run them on an executor and append "
                    "each finished attempt (verified or failed, with its reasons) as one line of FILE. "
                    "Run again with the same arguments to finish a stopped batch: done tasks are skipped, "
                    "tasks that failed (error, timeout, crash) are run once more. Tasks are keyed by the "
                    "instance and formulation content too: after editing either file, its tasks run again. "
                    "Lines of other tasks (another --starts, --seed, formulation or instance) are kept and not "
                    "reused; the run says how many and why.")
    p.add_argument("instances", nargs="+", metavar="INSTANCE", help="shipped instance names or .toml paths")
    p.add_argument("--starts", "-k", required=True, metavar="K", help="warm starts per instance")
    p.add_argument("--formulation", "-f", default="optimal", help="NLP formulation (default: optimal)")
    p.add_argument("--seed", default="0", metavar="S", help="random seed of the warm starts (default: 0)")
    p.add_argument("--executor", default="process", metavar="E",
                   help="serial | process | dask (default: process)")
    p.add_argument("--workers", default=None, metavar="N",
                   help=f"worker processes (default: the number of CPUs, {os.cpu_count()})")
    p.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler, e.g. tcp://host:8786 (dask executor; "
                                                          "default: a local cluster)")
    p.add_argument("--time-limit", default="600", metavar="SECONDS",
                   help="per-task limit [s], including a worker's one-off NLP build (default: 600; 0: none)")
    p.add_argument("--out", "-o", required=True, metavar="FILE.jsonl", help="JSON Lines file, appended to")
    p.add_argument("--no-retry-failed", action="store_true",
                   help="skip tasks whose last line in FILE is an error, timeout or crash (default: run them again)")
    p.add_argument("--summary", metavar="FILE.json", help="also write the summary here")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    return p


def _number(text, key: str, lo: float, kind=int):
    try:
        v = kind(text)
    except (TypeError, ValueError):
        raise InputError(f"--{key}", "", f"not a {'whole ' if kind is int else ''}number: {text!r}") from None
    if not v >= lo:
        raise InputError(f"--{key}", "", f"must be >= {lo}, got {text}")
    return v


def parse(args) -> dict:
    """The checked keyword arguments of :func:`cxopt.batch.run_batch` (InputError on bad input)."""
    from ..pipeline.run import check_starts_seed

    if args.executor not in EXECUTOR_NAMES:
        raise InputError("--executor", "", f"must be one of {', '.join(EXECUTOR_NAMES)}, got {args.executor!r}")
    workers = _number(args.workers, "workers", 1) if args.workers is not None else (os.cpu_count() or 1)
    if args.executor == "serial" and workers != 1 and args.workers is not None:
        raise InputError("--workers", "", "the serial executor has one worker")
    if args.scheduler and args.executor != "dask":
        raise InputError("--scheduler", "", "only with --executor dask")
    out = check_file(args.out, "--out", (".jsonl",))
    if args.summary is not None:
        check_file(args.summary, "--summary", (".json",))
    limit = _number(args.time_limit, "time-limit", 0, float)
    starts, seed = check_starts_seed(_number(args.starts, "starts", 1), _number(args.seed, "seed", 0),
                                     ("--starts", "--seed"))       # solve's bounds
    return dict(sources=args.instances, starts=starts, out=out,
                formulation=args.formulation, seed=seed, executor=args.executor,
                workers=1 if args.executor == "serial" else workers, scheduler=args.scheduler,
                time_limit=limit if 0 < limit < math.inf else None, progress=not args.no_progress,
                retry_failed=not args.no_retry_failed)


def format_report(r) -> str:
    from ..batch.summary import format_summary

    rss = f", worker peak memory {r.worker_max_rss_mb:.0f} MiB" if r.worker_max_rss_mb is not None else ""
    again = f"{r.retried} retried, " if r.retried else ""
    return (f"{r.tasks} tasks: {r.skipped} already in {r.out}, {r.ran} run now ({again}{r.failed} failed) on "
            f"{r.executor} × {r.workers} in {r.wall_time:.1f} s ({r.tasks_per_second:.2f} tasks/s{rss})\n"
            + format_summary(r.instances))


def stale_note(r) -> str:
    """One line: how many earlier task lines of this batch's tasks were of other content."""
    return (f"cxopt batch: {r.stale} earlier task line{'s' * (r.stale != 1)} in {r.out} not reused: "
            "other instance/formulation content, or written before content digests")


FLAGS = {"formulation": "--formulation", "starts": "--starts", "seed": "--seed"}


def unmatched_note(r, run: dict) -> str:
    """One line: how many earlier tasks in the file no task of this run has, and which key
    fields differ from ``run``'s (the keyword arguments of :func:`cxopt.batch.run_batch`)."""
    n = sum(g["tasks"] for g in r.unmatched)

    def why(differ: dict) -> str:
        parts = []
        for f, values in differ.items():
            shown = ", ".join(map(str, values))
            if f == "instance":
                parts.append(f"other instance{'s' * (len(values) != 1)} ({shown})")
            else:
                parts.append(f"other {FLAGS[f]} ({shown}) than this run's ({run[f]})")
        return " and ".join(parts)

    reasons = [(g["tasks"], why(g["differ"])) for g in r.unmatched if g["differ"]]
    if len(reasons) == 1 and reasons[0][0] == n:
        said = f": {reasons[0][1]}"
    else:
        said = "".join(f"{'; ' if k else ': '}{m} of {text}" for k, (m, text) in enumerate(reasons))
    return (f"cxopt batch: {n} earlier task{'s' * (n != 1)} in {r.out} match{'es' * (n == 1)} no task of this run "
            f"(kept in the file, not reused){said}")


def run(args) -> int:
    from ..batch import run_batch

    kwargs = parse(args)
    report = run_batch(**kwargs)
    if report.stale:
        print(stale_note(report), file=sys.stderr)
    if report.unmatched:
        print(unmatched_note(report, kwargs), file=sys.stderr)
    d = report.to_dict()
    if args.summary:
        write_text(args.summary, json.dumps(d, indent=1) + "\n", "--summary")
    print(json.dumps(d, indent=1) if args.json else format_report(report))
    if report.ran and report.failed == report.ran and not report.skipped:   # as cxopt solve without a grasp
        print(f"cxopt batch: no task of the batch finished: all {report.ran} failed (error, timeout or crash; "
              f"their reasons are in {report.out})", file=sys.stderr)
        return 1
    return 0
