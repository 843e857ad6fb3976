"""Grid resolution vs grasp quality on one instance, with the solver for reference.

    python -m cxopt.compare.resolution --out results/grid_resolution.md [--resolutions 10,15,20,30,45,60,90]
                                       [--starts 16] [--instance paper_utah_mit_sphere]

For each resolution N (values per CX coordinate) the grid baseline (:func:`cxopt.grid.run_grid`,
every set of eq. 2) runs and *every* survivor is verified on exact geometry
(:func:`cxopt.grid.grid_grasps`); the solver (:func:`cxopt.pipeline.run.run`, formulation
``optimal``, seed 0) runs once. Q is the method's own quality value (grid: Q1 of the grid
node's contacts; solver: of its verified grasp). Penetrations are the verifier's largest depth.
Writes the Markdown table and a log-x plot (``<out>.png``) beside it.
"""

from __future__ import annotations

import shlex
import sys
import time
from pathlib import Path

from .report import machine_note
from ..cli.parser import OneLineParser, doc_summary

DEFAULT_RESOLUTIONS = (10, 15, 20, 30, 45, 60, 90)   # N = 90: ~12 s on 2 shared cores


def grid_row(instance, resolution: int) -> dict:
    """Grid at ``resolution`` values per coordinate, every survivor verified.

    Returns ``resolution``; ``grasps`` (survivors); ``best_q`` (best grid Q, None if no survivor)
    and ``best_pen`` [m] (its penetration); ``best_verified_q`` and ``best_verified_pen`` [m]
    (best among grasps passing verification, None if none); ``verified`` (count); ``time`` [s]
    (search plus verification).
    """
    from ..cxspace import CXSpace
    from ..grid import grid_grasps, parse_resolution, run_grid

    space = CXSpace(instance)
    t0 = time.perf_counter()
    run = run_grid(instance, parse_resolution(str(resolution), space.dim, space.names), sets="all")
    # best grid Q first; no pregrasp poses (the study reads Q and the verification only)
    grasps = grid_grasps(run, None, total_time=time.perf_counter() - t0, pregrasps=False)
    wall = time.perf_counter() - t0
    ok = [g for g in grasps if g.verification.get("passed")]
    best, best_ok = (grasps[0] if grasps else None), (ok[0] if ok else None)
    return {"method": "grid", "resolution": int(resolution), "grasps": len(grasps),
            "best_q": _q(best), "best_pen": _pen(best), "best_verified_q": _q(best_ok),
            "best_verified_pen": _pen(best_ok), "verified": len(ok), "time": wall}


def solver_row(instance, starts: int, seed: int = 0) -> dict:
    """The solver from ``starts`` warm starts: its verified distinct grasps (all pass), best Q
    and that grasp's penetration [m], the largest penetration of any of them (``max_pen`` [m]),
    the attempts that passed verification (duplicates included, ``verified``), wall time [s]
    (warm starts, NLP build, solves, verification)."""
    from ..pipeline.run import run

    t0 = time.perf_counter()
    report = run(instance, "optimal", starts=starts, seed=seed)
    wall = time.perf_counter() - t0
    best = report.grasps[0] if report.grasps else None
    verified = sum(a.passed for a in report.attempts)
    return {"method": "solver", "starts": int(starts), "grasps": len(report.grasps),
            "best_q": _q(best), "best_pen": _pen(best), "best_verified_q": _q(best), "best_verified_pen": _pen(best),
            "max_pen": max((_pen(g) for g in report.grasps), default=None), "verified": int(verified), "time": wall}


def _q(g) -> float | None:
    return None if g is None else float(g.quality["value"])


def _pen(g) -> float | None:   # [m]
    return None if g is None else float(g.verification.get("max_penetration") or 0.0)


def study(instance, resolutions, starts: int = 16, seed: int = 0, say=None) -> list[dict]:
    """Core of the study: one :func:`grid_row` per resolution, then one :func:`solver_row`
    (left out when ``starts`` is 0). ``instance``: an Instance or a shipped name."""
    from ..instance import as_instance

    inst = as_instance(instance)
    say = say or (lambda _: None)
    rows = []
    for n in resolutions:
        rows.append(grid_row(inst, int(n)))
        say(f"grid N={n}: {rows[-1]}")
    if starts > 0:
        rows.append(solver_row(inst, starts, seed))
        say(f"solver K={starts}: {rows[-1]}")
    return rows


def _f(v, fmt: str = ".4f", scale: float = 1.0) -> str:
    return "-" if v is None else format(v * scale, fmt)


