"""How well the NLP's surrogate σ ranks feasible grasps against exact Q1 (Spearman ρ).

    python -m cxopt.nlp.surrogate_study                       # writes results/surrogate_ranking.md
    python -m cxopt.nlp.surrogate_study --instances paper_utah_mit_sphere --grasps 600

Grasps: per-finger samples of the free joints (payload at its nominal pose), combined over
fingers, each finger's closest contact link within ``--band`` of the payload as the contact set;
each start is projected onto Ψ* without quality (``optimal`` with ``sets.quality = "off"``: the
nearest configuration whose contacts touch and nothing penetrates or collides); kept when Ipopt
succeeds and exact verification (coal, :class:`cxopt.sets.verify.Verifier`) finds no violation
other than quality or singularity; duplicates (joints within 0.5°) dropped. For each grasp:

* σ* — the surrogate's optimum at that fixed configuration (:meth:`NLP.surrogate`), on the
  contacts exact Q1 sees (every contact link within the contact tolerance on exact geometry);
* Q1 exact — the instance's measure on exact geometry (the verifier's contacts);
* Q1 smooth — the same measure on the NLP's smooth contact points and normals (isolates the
  surrogate's ranking from the sphere-set geometry), and whether σ* ≤ Q1 smooth (the certificate).
"""

from __future__ import annotations

import dataclasses
import platform
import sys
import time
from pathlib import Path

import numpy as np
from scipy.stats import kendalltau, spearmanr

from ..configuration import Configuration, payload_center, placement
from ..instance import load_instance
from ..paths import results_dir
from ..quality.q1 import q1
from ..sets.verify import Verifier
from .build import build_nlp, nominal_x
from .formulation import load_formulation
from ..cli.parser import OneLineParser


def sample_starts(nlp, n: int, seed: int, band: float = 0.015, per_finger: int = 3000):
    """Up to ``n`` (x, contacts): per-finger joint samples whose closest contact link is within
    ``band`` [m] of the payload, combined over ≥ 2 fingers (payloads at their nominal poses),
    kept when no self-collision or obstacle row is violated."""
    pb, inst = nlp.problem, nlp.instance
    sym, cands, geo = pb.sym, pb.candidates, nlp.compiled.geometry
    x0 = nominal_x(sym)
    rng = np.random.default_rng(seed)
    options = []
    for f in inst.hand.fingers:
        idx = [k for k, v in enumerate(sym.variables) if v.kind == "joint" and v.name in f.joints]
        mine = [i for i, (lk, _) in enumerate(cands) if lk in f.links]
        if not idx or not mine:
            continue
        lo = np.array([sym.variables[k].lower for k in idx])
        hi = np.array([sym.variables[k].upper for k in idx])
        X = np.tile(x0, (per_finger, 1))
        X[:, idx] = rng.uniform(lo, hi, size=(per_finger, len(idx)))
        D = np.array(geo.map(per_finger)(X.T)[2]).reshape(per_finger, len(cands))[:, mine]
        ok = [(X[s, idx], cands[mine[int(np.argmin(np.abs(D[s])))]]) for s in range(per_finger)
              if np.min(np.abs(D[s])) < band and np.min(D[s]) > -band / 3]
        if ok:
            options.append((idx, ok))
    clear = _clearance_check(nlp)
    out = []
    names = [p.name for p in inst.payloads]
    for _ in range(50 * n):
        if len(out) >= n or len(options) < 2:
            break
        chosen = [o for o in options if rng.random() < 0.7]
        if len(chosen) < 2:
            continue
        x, con = x0.copy(), []
        for idx, ok in chosen:
            q, (lk, j) = ok[rng.integers(len(ok))]
            x[idx] = q
            con.append((lk, names[j]))
        if clear(x):
            out.append((x, con))
    return out


def _clearance_check(nlp):
    """x -> the start violates no self-collision or obstacle row (they depend on x only)."""
    import casadi as ca

    blocks = [b for b in nlp.layout.blocks.values() if b.name.startswith(("self[", "obstacle["))]
    if not blocks:
        return lambda x: True
    f = nlp.problem.sym.taps.close("clearance", [nlp.problem.sym.x], [ca.vertcat(*[b.expr for b in blocks])])
    lb = np.concatenate([b.lb for b in blocks])
    return lambda x: bool(np.all(np.array(f(x)).ravel() >= lb))


def _feasible(reasons: list[str]) -> bool:
    """Exact verification found nothing but quality/singularity shortfalls."""
    return all(("force closure" in r) or ("Q" in r and "<" in r) or ("singular" in r) for r in reasons)


