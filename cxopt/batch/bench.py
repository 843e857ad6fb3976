"""Batch benchmark: throughput on 1 and 2 workers, against the serial loop; memory per worker;
per-task overhead of the process and Dask executors.

    python -m cxopt.batch.bench --instance utah_mit_sphere --starts 150 --out results/batch_bench.md

Every throughput run is a fresh Python process (no compiled NLP carried over) running the whole
batch into a new file: its wall time, from before importing cxopt, includes the preparation in
the main process (warm starts, NLP build: :mod:`cxopt.batch.prepare`), starting the workers and
any NLP build in them. "first result" is the time from that start to the first finished task.
The overhead runs send ``--echo`` no-op tasks through each executor and time them from the first
result to the last (pool start-up excluded): overhead per task = workers × time / tasks.
"""

from __future__ import annotations

import json
import os
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ..cli.parser import OneLineParser


def echo_task(task) -> dict:
    """A no-op task: returns at once (for the per-task overhead)."""
    return {"index": task}


def _child(code: str) -> dict:
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise RuntimeError(out.stderr.strip().splitlines()[-1] if out.stderr.strip() else "child failed")
    return json.loads(out.stdout.strip().splitlines()[-1])


def serial_loop(instance: str, starts: int, seed: int) -> dict:
    """``cxopt.pipeline.run`` (the plain loop over starts) in a fresh process."""
    return _child(f"""
import json, time
t = time.perf_counter()
from cxopt.pipeline import run
r = run({instance!r}, "optimal", {starts}, {seed})
print(json.dumps({{"wall_time": time.perf_counter() - t, "grasps": len(r.grasps), "tasks": len(r.attempts),
                  "verified": sum(a.passed for a in r.attempts)}}))
""")


def batch_run(instance: str, starts: int, seed: int, executor: str, workers: int, out: Path) -> dict:
    """``run_batch`` in a fresh process; its report plus the peak memory per worker [MiB]."""
    from .sink import latest, read_lines

    d = _child(f"""
import json, time
t, t_unix = time.perf_counter(), time.time()
from cxopt.batch import run_batch
r = run_batch([{instance!r}], {starts}, {str(out)!r}, seed={seed}, executor={executor!r}, workers={workers},
              progress=False)
d = r.to_dict(); d["outer_wall_time"] = time.perf_counter() - t; d["started"] = t_unix
print(json.dumps(d))
""")
    tasks = [line["task"] for line in latest(read_lines(out))]      # each task once, by its last line
    d["first_result"] = min((t["finished"] for t in tasks), default=d["started"]) - d["started"]
    rss: dict[str, float] = {}
    for t in tasks:
        if t.get("max_rss_mb") is not None:
            rss[t["worker"]] = max(rss.get(t["worker"], 0.0), t["max_rss_mb"])
    d["rss_per_worker_mb"] = rss
    d["steady_tasks_per_second"] = steady_rate(tasks)
    wall = sum(t["wall_time"] for t in tasks)
    d["cpu_share"] = sum(t.get("cpu_time") or 0.0 for t in tasks) / wall if wall > 0 else None
    d["verified"] = sum(r["verified"] for r in d["instances"])
    d["grasps"] = sum(r["distinct"] for r in d["instances"])
    return d


def steady_rate(tasks: list[dict]) -> float | None:
    """Tasks per second once every worker has finished its first task (its start-up): the tasks
    finished after that moment over the time to the last one. Only tasks a worker ran to the end
    count (``status == "done"``): the line of a failed task is written by the main process, under
    the worker name the executor reported, which need not be a worker's own."""
    tasks = [t for t in tasks if t.get("status") == "done"]
    first: dict[str, float] = {}
    for t in sorted(tasks, key=lambda t: t["finished"]):
        first.setdefault(t["worker"], t["finished"])
    t0 = max(first.values(), default=None)
    later = [t["finished"] for t in tasks if t["finished"] > t0] if t0 is not None else []
    return len(later) / (max(later) - t0) if later else None


def overhead(executor: str, workers: int, n: int) -> dict:
    """Per-task overhead [s] of ``executor`` with no-op tasks (see the module doc)."""
    from .executor import make_executor

    ex = make_executor(executor, workers, None, None, echo_task)
    t_first = None
    count = 0
    for _ in ex.run(list(range(n))):
        count += 1
        if t_first is None:
            t_first = time.perf_counter()
    elapsed = time.perf_counter() - t_first
    return {"tasks": count - 1, "time": elapsed, "per_task": workers * elapsed / max(count - 1, 1)}