def table(rows: list[dict]) -> str:
    """Markdown table of :func:`study` rows (penetrations in mm)."""
    out = ["| method | grasps | best Q1 (any) | its penetration [mm] | best verified Q1 | its penetration [mm] "
           "| verified | wall time [s] |", "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for r in rows:
        name = f"grid N={r['resolution']}" if r["method"] == "grid" else f"solver, {r['starts']} starts"
        out.append(f"| {name} | {r['grasps']} | {_f(r['best_q'])} | {_f(r['best_pen'], '.2f', 1e3)} | "
                   f"{_f(r['best_verified_q'])} | {_f(r['best_verified_pen'], '.2f', 1e3)} | {r['verified']} | "
                   f"{r['time']:.2f} |")
    return "\n".join(out)


def plot(rows: list[dict], path: Path) -> Path:
    """Best Q (any, verified) of the grid against N on a log x axis; the solver as a line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid = [r for r in rows if r["method"] == "grid"]
    n = [r["resolution"] for r in grid]
    fig, ax = plt.subplots(figsize=(6, 3.6))
    for key, mark, label in (("best_q", "o-", "grid: best Q1 (any)"), ("best_verified_q", "s-", "grid: best verified Q1")):
        ax.plot(n, [float("nan") if r[key] is None else r[key] for r in grid], mark, label=label)
    for r in rows:
        if r["method"] == "solver" and r["best_verified_q"] is not None:
            ax.axhline(r["best_verified_q"], color="k", ls="--", label=f"solver ({r['starts']} starts): best verified Q1")
    ax.set_xscale("log")
    ax.set_xticks(n, [str(v) for v in n])
    ax.minorticks_off()
    ax.set_xlabel("grid resolution N (values per CX coordinate)")
    ax.set_ylabel("Q1")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def summary(rows: list[dict]) -> str:
    """A short factual paragraph from the rows' numbers."""
    grid = [r for r in rows if r["method"] == "grid" and r["best_q"] is not None]
    sol = next((r for r in rows if r["method"] == "solver"), None)
    if not grid:
        return "No grid candidate survived."
    lo, hi, top = grid[0], grid[-1], max(grid, key=lambda r: r["best_q"])
    text = (f"The grid's top-ranked candidate penetrates by {_f(lo['best_pen'], '.2f', 1e3)} mm at N={lo['resolution']} "
            f"and {_f(hi['best_pen'], '.2f', 1e3)} mm at N={hi['resolution']}; its highest Q1 (any) is "
            f"{_f(top['best_q'])} at N={top['resolution']} ({_f(top['best_pen'], '.2f', 1e3)} mm penetration).")
    ok = [r for r in grid if r["best_verified_q"] is not None]
    if ok:
        text += (f" Verified grid grasps first appear at N={ok[0]['resolution']} (best {_f(ok[0]['best_verified_q'])}); "
                 f"at N={ok[-1]['resolution']} the best verified is {_f(ok[-1]['best_verified_q'])} "
                 f"({ok[-1]['verified']} of {ok[-1]['grasps']} verified, {ok[-1]['time']:.2f} s).")
    if sol and sol["best_verified_q"] is not None:
        text += (f" Solver ({sol['starts']} starts, {sol['time']:.2f} s): best verified Q1 {_f(sol['best_verified_q'])}, "
                 f"{sol['grasps']} distinct verified grasps, largest penetration {_f(sol['max_pen'], '.2f', 1e3)} mm.")
        ahead = [r["resolution"] for r in ok if r["best_verified_q"] > sol["best_verified_q"]]
        text += (f" The grid's best verified Q1 exceeds the solver's at N = {ahead}." if ahead else
                 " At every resolution with a verified grid grasp the solver's best verified Q1 is ≥ the grid's." if ok else "")
    return text


def main(argv=None) -> int:
    p = OneLineParser(prog="python -m cxopt.compare.resolution", description=doc_summary(__doc__))
    p.add_argument("--instance", default="paper_utah_mit_sphere")
    p.add_argument("--resolutions", default=",".join(map(str, DEFAULT_RESOLUTIONS)))
    p.add_argument("--starts", type=int, default=16)
    p.add_argument("--out", default="results/grid_resolution.md")
    args = p.parse_args(argv)
    out = Path(args.out)
    t0 = time.perf_counter()
    rows = study(args.instance, [int(v) for v in args.resolutions.split(",") if v], args.starts,
                 say=lambda s: print(s, file=sys.stderr, flush=True))
    png = plot(rows, out.with_suffix(".png"))
    command = shlex.join(["python", "-m", "cxopt.compare.resolution", *(argv if argv is not None else sys.argv[1:])])
    out.write_text(f"""# Grid resolution vs grasp quality: {args.instance}

Regenerate: `{command}`

{machine_note(time.perf_counter() - t0)}

Grid: `cxopt grid {args.instance} --resolution N` (every set of eq. 2); all its surviving
candidates are verified on exact geometry (penetration ≤ tolerance, self-collision, joint limits,
singularity, Q > 0). "best Q1 (any)" is the grid's top-ranked candidate, verified or not; Q is
the grid's own value. Solver: `cxopt solve {args.instance} --starts {args.starts}` (formulation
`optimal`, seed 0); "grasps" are its distinct verified grasps, "verified" the attempts that passed
(duplicates included). Wall times include verification (grid: not the pregrasp poses that
`cxopt grid` writes with each verified grasp; solver: warm starts, NLP build and its grasps'
pregrasps too).

{table(rows)}

{summary(rows)}

![best Q1 against the grid resolution]({png.name})
""")
    print(f"wrote {out}, {png}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
