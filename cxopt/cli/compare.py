"""``cxopt compare INSTANCE...``: the grid baseline and the solver side by side."""

from __future__ import annotations

import shlex

from .batch import _number
from .outputs import check_folder, write_text, writing


def register(sub):
    p = sub.add_parser(
        "compare", help="grid baseline vs solver on the same instance (table and plots)",
        description="Run the paper's grid method and the solver on each instance and write, side by side: "
                    "best Q, distinct verified grasps, largest penetration and contact gap, wall time, "
                    "exact set-membership tests, and the quality of the best grasps of each.")
    p.add_argument("instances", nargs="+", metavar="INSTANCE", help="shipped instance names or .toml paths")
    p.add_argument("--resolution", default="10", metavar="N", help="grid values per CX coordinate (as cxopt grid; "
                                                                   "default 10)")
    p.add_argument("--starts", "-k", default="16", metavar="K", help="solver starts (default 16)")
    p.add_argument("--formulation", "-f", default="optimal", help="solver formulation (default: optimal)")
    p.add_argument("--seed", default="0", metavar="S", help="solver seed (default 0)")
    p.add_argument("--top", default="10", metavar="K", help="best grasps compared side by side (default 10)")
    p.add_argument("--verify-max", default="1000", metavar="N",
                   help="grid survivors verified on exact geometry, best Q first (default 1000)")
    p.add_argument("--max-cells", default="20000000", metavar="N", help="grid cell budget per decomposed subgrid")
    p.add_argument("--max-combos", default="5000000", metavar="N", help="grid budget of candidate combinations")
    p.add_argument("--out", default="compare", metavar="DIR", help="output folder (default: ./compare)")
    return p


def run(args) -> int:
    from ..compare import compare, write_comparison
    from ..compare.report import metric_rows
    from ..instance import load_instance
    from ..nlp.formulation import load_formulation
    from .table import format_table

    kw = dict(resolution=args.resolution, starts=_number(args.starts, "starts", 1), formulation=args.formulation,
              seed=_number(args.seed, "seed", 0), top=_number(args.top, "top", 1),
              verify_max=_number(args.verify_max, "verify-max", 0), max_cells=_number(args.max_cells, "max-cells", 1),
              max_combos=_number(args.max_combos, "max-combos", 1))
    out = check_folder(args.out, "--out")
    load_formulation(args.formulation)          # a bad formulation fails before the folder is made
    instances = [load_instance(s) for s in args.instances]
    with writing(out, "--out"):
        out.mkdir(parents=True, exist_ok=True)
    sections = []
    for inst in instances:
        grid, solver = compare(inst, **kw)
        sections.append(write_comparison(inst, grid, solver, out)["markdown"])
        print(f"{inst.name} ({inst.cx_dim}-D)")
        print(format_table(["", "grid", "solver"], metric_rows(grid, solver)) + "\n")
    command = shlex.join(["cxopt", "compare", *args.instances, "--resolution", args.resolution, "--starts",
                          str(kw["starts"]), "--formulation", args.formulation, "--seed", str(kw["seed"]),
                          "--top", str(kw["top"]), "--out", str(out)])
    write_text(out / "compare.md", f"# Grid vs solver\n\nRegenerate: `{command}`\n\n" + "\n".join(sections), "--out")
    print(f"wrote {out / 'compare.md'}")
    return 0
