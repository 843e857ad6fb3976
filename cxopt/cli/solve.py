"""``cxopt solve [INSTANCE]``: verified grasps from the multi-start NLP, best first."""

from __future__ import annotations

import json
import textwrap

from ..grasp import pregrasp_wrist, write_grasps
from ..instance import load_instance
from ..pipeline import run as run_pipeline
from ..pipeline.run import check_starts_seed
from .check import screen, warn
from .outputs import check_file, writing
from .table import format_table

DEFAULT_INSTANCE = "paper_utah_mit_sphere"
GRASP_SUFFIXES = (".json", ".jsonl")       # what cxopt.grasp.write_grasps writes


def register(sub):
    p = sub.add_parser("solve", help="synthesise verified grasps by nonlinear optimisation",
                       description="Warm-start from grid samples, solve the NLP from several starts, verify "
                                   "every solution on exact geometry, print the verified grasps best first.")
    p.add_argument("instance", nargs="?", default=DEFAULT_INSTANCE,
                   help=f"shipped instance name or .toml path (default: {DEFAULT_INSTANCE})")
    p.add_argument("--formulation", "-f", default="optimal",
                   help="optimal | adequate | free_contacts | path to a formulation .toml (default: optimal)")
    p.add_argument("--starts", "-k", type=int, default=8, help="number of starts (default: 8)")
    p.add_argument("--seed", type=int, default=0, help="random seed of the warm starts (default: 0)")
    p.add_argument("--out", "-o", help="write the verified grasps here (.json or .jsonl)")
    p.add_argument("--json", action="store_true", help="print a JSON report instead of tables")
    return p


def _attempt_rows(report):
    """One row per start; a rejected start shows its first reason (all of them follow the table)."""
    def first(reasons):
        return "-" if not reasons else reasons[0] + (f" (+{len(reasons) - 1} more)" if len(reasons) > 1 else "")
    return [[a.index, a.solver_status, a.iterations, f"{a.time * 1e3:.1f}", "yes" if a.verified else "no",
             f"{a.quality:.4f}", first(a.reasons)] for a in report.attempts]


def _reasons(report, width: int = 100) -> str:
    """Every reason of each start rejected for more than one, wrapped to ``width`` columns."""
    out = []
    for a in report.attempts:
        if len(a.reasons) > 1:
            out.append(textwrap.fill("; ".join(a.reasons), width, initial_indent=f"start {a.index}: ",
                                     subsequent_indent="  ", break_on_hyphens=False))
    return "\n".join(out)


def run(args) -> int:
    check_starts_seed(args.starts, args.seed, ("--starts", "--seed"))
    out = check_file(args.out, "--out", GRASP_SUFFIXES, replaced=True) if args.out is not None else None
    inst = load_instance(args.instance)
    warn("solve", screen(inst, "solve"))     # what cxopt check says of the instance, before solving
    report = run_pipeline(inst, args.formulation, args.starts, args.seed)
    if out and report.grasps:
        with writing(out, "--out"):
            write_grasps(out, report.grasps)
    if args.json:
        print(json.dumps({
            "instance": report.instance, "formulation": report.formulation, "seed": report.seed,
            "timings": report.timings, "verified_fraction": report.verified_fraction, "note": report.note,
            "grasps": [g.to_dict() for g in report.grasps],
            "attempts": [{**{k: v for k, v in vars(a).items() if k not in ("grasp", "configuration")},
                          "solvers": a.grasp.solver.get("solvers", []), "solver_status": a.solver_status,
                          **{k: a.grasp.solver[k] for k in ("first_try", "fallback_from") if k in a.grasp.solver}}
                         for a in report.attempts]}, indent=1))
        return 0 if report.grasps else 1
    fewer = ""
    if len(report.attempts) < args.starts:
        fewer = (f" (of {args.starts} asked: the warm starter found "
                 f"{'no more distinct samples' if report.attempts else 'no sample'} near contact)")
    print(f"instance {inst.name} (CX dim {inst.cx_dim}), formulation {report.formulation}, "
          f"{len(report.attempts)} starts{fewer}, seed {report.seed}")
    if report.attempts:
        print(format_table(["start", "status", "iter", "ms", "verified", "Q", "reasons"], _attempt_rows(report)))
    details = _reasons(report)
    if details:
        print(details)
    t = report.timings
    print("time: " + ", ".join(f"{k.replace('_', ' ')} {v:.2f} s" for k, v in t.items()))
    if not report.grasps:
        print(f"no verified grasp{': ' + report.note if report.note else ''}"
              f"{f'; nothing written to {args.out}' if args.out else ''}")
        return 1
    rows = []
    for k, g in enumerate(report.grasps):
        pen = g.verification.get("max_penetration", 0.0)
        retreat = "-"
        if g.pregrasp.get("joints") is not None:
            retreat = f"{g.pregrasp['retreat'] * 1e3:g}" + (" (wrist)" if pregrasp_wrist(g).any() else "")
        rows.append([k, f"{g.quality['value']:.4f}", _contact_links(g, inst), f"{pen * 1e3:.3f}", retreat,
                     f"{g.solver['time'] * 1e3:.1f}"])
    print(f"\n{len(report.grasps)} verified grasps ({g.quality['measure']}), best first:")
    print(format_table(["#", "Q", "contacts (links)", "max penetration [mm]", "pregrasp retreat [mm]", "solve [ms]"], rows))
    if args.out and report.grasps:
        print(f"wrote {args.out}")
    return 0


def _contact_links(grasp, inst) -> str:
    """The contacting links; with several payloads grouped by payload (``ball_a: l1, l2; ball_b: …``)."""
    if len(inst.payloads) == 1:
        return ", ".join(c.link for c in grasp.contacts)
    return "; ".join(f"{p.name}: " + ", ".join(c.link for c in grasp.contacts if c.object == p.name)
                     for p in inst.payloads)
