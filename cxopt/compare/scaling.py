"""The scaling study: grid vs solver as the CX-space grows from 2 to 22 dimensions.

    python -m cxopt.compare.scaling --budget 60 --out results/scaling.md

For every variant of :mod:`cxopt.compare.variants` and every method (the grid at each
``--resolution``, the solver), one budgeted trial (:mod:`cxopt.compare.trials`) in a fresh
process, one after another: the time to the first verified grasp and the best verified Q within
the budget. Writes the Markdown table and a log-scale plot beside it.
"""

from __future__ import annotations

import json
import shlex
import sys
import tempfile
from pathlib import Path

from .report import markdown_table
from .trials import GRACE, grid_trial, prepare_trial, run_trial, solver_trial
from .variants import all_variants
from ..cli.parser import OneLineParser, doc_summary

PREPARE_BUDGET = 900.0   # [s] for the one-off NLP compile of a variant


def run_study(variants, budget: float, resolutions: list[int], starts: int, formulation: str = "optimal",
              seed: int = 0, workdir: Path | None = None, say=print) -> list[dict]:
    """One row per (variant, method): the variant's fields and the trial's outcome."""
    workdir = Path(workdir or tempfile.mkdtemp(prefix="cxopt-scaling-"))
    cache = str(workdir / "nlp-cache")
    rows = []
    for v in variants:
        path = str(v.write(workdir))
        solver = {"starts": starts, "formulation": formulation, "seed": seed, "cache_dir": cache}
        prep = run_trial(prepare_trial, {"path": path, "budget": PREPARE_BUDGET, **solver})
        methods = [(f"grid R={r}", grid_trial, {"resolution": r}) for r in resolutions]
        methods.append(("solver", solver_trial, solver))
        for name, fn, extra in methods:
            out = run_trial(fn, {"path": path, "budget": budget, **extra})
            if name == "solver":
                out["compile_time"], out["jit"] = prep.get("compile_time"), prep.get("jit")
            row = {"hand": v.hand, "dim": v.dim, "label": v.label, "method": name, **out}
            say(json.dumps(row))
            rows.append(row)
    return rows


def _s(v) -> str:
    return "-" if v is None else f"{v:.3g}"


def _q(v) -> str:
    return "-" if v is None else f"{v:.4f}"


def table(rows: list[dict]) -> str:
    body = [[r["hand"], str(r["dim"]), r["label"], r["method"],
             (_s(r.get("search_time")) if r["status"] == "ok" else "-") if r["method"].startswith("grid") else
             f"{_s(r.get('setup_time'))} ({_s(r.get('compile_time')) if r.get('jit') else 'interpreted'})",
             _s(r.get("first_verified")), _q(r.get("best_q")), _q(r.get("best_reported_q")),
             (f"{r.get('verified', 0)}/{r.get('attempts', 0)}" if r["method"] == "solver"
              else f"{r.get('checked', '-')}/{r.get('candidates', '-')}"),
             r["status"]] for r in rows]
    return markdown_table(["hand", "CX dim", "free", "method", "grid search / solver setup (C compile) [s]",
                           "first verified [s]", "best verified Q", "best grid Q (unverified)",
                           "verified/attempts (solver), checked/candidates (grid)", "status"], body)


def plot(rows: list[dict], budget: float, path: Path) -> Path:
    """Time to the first verified grasp (log) and best verified Q, against the CX dimension."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.8))
    styles = {"utah_mit": ("-", "o"), "parametric": ("--", "s")}
    methods = sorted({r["method"] for r in rows}, key=lambda m: (m == "solver", m))
    palette = ["tab:orange", "tab:green", "tab:red", "tab:purple"]
    colors = {m: "tab:blue" if m == "solver" else palette[i % len(palette)] for i, m in enumerate(methods)}
    for (hand, method) in sorted({(r["hand"], r["method"]) for r in rows}):
        rs = sorted((r for r in rows if r["hand"] == hand and r["method"] == method), key=lambda r: r["dim"])
        ls, mk = styles.get(hand, ("-", "o"))
        c = colors[method]
        dims = [r["dim"] for r in rs]
        t = [r.get("first_verified") for r in rs]
        a.plot([d for d, x in zip(dims, t) if x is not None], [x for x in t if x is not None], ls, marker=mk,
               color=c, label=f"{method}, {hand}: first verified")
        miss = [d for d, x in zip(dims, t) if x is None]
        a.plot(miss, [budget] * len(miss), "x", color=c, ms=9)
        if method.startswith("grid"):
            st = [(r["dim"], r["search_time"]) for r in rs if r["status"] == "ok"]
            a.plot([d for d, _ in st], [x for _, x in st], ls, marker=mk, mfc="none", lw=0.8, color=c,
                   label=f"{method}, {hand}: search done (unverified)")
        q = [r.get("best_q") for r in rs]
        b.plot([d for d, x in zip(dims, q) if x is not None], [x for x in q if x is not None], ls, marker=mk,
               color=c, label=f"{method}, {hand}")
    a.axhline(budget, color="k", lw=0.8, ls=":")
    for ax in (a, b):
        ax.set_xticks(sorted({r["dim"] for r in rows}))
    a.set_yscale("log")
    a.set_xlabel("CX-space dimension")
    a.set_ylabel("time to first verified grasp [s]")
    a.set_title(f"×: no verified grasp within the {budget:g} s budget", fontsize=9)
    b.set_xlabel("CX-space dimension")
    b.set_ylabel(f"best verified Q within {budget:g} s")
    fig.legend(*a.get_legend_handles_labels(), loc="lower center", ncol=3, fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0.16, 1, 1))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_markdown(rows: list[dict], args, command: str, png: Path, out: Path) -> None:
    text = f"""# Scaling: grid vs solver, CX-space dimension 2 … 22