def main(argv=None) -> int:
    p = OneLineParser(prog="python -m cxopt.batch.bench", description=__doc__.splitlines()[0])
    p.add_argument("--instance", default="paper_utah_mit_sphere")
    p.add_argument("--starts", type=int, default=48)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--echo", type=int, default=400, help="no-op tasks per overhead run (default 400)")
    p.add_argument("--out", default="results/batch_bench.md")
    args = p.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="cxopt-bench-"))
    load = os.getloadavg()
    say = lambda s: print(s, file=sys.stderr, flush=True)  # noqa: E731
    rows = {}
    rows["serial loop"] = serial_loop(args.instance, args.starts, args.seed)
    say(f"serial loop {rows['serial loop']}")
    for ex, w in (("serial", 1), ("process", 1), ("process", 2), ("dask", 1), ("dask", 2)):
        rows[f"{ex} × {w}"] = batch_run(args.instance, args.starts, args.seed, ex, w, tmp / f"{ex}{w}.jsonl")
        say(f"{ex} × {w}: {rows[f'{ex} × {w}']['outer_wall_time']:.1f} s")
    over = {ex: overhead(ex, 2, args.echo) for ex in ("process", "dask")}
    load = (*load, *os.getloadavg())
    say(f"overhead {over}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    command = shlex.join(["python", "-m", "cxopt.batch.bench", *(argv if argv is not None else sys.argv[1:])])
    out.write_text(_markdown(args, rows, over, load, command))
    (out.with_suffix(".json")).write_text(json.dumps({"runs": rows, "overhead": over, "load": load}, indent=1) + "\n")
    print(f"wrote {out}")
    return 0


def _markdown(args, rows: dict, over: dict, load, command: str) -> str:
    from ..compare.report import markdown_table

    def wall_of(name):
        return rows[name].get("outer_wall_time", rows[name]["wall_time"])

    base, p1 = wall_of("serial loop"), wall_of("process × 1")
    body = []
    for name, r in rows.items():
        tasks = r.get("tasks", 0)
        wall = r.get("outer_wall_time", r["wall_time"])
        rss = r.get("rss_per_worker_mb") or {}
        steady, share = r.get("steady_tasks_per_second"), r.get("cpu_share")
        first, prep = r.get("first_result"), r.get("prepare_time")
        body.append([name, str(tasks), str(r["verified"]), str(r["grasps"]), f"{wall:.1f}",
                     "-" if prep is None else f"{prep:.1f}", "-" if first is None else f"{first:.1f}",
                     f"{tasks / wall:.2f}", "-" if steady is None else f"{steady:.2f}",
                     "-" if share is None else f"{share:.2f}", f"{base / wall:.2f}",
                     f"{p1 / wall:.2f}" if name.startswith("process") else "-",
                     ", ".join(f"{v:.0f}" for v in rss.values()) or "-"])
    d2, p2 = wall_of("dask × 2"), wall_of("process × 2")
    speed = p1 / p2
    s1, s2 = rows["process × 1"]["steady_tasks_per_second"], rows["process × 2"]["steady_tasks_per_second"]
    sd2 = rows["dask × 2"]["steady_tasks_per_second"]
    table = markdown_table(["run", "tasks", "verified", "distinct grasps", "wall [s]", "prepare [s]",
                            "first result [s]", "tasks/s", "steady tasks/s",
                            "CPU share", "vs serial loop", "vs process × 1", "peak memory per worker [MiB]"], body)
    otable = markdown_table(["executor (2 workers)", "no-op tasks", "time [s]", "overhead per task [ms]"],
                            [[ex, str(o["tasks"]), f"{o['time']:.2f}", f"{o['per_task'] * 1e3:.2f}"]
                             for ex, o in over.items()])
    return f"""# Batch throughput

Regenerate: `{command}`

Instance `{args.instance}`, {args.starts} starts (seed {args.seed}), formulation `optimal`; one
fresh process per run, wall time from before importing cxopt to the end of the batch (worker start-up and
any NLP build included; the build loads the NLP's compiled C from the disk cache, which a
first-ever run fills with a one-off compile). "serial loop" is `cxopt.pipeline.run` (no batch machinery). "prepare": the
main process computing the warm starts once (and, for workers forked from it, building the NLP they
inherit) before the workers take tasks; "first result": from the start to the first finished task.
Machine: {os.cpu_count()} cores, shared with other jobs; load average (1/5/15 min) before the runs
{load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f}, after {load[3]:.2f} / {load[4]:.2f} / {load[5]:.2f}.

{table}

"steady tasks/s": once every worker has finished its first task (start-up, NLP build, warm
starts), the tasks finished after that moment over the time to the last one. "CPU share": the
workers' CPU time during their tasks over the tasks' wall time (1.00: each worker had a core to
itself; lower: other jobs on the machine took part of it).

- speed-up, process executor, 2 workers vs 1: **{speed:.2f}×** wall, **{s2 / s1:.2f}×** steady (goal ≥ 1.8×)
- Dask vs process pool, 2 workers: Dask wall time {d2 / p2 * 100 - 100:+.0f}%, steady rate
  {sd2 / s2 * 100 - 100:+.0f}% (goal: within 15%)

Per-task overhead: {args.echo} no-op tasks, timed from the first result to the last,
overhead = workers × time / tasks.

{otable}
"""


if __name__ == "__main__":
    sys.exit(main())
