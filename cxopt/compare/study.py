"""``results/compare.md``: grid vs solver on the paper's instance and larger ones.

    python -m cxopt.compare.study --out results/compare.md

The paper's instance at the paper's resolution (10 values per coordinate), then larger variants
of the scaling study (:mod:`cxopt.compare.variants`) at the finest grid that finishes in about
half a minute on this machine. Each section names the ``cxopt compare`` command that gives the
same table for that instance (variants: the TOML written to ``--instances-dir``).
"""

from __future__ import annotations

import shlex
import sys
import time
from pathlib import Path

from ..instance import load_instance
from .report import machine_note
from .run import compare, write_comparison
from .variants import all_variants
from ..cli.parser import OneLineParser, doc_summary

CASES = (("paper_utah_mit_sphere", "10"), ("scaling_utah_mit_06d", "10"), ("scaling_utah_mit_08d", "6"),
         ("scaling_parametric_06d", "10"))


def main(argv=None) -> int:
    p = OneLineParser(prog="python -m cxopt.compare.study", description=doc_summary(__doc__))
    p.add_argument("--starts", type=int, default=16)
    p.add_argument("--top", type=int, default=10)
    p.add_argument("--out", default="results/compare.md")
    p.add_argument("--instances-dir", default="results/compare/instances",
                   help="where the variant instances are written (default results/compare/instances)")
    args = p.parse_args(argv)
    t0 = time.perf_counter()
    out = Path(args.out)
    figs = out.with_suffix("")
    variants = {v.name: v for v in all_variants()}
    sections = []
    for name, res in CASES:
        src = str(variants[name].write(Path(args.instances_dir))) if name in variants else name
        inst = load_instance(src)
        print(f"{name}: grid R={res}, solver K={args.starts}", file=sys.stderr, flush=True)
        grid, solver = compare(inst, resolution=res, starts=args.starts, top=args.top)
        d = write_comparison(inst, grid, solver, figs, plot_ref=f"{figs.name}/{inst.name}_best_k.png")
        cmd = shlex.join(["cxopt", "compare", src, "--resolution", res, "--starts", str(args.starts),
                          "--top", str(args.top)])
        sections.append(d["markdown"] + f"\nSame table alone: `{cmd}`\n")
    command = shlex.join(["python", "-m", "cxopt.compare.study", *(argv if argv is not None else sys.argv[1:])])
    out.write_text(f"""# Grid baseline vs solver

Regenerate: `{command}`

{machine_note(time.perf_counter() - t0)}

Both methods on the same instance, one after the other, on that machine.
Grid: the paper's set method with the dimensional decomposition (`cxopt grid`, every set of
eq. 2), survivors ranked by its Q; it reports its best {args.top} by Q, and its best
1000 survivors are verified on exact geometry. Solver: {args.starts} warm starts, formulation
`optimal`; it reports its verified, distinct grasps. The same verifier checks both (joint limits,
self-collision, penetration ≤ tolerance, contacts on contact links, singularity, Q > 0).
*Penetration*: the verifier's largest depth; *contact gap*: the largest distance of a claimed
contact (grid: each active finger; solver: its active contacts) from the payload surface
(`cxopt/compare/metrics.py`). *Exact set-membership tests*: every exact test of a CX-space set
(`cxopt/compare/counting.py`); the solver's include the self-collision tests of the pregrasp
search along each verified grasp's opening path (since 2026-12-23), and it also evaluates every
set's smooth form once per NLP iteration. Wall times include the solver's NLP build and warm
starts (the build loads the NLP's compiled C from the disk cache; a first-ever run adds the one-off compile, 4–40 s for
these instances). The grid's high Q at resolution 10 comes from penetration: on the paper's
instance, at finer resolutions its best Q falls below the solver's (`results/grid_resolution.md`).

""" + "\n".join(sections))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