Regenerate: `{command}`

Each row is one trial in a fresh process on this machine (2 cores shared; one trial at a time).
The clock starts after the instance is loaded; everything after it counts (solver: warm starts,
NLP build from the compiled-C disk cache, solves, verification; grid: the decomposed search, then
verification of its candidates, best grid Q first, until one passes). The solver's one-off C
compile of each variant's NLP is done beforehand in its own process and shown in brackets: add
it for a first-ever run ("interpreted": the NLP is beyond the size cxopt compiles to C, see
`cxopt/nlp/compile.py`, and runs on CasADi's interpreted functions). Budget per trial: **{args.budget:g} s**; a
grid search still running then is stopped (killed after a {GRACE:g} s grace), a grid over its cell
or combination budget (`cxopt grid` defaults: 2·10⁷ cells per subgrid, 5·10⁶ candidates) stops
at once. Solver: {args.starts} warm starts (seed {args.seed}), formulation `{args.formulation}`,
solved one after another until the budget. "best verified Q" is the best Q of a grasp that
passed exact verification within the budget; "best grid Q" is the grid's own best candidate,
which generally fails verification (grid nodes penetrate the payload). Variants:
`cxopt/compare/variants.py` (Utah-MIT: the paper's set-up with more joints, then the ball
position, then a box pose at 22-D; parametric: N fingers × M joints around the same ball;
two-finger steps use the paper's forces-only Q1, three or more fingers full Q1). The grid
alone, at several resolutions and with its memory: `results/grid_scaling.md`.

{table(rows)}

![time to first verified grasp and best Q against the CX dimension]({png.name})
"""
    out.write_text(text)


def main(argv=None) -> int:
    p = OneLineParser(prog="python -m cxopt.compare.scaling", description=doc_summary(__doc__))
    p.add_argument("--budget", type=float, default=60.0, help="seconds per trial (default 60)")
    p.add_argument("--resolution", default="10", help="grid resolutions, comma-separated (default 10)")
    p.add_argument("--starts", type=int, default=32, help="solver warm starts (default 32)")
    p.add_argument("--formulation", default="optimal")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--hands", default="utah_mit,parametric", help="variant families (default both)")
    p.add_argument("--dims", default="", help="only these CX dimensions, comma-separated")
    p.add_argument("--out", default="results/scaling.md")
    args = p.parse_args(argv)
    hands = args.hands.split(",")
    dims = {int(d) for d in args.dims.split(",") if d}
    variants = [v for v in all_variants() if v.hand in hands and (not dims or v.dim in dims)]
    rows = run_study(variants, args.budget, [int(r) for r in args.resolution.split(",")], args.starts,
                     args.formulation, args.seed, say=lambda s: print(s, file=sys.stderr))
    command = shlex.join(["python", "-m", "cxopt.compare.scaling", *(argv if argv is not None else sys.argv[1:])])
    render(rows, args, command, Path(args.out))
    return 0


def render(rows: list[dict], args, command: str, out: Path) -> None:
    """Write the rows (``<out>.json``), the plot (``<out>.png``) and the Markdown ``out``."""
    png = plot(rows, args.budget, out.with_suffix(".png"))
    (out.with_suffix(".json")).write_text(json.dumps(rows, indent=1) + "\n")
    write_markdown(rows, args, command, png, out)
    print(f"wrote {out}, {png}")


if __name__ == "__main__":
    sys.exit(main())
