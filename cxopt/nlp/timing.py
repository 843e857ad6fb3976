"""Local-solve timings of the NLP (per start: Ipopt status, iterations, wall time).

    python -m cxopt.nlp.timing paper_utah_mit_sphere --starts 40
    python -m cxopt.nlp.timing allegro_sphere --starts 30 --variants exact

Starts: :func:`cxopt.nlp.surrogate_study.sample_starts` (per-finger samples within ``--band``
of contact, one contact per finger), or ``--starter pipeline``: :mod:`cxopt.pipeline`'s warm
starts. Variants: ``exact`` (Ipopt with the exact Hessian, JIT as configured),
``nojit`` (interpreted functions), ``lbfgs`` (limited-memory Hessian; under
``solver.method = "dense_sqp"``, which has none, by Ipopt alone), ``ipopt`` (the formulation
solved by Ipopt alone, when it names an SQP: ``solver.method = "sqp"`` or ``"dense_sqp"``; the
formulation's own solver is ``exact``). The first solve (the solvers' one-off set-up) is not
timed. Prints a markdown table.

    python -m cxopt.nlp.timing paper_utah_mit_sphere --formulation adequate_sqp --starter pipeline --starts 16 --variants exact ipopt
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ..instance import load_instance
from .build import build_nlp
from .formulation import load_formulation
from .surrogate_study import sample_starts
from ..cli.parser import OneLineParser


def _starts(nlp, starts: int, seed: int, starter: str, band: float):
    if starter == "pipeline":
        from ..cxspace import CXSpace
        from ..pipeline.warmstart import WarmStarter, WarmStartSettings

        space = CXSpace(nlp.instance)
        warm = WarmStarter(nlp.instance, WarmStartSettings.of(nlp.formulation))
        return [(space.point(w.x), w.contacts) for w in warm.starts(starts, seed)]
    return sample_starts(nlp, starts, seed, band=band)


def measure(instance_name: str, starts: int, variant: str, seed: int = 0, formulation: str = "optimal",
            starter: str = "sampler", band: float = 0.004) -> dict:
    inst = load_instance(instance_name)
    form = load_formulation(formulation)
    jit = None
    if variant == "nojit":
        jit = False
    elif variant == "lbfgs":
        form = dataclasses.replace(form, ipopt={**form.ipopt, "hessian_approximation": "limited-memory"},
                                   sqp={**form.sqp, "hessian_approximation": "limited-memory"} if form.solver == "sqp" else {},
                                   solver="ipopt" if form.solver == "dense_sqp" else form.solver)
    elif variant == "ipopt":
        form = dataclasses.replace(form, solver="ipopt", sqp={})
    t0 = time.perf_counter()
    nlp = build_nlp(inst, form, jit=jit)
    build = time.perf_counter() - t0
    todo = _starts(nlp, starts, seed, starter, band)
    nlp.solve(todo[0][0], contacts=todo[0][1])          # first call: the solvers' one-off set-up
    times, cpu, iters, ok = [], [], [], 0
    for x, con in todo:
        c0 = time.process_time()
        r = nlp.solve(x, contacts=con)
        cpu.append(time.process_time() - c0)
        times.append(r.wall_time)
        iters.append(r.iterations)
        ok += r.success
    return {"instance": instance_name, "variant": variant, "jit": nlp.compiled.jit, "build": build,
            "n": len(todo), "ok": ok, "median_ms": 1e3 * float(np.median(times)),
            "p90_ms": 1e3 * float(np.percentile(times, 90)), "cpu_ms": 1e3 * float(np.median(cpu)),
            "iters": float(np.median(iters))}


def main(argv=None) -> int:
    ap = OneLineParser(prog="python -m cxopt.nlp.timing", description=__doc__.split("\n")[0])
    ap.add_argument("instances", nargs="+")
    ap.add_argument("--starts", type=int, default=40)
    ap.add_argument("--variants", nargs="*", default=["exact", "nojit", "lbfgs"],
                    choices=("exact", "nojit", "lbfgs", "ipopt"))
    ap.add_argument("--formulation", default="optimal")
    ap.add_argument("--starter", choices=("sampler", "pipeline"), default="sampler",
                    help="per-finger samples within --band of contact, or cxopt.pipeline's warm starts")
    ap.add_argument("--band", type=float, default=0.004, help="[m] contact band of the sampler")
    args = ap.parse_args(argv)
    print("| instance | variant | JIT in use | build [s] | starts | success | median [ms] | p90 [ms] | "
          "median CPU [ms] | median iterations |")
    print("|---|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for name in args.instances:
        for v in args.variants:
            m = measure(name, args.starts, v, formulation=args.formulation, starter=args.starter, band=args.band)
            print(f"| {m['instance']} | {m['variant']} ({args.starter}) | {m['jit']} | {m['build']:.1f} | {m['n']} | {m['ok']} | "
                  f"{m['median_ms']:.1f} | {m['p90_ms']:.1f} | {m['cpu_ms']:.1f} | {m['iters']:.0f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
