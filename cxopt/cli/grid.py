"""``cxopt grid INSTANCE``: the paper's grid baseline with the dimensional decomposition."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from ..errors import InputError
from .outputs import check_file, check_folder, writing
from .solve import GRASP_SUFFIXES

MODES = ("all", "paper")


def register(sub):
    p = sub.add_parser(
        "grid", help="grid search over the free CX coordinates (the paper's set method)",
        description="Evaluate the CX-space sets on a grid (decomposed per finger and finger pair, "
                    "paper sec. IV), keep the boundary cells of the payload-collision set, remove "
                    "self-collisions, sort by grasp quality; write the best grasps and the figures.")
    p.add_argument("instance", help="shipped instance name or path to a .toml file")
    p.add_argument("--resolution", default="10", metavar="N",
                   help="values per CX coordinate: N, or N1,N2,... (one per coordinate), or name=N,... "
                        "(default 10)")
    p.add_argument("--out", metavar="FILE", help="grasp file to write (.json or .jsonl; default "
                                                 "grid_<instance>.json)")
    p.add_argument("--top", default="10", metavar="K", help="grasps to write, best first (default 10; 0: all)")
    p.add_argument("--sets", default="all", metavar="MODE",
                   help="all: every set of eq. (2); paper: only Ψ_pyld, Ψ_self and Q as in sec. V")
    p.add_argument("--figures", metavar="DIR", help="figure folder (default <out stem>_figures)")
    p.add_argument("--no-figures", action="store_true", help="write no figures")
    p.add_argument("--max-cells", default="20000000", metavar="N", help="cell budget per decomposed subgrid")
    p.add_argument("--max-combos", default="5000000", metavar="N", help="budget of candidate combinations")
    p.add_argument("--json", action="store_true", help="print the counts as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    return p


def _int(text: str, key: str, lo: int) -> int:
    try:
        v = int(text)
    except ValueError:
        raise InputError(f"--{key}", "", f"not a whole number: {text!r}") from None
    if v < lo:
        raise InputError(f"--{key}", "", f"must be >= {lo}, got {v}")
    return v


def verified_summary(grasps) -> dict:
    """How the written grasps fare on exact geometry: ``written``, ``verified`` (passing),
    ``best_verified_q`` (the grid's own Q, at its contacts, of the best grasp that passes; None
    if none passes), the ``penetration_mm`` range [min, max] of the
    written grasps (None if none is written) and ``best_fails``, the first reason the best
    one fails verification (None if it passes)."""
    passed = [g for g in grasps if g.verification.get("passed")]
    pens = [1e3 * float(g.verification.get("max_penetration", 0.0)) for g in grasps]
    return {"written": len(grasps), "verified": len(passed),
            "best_verified_q": max((float(g.quality["value"]) for g in passed), default=None),
            "penetration_mm": [min(pens), max(pens)] if pens else None,
            "best_fails": (grasps[0].verification.get("reasons") or ["?"])[0]
            if grasps and not grasps[0].verification.get("passed") else None}


def summary(run, out: Path | None, figures: list[Path], total: float, grasps=()) -> dict:
    """The run's counts and times, and (``grasps``: the written ones) how many pass verification."""
    inst = run.instance
    best = int(run.order[0]) if len(run.survivors) else None
    return {
        "instance": inst.name, "cx_dim": run.axes.space.dim, "coordinates": run.axes.space.names,
        "resolution": run.axes.counts, "sets": run.sets_mode, "measure": inst.quality_measure,
        "stages": dict(run.stages),
        "subspaces": [{"set": s.set, "dim": s.dim, "coordinates": s.coords, "full_cells": s.full_cells,
                       "evaluated": s.evaluated, "time": s.time} for s in run.subspaces],
        "largest_subspace": max((s.dim for s in run.subspaces), default=0),
        "best_q": float(run.quality[best]) if best is not None else None,
        **verified_summary(grasps),
        "times": run.times, "total_time": total,
        "out": str(out) if out else None, "figures": [str(f) for f in figures],
    }