def study(instance_name: str, grasps: int, seed: int, *, jit: bool | None = None, log=print) -> dict:
    """Feasible grasps of one instance with σ*, exact Q1 and smooth Q1 (see the module docstring)."""
    inst = load_instance(instance_name)
    base = load_formulation("optimal")
    feas_form = dataclasses.replace(base, name="feasible", quality="off", singularity="off",
                                    weights=dataclasses.replace(base.weights, proximity=1.0))
    rank = build_nlp(inst, base, jit=jit)
    feas = build_nlp(inst, feas_form, jit=jit)
    verifier = Verifier(inst)
    names = [p.name for p in inst.payloads]
    d = 3 if inst.quality_measure == "q1_forces" else 6
    rows, seen = [], []
    starts = sample_starts(rank, 10 * grasps, seed)
    t0 = time.perf_counter()
    tried = 0
    for x, con in starts:
        if len(rows) >= grasps:
            break
        tried += 1
        res = feas.solve(x, contacts=con)
        if not res.success:
            continue
        if any(np.max(np.abs(res.x - s)) < np.radians(0.5) for s in seen):
            continue
        cfg = Configuration(inst, res.q, res.poses)
        ver = verifier.verify(cfg)
        if not _feasible(ver.reasons):
            continue
        seen.append(res.x)
        # σ* on the contacts exact Q1 sees (every contact link within the contact tolerance)
        exact = [(c.link, names[c.payload]) for c in ver.contacts if c.link in inst.hand.contact_links]
        if not exact:
            continue
        sur = rank.surrogate(res.x, contacts=exact)
        sigma = float(sur.sigma.min()) if sur.success else np.nan
        pts = np.array([c.point for c in sur.contacts])
        nrm = -np.array([c.normal for c in sur.contacts])
        L = inst.torque_length(inst.payloads[0])
        center = payload_center(inst.payloads[0].shape, placement(*res.poses[0]))
        q_smooth = q1(pts, nrm, inst.friction, center, n_edges=inst.friction_edges, torque_scale=L,
                      forces_only=d == 3) if len(pts) else 0.0
        rows.append({"sigma": sigma, "q1": float(ver.quality), "q1_smooth": float(q_smooth),
                     "contacts": len(exact), "sur_ok": bool(sur.success)})
        if len(rows) % 50 == 0:
            log(f"  {instance_name}: {len(rows)} grasps ({tried} starts, {time.perf_counter() - t0:.0f} s)")
    return {"instance": instance_name, "measure": inst.quality_measure, "d": d, "rows": rows, "tried": tried,
            "time": time.perf_counter() - t0}


def summary(res: dict) -> dict:
    rows = [r for r in res["rows"] if r["sur_ok"] and np.isfinite(r["sigma"])]
    s = np.array([r["sigma"] for r in rows])
    qe = np.array([r["q1"] for r in rows])
    qs = np.array([r["q1_smooth"] for r in rows])
    fc = qe > 0
    out = {"n": len(rows), "n_closure": int(fc.sum())}
    if len(rows) >= 3:
        out["rho_exact"] = float(spearmanr(s, qe).statistic)
        out["rho_smooth"] = float(spearmanr(s, qs).statistic)
        out["tau_exact"] = float(kendalltau(s, qe).statistic)
        out["certificate"] = float(np.mean(np.maximum(s, 0) <= qs + 1e-6))
    if fc.sum() >= 3:
        out["rho_exact_closure"] = float(spearmanr(s[fc], qe[fc]).statistic)
    fs = qs > 0
    if fs.sum() >= 3:
        out["rho_smooth_closure"] = float(spearmanr(s[fs], qs[fs]).statistic)
    out["top10_overlap"] = _top_overlap(s, qe, 10) if len(rows) >= 10 else float("nan")
    return out


def _top_overlap(a, b, k):
    return len(set(np.argsort(-a)[:k]) & set(np.argsort(-b)[:k])) / k


def write_report(results: list[dict], path: Path, command: str) -> None:
    lines = ["# Surrogate ranking study: σ (certified Q1 lower bound) against exact Q1", "",
             f"Produced by `{command}` (cxopt/nlp/surrogate_study.py; method in its docstring and in",
             "`formulations/optimal.md`). Machine: " + f"{platform.processor() or platform.machine()}, "
             f"Python {sys.version.split()[0]}.", "",
             "σ* is the surrogate's optimum at each fixed feasible grasp; Q1 exact is the instance's measure on",
             "exact geometry (coal contacts within the contact tolerance); Q1 smooth is the same measure on the",
             "NLP's smooth contacts. *certificate*: fraction of grasps with max(σ*, 0) ≤ Q1 smooth (the bound).", "",
             "| instance | measure | grasps | force closure | Spearman ρ (σ*, Q1 exact) | ρ on closure grasps | "
             "ρ (σ*, Q1 smooth) | ρ smooth, closure | Kendall τ (exact) | top-10 overlap | certificate | time [s] |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for res in results:
        s = summary(res)
        f = lambda k: f"{s[k]:.3f}" if k in s and np.isfinite(s[k]) else "–"  # noqa: E731
        lines.append(f"| {res['instance']} | {res['measure']} | {s['n']} | {s['n_closure']} | {f('rho_exact')} | "
                     f"{f('rho_exact_closure')} | {f('rho_smooth')} | {f('rho_smooth_closure')} | {f('tau_exact')} | "
                     f"{f('top10_overlap')} | "
                     f"{f('certificate')} | {res['time']:.0f} |")
    lines.append("")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines))


def main(argv=None) -> int:
    ap = OneLineParser(prog="python -m cxopt.nlp.surrogate_study", description=__doc__.split("\n")[0])
    ap.add_argument("--instances", nargs="*", default=["paper_utah_mit_sphere", "allegro_sphere"])
    ap.add_argument("--grasps", type=int, default=500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=results_dir() / "surrogate_ranking.md")
    ap.add_argument("--no-jit", action="store_true")
    args = ap.parse_args(argv)
    command = "python -m cxopt.nlp.surrogate_study " + " ".join(argv if argv is not None else sys.argv[1:])
    results = []
    for name in args.instances:
        res = study(name, args.grasps, args.seed, jit=False if args.no_jit else None)
        results.append(res)
        print(name, summary(res), flush=True)
        write_report(results, args.out, command.strip())
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
