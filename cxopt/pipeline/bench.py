"""Solver benchmark: per instance, median / p90 local solve time, iterations, fraction of starts
verified, verified grasps per second of the whole pipeline, best Q.

    python -m cxopt.pipeline.bench [--starts K] [--seed S] [--formulation F ...] [--out FILE] [INSTANCE ...]

The table is printed; ``--out`` also writes it (the committed pages under ``results/`` carry notes
beside their tables, so a run never overwrites one unless asked to).
"""

from __future__ import annotations

import platform
import sys
import time
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..grasp import write_grasps
from ..instance import load_instance
from ..nlp.formulation import load_formulation
from .run import run
from ..cli.parser import OneLineParser, doc_summary

DEFAULT = ["paper_utah_mit_sphere", "utah_mit_sphere", "utah_mit_box", "allegro_sphere", "allegro_box",
           "allegro_cylinder", "allegro_mesh", "allegro_sphere_table", "allegro_two_spheres"]


def bench(names: list[str], starts: int, seed: int, grasps_dir: Path | None = None,
          formulations: tuple[str, ...] = ("optimal",)) -> list[dict]:
    """One row per instance and formulation, the formulations of an instance side by side (see
    :func:`to_markdown`); with ``grasps_dir``, each instance's verified grasps (of the first
    formulation) are also written there as ``<instance name>.jsonl`` (the grasp file format)."""
    return [_row(name, form, starts, seed, grasps_dir if k == 0 else None)
            for name in names for k, form in enumerate(formulations)]


def _row(name: str, formulation: str, starts: int, seed: int, grasps_dir: Path | None) -> dict:
    inst = load_instance(name)
    rep = run(inst, formulation, starts, seed)
    if grasps_dir is not None and rep.grasps:
        grasps_dir.mkdir(parents=True, exist_ok=True)
        write_grasps(grasps_dir / f"{inst.name}.jsonl", rep.grasps)
    t = np.array([a.time for a in rep.attempts]) if rep.attempts else np.array([np.nan])
    it = np.array([a.iterations for a in rep.attempts]) if rep.attempts else np.array([0])
    pipeline = rep.timings["total"] - rep.timings.get("build", 0.0)
    row = {"instance": name, "formulation": formulation, "cx_dim": inst.cx_dim, "starts": len(rep.attempts),
           "median_ms": 1e3 * float(np.median(t)), "p90_ms": 1e3 * float(np.percentile(t, 90)),
           "median_iter": float(np.median(it)), "verified": sum(a.verified for a in rep.attempts),
           "distinct": len(rep.grasps), "build_s": rep.timings.get("build", 0.0),
           "warm_start_s": rep.timings.get("warm_start", 0.0), "pipeline_s": pipeline,
           "grasps_per_s": len(rep.grasps) / pipeline if pipeline > 0 else 0.0,
           "best_q": max((g.quality["value"] for g in rep.grasps), default=0.0),
           "measure": inst.quality_measure,
           "statuses": sorted({a.solver_status for a in rep.attempts})}
    print(f"{name} ({formulation}): done", file=sys.stderr)
    return row


def to_markdown(rows: list[dict], command: str) -> str:
    head = ("| instance | formulation | CX dim | starts | median solve [ms] | p90 [ms] | median iter | verified | distinct "
            "| build [s] | warm start [s] | verified grasps/s | best Q | solver statuses |\n"
            "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n")
    body = "".join(
        f"| {r['instance']} | {r['formulation']} | {r['cx_dim']} | {r['starts']} | {r['median_ms']:.1f} | {r['p90_ms']:.1f} | "
        f"{r['median_iter']:.0f} | {r['verified']}/{r['starts']} | {r['distinct']} | {r['build_s']:.1f} | "
        f"{r['warm_start_s']:.2f} | {r['grasps_per_s']:.2f} | {r['best_q']:.4f} ({r['measure']}) | "
        f"{', '.join(r['statuses'])} |\n" for r in rows)
    machine = f"{platform.machine()}, {platform.processor() or 'cpu'}, Python {platform.python_version()}"
    return (f"# Solver benchmark\n\nProduced by `{command}` on {time.strftime('%Y-%m-%d')} ({machine}; one "
            "process, so one core for the solves). Solve time is the wall time of one start's local solve "
            "(`NLP.solve`: Ipopt, or the SQP and Ipopt after it when the SQP fails under `solver.method = "
            "\"sqp\"` or `\"dense_sqp\"`, with the bookkeeping around their calls, and the retry, exact-distance "
            "refinement and palm-contact re-solves when the start has them, and the whole solve of a "
            "`solver.fallback` formulation when the start fell back to it); the statuses are Ipopt's, "
            "or the SQP's where marked (SQP) or (dense SQP), with `, fallback <formulation>` where the "
            "fallback gave them; "
            "*verified grasps/s* counts distinct verified grasps over the pipeline's wall time (warm start, "
            "solves, verification, loads) without the one-off NLP build/compile, which is listed apart.\n\n"
            + head + body)


def main(argv=None) -> int:
    p = OneLineParser(prog="python -m cxopt.pipeline.bench", description=doc_summary(__doc__))
    p.add_argument("instances", nargs="*", default=DEFAULT)
    p.add_argument("--starts", type=int, default=8)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--formulation", action="append", metavar="F",
                   help="a formulation (name or .toml; repeat for several, side by side); default: optimal")
    p.add_argument("--out", help="also write the table to FILE (e.g. results/solver_bench.md)")
    a = p.parse_args(argv)
    forms = tuple(a.formulation or ("optimal",))
    try:
        for name in a.instances:           # every input checked before the first solve
            load_instance(name)
        for form in forms:
            load_formulation(form)
        rows = bench(a.instances, a.starts, a.seed, formulations=forms)
    except InputError as e:
        print(f"cxopt: {e}", file=sys.stderr)
        return 2
    cmd = "python -m cxopt.pipeline.bench --starts {} --seed {}{}{}{}".format(
        a.starts, a.seed, "".join(f" --formulation {f}" for f in a.formulation or ()),
        f" --out {a.out}" if a.out else "",
        "" if a.instances == DEFAULT else " " + " ".join(a.instances))
    text = to_markdown(rows, cmd)
    if a.out:
        Path(a.out).write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