def format_summary(d: dict) -> str:
    res = d["resolution"]
    lines = [f"grid {d['instance']}: {d['cx_dim']}-D CX-space ({', '.join(d['coordinates']) or '-'}), "
             f"resolution {res[0] if len(set(res)) == 1 else res}, sets: {d['sets']}",
             f"decomposed searches (eqs. 7-11), largest {d['largest_subspace']}-D:"]
    for s in d["subspaces"]:
        lines.append(f"  {s['set']:<28} {s['dim']}-D  {s['full_cells']:>10} cells  "
                     f"{s['evaluated']:>10} evaluated  {s['time']:8.3f} s")
    lines.append("pipeline:")
    for name, n in d["stages"].items():
        lines.append(f"  {name:<40} {n:>10}")
    bq = d["best_q"]
    lines.append(f"best {d['measure']}: {bq:.4f} (grid node)" if bq is not None else "no candidate survived")
    if d.get("written"):
        lo, hi = d["penetration_mm"]
        bv = d["best_verified_q"]
        lines.append(f"written grasps verified on exact geometry: {d['verified']} of {d['written']} "
                     f"(max penetration {lo:.2f}-{hi:.2f} mm); " +
                     (f"best verified {d['measure']}: {bv:.4f} (the grid's value)" if bv is not None else "none passes"))
        if d["best_fails"]:
            lines.append(f"the best grid grasp is not verified: {d['best_fails']}")
    lines.append(f"time {d['total_time']:.2f} s")
    if d["out"]:
        lines.append(f"wrote {d['out']}")
    if d["figures"]:
        lines.append(f"figures in {Path(d['figures'][0]).parent}")
    return "\n".join(lines)


def run(args) -> int:
    from ..cxspace import CXSpace
    from ..grasp import write_grasps
    from ..grid.axes import parse_resolution
    from ..grid.figures import write_figures
    from ..grid.result import grid_grasps
    from ..grid.search import run_grid
    from ..instance import load_instance

    if args.sets not in MODES:
        raise InputError("--sets", "", f"must be one of {', '.join(MODES)}, got {args.sets!r}")
    top = _int(args.top, "top", 0)
    max_cells = _int(args.max_cells, "max-cells", 1)
    max_combos = _int(args.max_combos, "max-combos", 1)
    out = check_file(args.out, "--out", GRASP_SUFFIXES, replaced=True) if args.out is not None else None  # before any work
    figure_dir = check_folder(args.figures, "--figures") if args.figures is not None and not args.no_figures else None
    inst = load_instance(args.instance)
    space = CXSpace(inst)
    counts = parse_resolution(args.resolution, space.dim, space.names)
    out = out or check_file(f"grid_{inst.name}.json", "--out", GRASP_SUFFIXES, replaced=True)
    if not args.no_figures and figure_dir is None:
        figure_dir = check_folder(out.with_name(out.stem + "_figures"), "--figures")
    t0 = time.perf_counter()

    def progress(msg: str) -> None:
        if not args.quiet:
            print(f"cxopt grid: {msg} ({time.perf_counter() - t0:.1f} s)", file=sys.stderr, flush=True)

    def notice(line: str) -> None:          # a warning: said with --quiet too
        print(f"cxopt grid: warning: {line}", file=sys.stderr, flush=True)

    result = run_grid(inst, counts, sets=args.sets, max_cells=max_cells, max_combos=max_combos, progress=progress,
                      notice=notice)
    search_time = time.perf_counter() - t0
    grasps = grid_grasps(result, top or None, total_time=search_time)
    with writing(out, "--out"):
        write_grasps(out, grasps)
    figures = []
    if figure_dir is not None:
        with writing(figure_dir, "--figures"):
            figures = write_figures(result, figure_dir, verifications=[g.verification for g in grasps])
    d = summary(result, out, figures, time.perf_counter() - t0, grasps)
    print(json.dumps(d, indent=1) if args.json else format_summary(d))
    return 0
