"""Reproduce the paper's sec. V with the grid baseline and write ``results/paper_reproduction.md``.

    python -m cxopt.grid.reproduce            # ~3 min; writes the page, figures, counts.json

Runs ``paper_utah_mit_sphere`` at 10 × 10 per finger (the paper's sets: Ψ_pyld, Ψ_self, Q),
compares the counts with the paper's, measures how the counts move when the dimensions the
paper does not give are varied one at a time, and searches (seeded random search) for plausible
dimensions whose counts come closest to the paper's.
"""

from __future__ import annotations

import json
import math
import platform
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..cxspace import CXSpace
from ..grasp import write_grasps
from ..instance import load_instance
from .axes import GridAxes
from .figures import grasp_3d, write_figures
from .result import grid_grasps
from .search import GridRun, run_grid
from .variants import instance_variant
from ..cli.parser import OneLineParser

INSTANCE = "paper_utah_mit_sphere"
COMMAND = "python -m cxopt.grid.reproduce"
# the paper's numbers (sec. V): thumb = f0, index = f1
PAPER = {"cells of thumb": 100, "cells of index": 100, "boundary thumb": 17, "boundary index": 13,
         "every active finger on its boundary": 221, "free of self-collision": 188, "with Q = 0": 31}
FIT_KEYS = ("boundary thumb", "boundary index", "every active finger on its boundary",
            "free of self-collision", "with Q = 0")
# one-at-a-time ranges of the unknown dimensions (plausible for a human-sized hand)
SENSITIVITY = {
    "ball radius [mm]": ("ball", [20, 25, 30, 35]),
    "proximal [mm]": ("proximal", [40, 45, 50]),
    "medial [mm]": ("medial", [24, 28, 32]),
    "distal [mm]": ("distal", [20, 25, 30]),
    "phalanx radius [mm]": ("radius", [7, 9, 11]),
    "finger spacing [mm]": ("spacing", [20, 25, 30]),
    "thumb base x [mm]": ("thumb_x", [90, 100, 110, 120]),
    "thumb base z [mm]": ("thumb_z", [-20, -10, 0, 10, 20]),
    "friction μ": ("mu", [0.3, 0.5, 0.7, 1.0]),
}
# Our judgement by eye on top_grasps.png (side view): one finger curls its medial and distal
# phalanges over the ball while the other presses along its length from the opposite side, so
# the ball is caged from above and both sides. Located by joint angles [deg]; its rank is computed.
LOOKS_BEST = {"thumb_proximal": 20.0, "thumb_medial": 0.0, "index_proximal": 0.0, "index_medial": 40.0}
FIT_RANGES = {"proximal": (38, 52), "medial": (22, 34), "distal": (18, 32), "radius": (6, 12),
              "thumb_x": (90, 130), "thumb_z": (-20, 20), "ball": (20, 35), "mu": (0.3, 1.0)}
FIT_STEPS = {"proximal": 1.0, "medial": 1.0, "distal": 1.0, "radius": 0.5, "thumb_x": 2.0, "thumb_z": 2.0,
             "ball": 1.0, "mu": 0.05}


def _hand_defaults() -> dict[str, float]:
    from ..hand.generator import UTAH_MIT
    return dict(UTAH_MIT)


def variant(params: dict[str, float], workdir: Path):
    """The paper instance with hand dimensions / ball radius [mm] and μ replaced."""
    p = dict(params)
    keys = {}
    if "ball" in p:
        keys["radius"] = repr(p.pop("ball") / 1e3)
    if "mu" in p:
        keys["friction"] = repr(float(p.pop("mu")))
    dims = {k: v / 1e3 for k, v in p.items()}
    return instance_variant(INSTANCE, hand_dims=dims or None, keys=keys, workdir=workdir)


def counts(inst, N: int = 10, axes: GridAxes | None = None) -> tuple[dict, GridRun]:
    run = run_grid(inst, [N] * CXSpace(inst).dim, sets="paper", axes=axes)
    c = dict(run.stages)
    c["best Q"] = float(run.quality.max()) if len(run.quality) else 0.0
    return c, run


def _score(c: dict) -> float:
    return float(sum(abs(c[k] - PAPER[k]) for k in FIT_KEYS) / sum(PAPER[k] for k in FIT_KEYS))


def contact_side(inst, cfg, d) -> str:
    """"palm" if the payload touches the link's palmar side (the generated hands' link +x), else "nail"."""
    R = cfg.data.oMf[inst.hand.model.getFrameId(d.link, pin.BODY)].rotation
    return "palm" if float(np.asarray(d.normal) @ R[:, 0]) < 0 else "nail"


def _fmt(v) -> str:
    return f"{v:.4f}" if isinstance(v, float) else str(v)


def sensitivity(workdir: Path) -> list[dict]:
    base = {k: v * 1e3 for k, v in _hand_defaults().items()}
    rows = []
    for label, (key, values) in SENSITIVITY.items():
        for v in values:
            inst = variant({key: v}, workdir)
            c, _ = counts(inst)
            default = (0.03 * 1e3 if key == "ball" else 0.5 if key == "mu" else base.get(key))
            rows.append({"parameter": label, "value": v, "default": math.isclose(v, default), **c})
    return rows


def fit(workdir: Path, samples: int, seed: int) -> list[dict]:
    """Seeded random search over FIT_RANGES, then coordinate descent from the three best; the five
    best distinct designs by :func:`_score` (all five counts)."""
    rng = np.random.default_rng(seed)

    def evaluate(p: dict) -> dict:
        c, _ = counts(variant(p, workdir))
        return {"params": p, "counts": c, "score": _score(c)}

    out = [evaluate({k: float(round(rng.uniform(*r), 2 if k == "mu" else 1)) for k, r in FIT_RANGES.items()})
           for _ in range(samples)]
    out.sort(key=lambda r: r["score"])
    for start in list(out[:3]):
        cur = start
        for _ in range(4):
            improved = False
            for k, h in FIT_STEPS.items():
                for sgn in (1, -1):
                    p = dict(cur["params"])
                    p[k] = round(min(max(p[k] + sgn * h, FIT_RANGES[k][0]), FIT_RANGES[k][1]), 2)
                    trial = evaluate(p)
                    if trial["score"] < cur["score"] - 1e-12:
                        cur, improved = trial, True
            if not improved:
                break
        out.append(cur)
    seen, best = set(), []
    for r in sorted(out, key=lambda r: r["score"]):
        key = tuple(sorted(r["params"].items()))
        if key not in seen:
            seen.add(key)
            best.append(r)
        if len(best) == 5:
            break
    return best


def alternatives(inst, run: GridRun) -> list[tuple[str, dict]]:
    """Counts under other readings of the paper's grid (cell centres; 8-neighbour boundary)."""
    out = []
    space = CXSpace(inst)
    axes = GridAxes(space, [10] * space.dim)
    for k, c in enumerate(space.coordinates):
        step = (c.upper - c.lower) / 10
        axes.values[k] = c.lower + step * (np.arange(10) + 0.5)
    c, _ = counts(inst, axes=axes)
    out.append(("grid nodes at the 10 cell centres (4.5°, 13.5°, …, 85.5°)", c))
    from scipy import ndimage
    alt = {}
    for f in run.fingers:
        col = run.parts[f].collision
        free_nb = ndimage.binary_dilation(~col, structure=np.ones((3, 3), bool))
        alt[f"boundary {f}"] = int((col & free_nb).sum())
    alt["every active finger on its boundary"] = int(np.prod(list(alt.values())))
    out.append(("boundary with the 8 diagonal neighbours too (count only)", alt))
    return out


def write_page(path: Path, figdir: Path, main: dict, run: GridRun, all_counts: dict, alts, sens, best,
               top_rows, zero_sides, pen, elapsed: dict, samples: int, seed: int, looks_best: dict) -> None:
    inst = run.instance
    rel = lambda p: Path(p).relative_to(path.parent).as_posix()  # noqa: E731
    dims = _hand_defaults()
    L = []
    L.append("# Reproducing the paper's section V with the grid baseline\n")
    L.append(f"Regenerate everything on this page (numbers, tables, figures) with:\n\n    {COMMAND}\n")
    L.append(f"It runs `cxopt.grid` on `{INSTANCE}` (the same as `cxopt grid {INSTANCE} --resolution 10 "
             f"--sets paper`), {sum(len(v[1]) for v in SENSITIVITY.values())} one-at-a-time variants and a "
             f"{samples}-sample random search (seed {seed}). Machine: {platform.processor() or platform.machine()}, "
             f"Python {platform.python_version()}; total {elapsed['total']:.0f} s.\n")
    L.append("## Set-up and geometry assumptions\n")
    L.append("The paper gives: Utah-MIT hand, 4 identical fingers (roll [−60°, 60°] + 3 pitch [0°, 90°]); "
             "thumb and index proximal and medial pitch free (4-D CX-space), every other joint at 0° but "
             "the thumb roll at −13°; a sphere frozen at [5, 0, 5] cm in the palm frame; forces-only "
             "Ferrari–Canny quality; a 10 × 10 grid per finger. It does not give the link lengths, the "
             "finger thickness, where the thumb sits, the sphere's radius or the friction coefficient. Ours "
             "(generated hand `cxopt/hand/generator.py`, estimates documented in "
             "`cxopt/hand/data/utah_mit/README.md`):\n")
    L.append("| quantity | value |\n|---|---|")
    for k, label in (("proximal", "proximal link"), ("medial", "medial link"), ("distal", "distal link"),
                     ("radius", "phalanx (capsule) radius"), ("spacing", "finger spacing"),
                     ("thumb_x", "thumb base x (opposite the index)"), ("thumb_z", "thumb base z")):
        L.append(f"| {label} | {dims[k] * 1e3:g} mm |")
    ball = inst.payloads[0]
    L.append(f"| sphere radius | {ball.shape.to_dict()['size'][0] * 1e3:g} mm (centre [{', '.join(f'{v:g}' for v in ball.position * 1e3)}] mm) |")
    L.append(f"| friction μ, cone edges | {inst.friction:g}, {inst.friction_edges} |")
    L.append(f"| quality | `{inst.quality_measure}` (forces only, as the paper) |")
    L.append("| grid | 10 values per joint, 0°, 10°, …, 90° (limits included) |")
    L.append("| contact | coal signed distance ≤ 1 mm per (link, ball), penetrating ones included |\n")
    L.append("## The paper's numbers beside ours\n")
    fitted = best[0]["counts"]
    L.append("| stage | paper | ours (`--sets paper`) | ours (`--sets all`) | fitted design (below) |\n"
             "|---|---:|---:|---:|---:|")
    for k, v in main.items():
        if k == "best Q":
            continue
        L.append(f"| {k} | {PAPER.get(k, '–')} | {v} | {all_counts.get(k, '–')} | {fitted.get(k, '–')} |")
    for k, v in all_counts.items():
        if k not in main and k != "best Q":
            L.append(f"| {k} | – | – | {v} | – |")
    L.append(f"| best Q (`{inst.quality_measure}`) | – | {main['best Q']:.4f} | {all_counts['best Q']:.4f} | "
             f"{fitted['best Q']:.4f} |\n")
    L.append("`--sets all` adds Ψ_ds>ds,min at each finger's deepest contact, Ψ_obst and Ψ_q,lim; the paper "
             "shows only Ψ_pyld, Ψ_self and Q.\n")
    L.append("Dimensions actually searched (eqs. 7–11; the full CX-space is 4-D, 10⁴ cells):\n")
    L.append("| set | dim | cells of its subgrid | cells evaluated |\n|---|---:|---:|---:|")
    for s in run.subspaces:
        L.append(f"| {s.set} | {s.dim} | {s.full_cells} | {s.evaluated} |")
    L.append("")
    L.append("## Figures\n")
    figs = [("fig1-2_thumb.png", "Fig. 1: thumb – ball collision states over its two pitch joints "
             "(x: collision, o: boundary ∂Ψ_pyld,0, ·: free)."),
            ("fig1-2_index.png", "Fig. 2: the same for the index finger."),
            ("fig3_thumb_index.png", "Fig. 3: thumb–index self-collision over the boundary cells (thumb "
             "horizontal, index vertical, each ordered palm side first, dashed lines between the sides)."),
            ("fig4_quality.png", "Fig. 4: sorted qualities of the configurations free of self-collision."),
            ("fig6_contacts.png", "Fig. 6: number of hand–ball contacts in the same order."),
            ("top_grasps.png", "The ten best configurations (fig. 5 is the paper's fourth best)."),
            ("looks_best.png", "The configuration that looks most robust (see below).")]
    for f, cap in figs:
        if (figdir / f).is_file():
            L.append(f"![{f}]({rel(figdir / f)})\n\n*{cap}*\n")
    L.append("The same figures for the fitted design (last section) are in "
             f"[`{rel(figdir / 'fitted')}/`]({rel(figdir / 'fitted')}/).\n")
    L.append("## The top configurations\n")
    L.append("| rank | Q | thumb prox/med [°] | index prox/med [°] | contacts (link: side, signed distance mm) | max penetration [mm] |")
    L.append("|---:|---:|---|---|---|---:|")
    for r in top_rows:
        L.append(f"| {r['rank']} | {r['q']:.4f} | {r['thumb']} | {r['index']} | {r['contacts']} | {r['pen']:.1f} |")
    L.append("")
    lb = looks_best
    where = (f"rank **#{lb['rank']}** of {len(run.quality)} (Q = {lb['q']:.4f})" if lb["rank"] else
             "not among the survivors of this run")
    L.append(f"**Which looks best.** Judged as the paper did, by eye on `top_grasps.png` (side view, index "
             f"left, thumb right): the configurations where one finger curls its medial and distal phalanges "
             f"over the ball while the other presses along its length from the opposite side cage the ball "
             f"from above and from both sides; the V-shaped pinches above them in the ranking (both fingers "
             f"nearly straight, all contacts in the ball's upper half) squeeze it toward the open palm side. "
             f"The one we pick, thumb {LOOKS_BEST['thumb_proximal']:.0f}/{LOOKS_BEST['thumb_medial']:.0f}°, "
             f"index {LOOKS_BEST['index_proximal']:.0f}/{LOOKS_BEST['index_medial']:.0f}° (`looks_best.png`), "
             f"is {where}"
             + ("" if lb["rank"] in (None, 1) else f", not the numerically best (Q = {top_rows[0]['q']:.4f})")
             + ". Like the paper, human judgement and Q1 disagree; the paper blames point contacts and "
             "grid penetrations. Every grid grasp penetrates the ball: "
             f"max penetration over the {len(run.quality)} survivors {pen['min']:.1f}–{pen['max']:.1f} mm "
             f"(median {pen['median']:.1f} mm), far above the 1 mm tolerance, so `verification.passed` is "
             "false for all of them in `grasps.json` — the paper's own caveat (sec. V).\n")
    zs = zero_sides
    verdict = ("as in the paper, most are" if zs["both_nail"] > zs["n"] / 2 else
               f"unlike the paper, only {zs['both_nail']} are")
    L.append(f"**Zero quality.** {zs['n']} configurations have Q = 0. Contact sides among them: "
             f"{zs['text']}. The paper says most of its 31 had fingernail-side contacts on both fingers; "
             f"{verdict} nail-side on both fingers ({zs['both_palm']} are palm-side on both). Their inward "
             f"contact normals share a direction (mean inward normal {zs['mean_normal']}), so some force "
             "cannot be resisted.\n")
    L.append("## Why the counts differ\n")
    L.append(f"* **Unknown dimensions.** The boundary and self-collision counts depend on link lengths, finger "
             "thickness, the thumb's placement and the sphere's radius, none of which the paper gives "
             f"(sensitivity table below). With the thumb base at x = {dims['thumb_x'] * 1e3:g} mm our thumb and index "
             "are nearly mirror images about the ball (centre x = 50 mm), so their maps are nearly identical; "
             "the paper's 17 vs 13 shows its thumb and index met the ball differently "
             "(another thumb placement or link lengths).\n"
             f"* **Self-collisions.** Our proximal links ({dims['proximal'] * 1e3:g} mm each, "
             f"{2 * dims['radius'] * 1e3:g} mm thick) from bases {dims['thumb_x'] * 1e3:g} mm apart nearly "
             "meet in the middle when both are flexed far, so most fingernail-side pairs collide; the paper "
             "had far fewer self-collisions (33 of 221), i.e. fingers farther apart or shorter relative to "
             f"their spacing (the fitted design below puts the thumb base at x = {best[0]['params']['thumb_x']:g} mm).\n"
             "* **Geometry model.** The paper used polytopes for hand and ball; we use capsules and an exact "
             "sphere, so cells near the surface can flip.\n"
             "* **Reading of the grid.** Whether the 10 values include both limits, and which neighbours count "
             "for the boundary, change the counts (measured below).\n"
             "* **Quality.** The Q = 0 count depends on μ (not given) and on the contact model (ours: one "
             "contact per link at coal's witness point).\n")
    L.append("| alternative reading | " + " | ".join(FIT_KEYS) + " |\n|---|" + "---:|" * len(FIT_KEYS))
    for label, c in alts:
        L.append(f"| {label} | " + " | ".join(str(c.get(k, "–")) for k in FIT_KEYS) + " |")
    L.append("")
    L.append("## Sensitivity to the unknown dimensions\n")
    L.append("One quantity varied at a time, the others at the defaults above (bold row: the default).\n")
    cols = [*FIT_KEYS, "best Q"]
    L.append("| parameter | value | " + " | ".join(cols) + " |\n|---|---:|" + "---:|" * len(cols))
    L.append("| *paper* | | " + " | ".join(str(PAPER.get(k, "")) for k in cols) + " |")
    for r in sens:
        b = "**" if r["default"] else ""
        L.append(f"| {r['parameter']} | {b}{r['value']:g}{b} | " + " | ".join(_fmt(r[k]) for k in cols) + " |")
    L.append("")
    L.append("## Dimensions closest to the paper's counts\n")
    L.append(f"A seeded random search ({samples} designs, seed {seed}, uniform in: "
             + ", ".join(f"{k} {lo}–{hi}" + ("" if k == "mu" else " mm") for k, (lo, hi) in FIT_RANGES.items())
             + "), refined by coordinate descent from the three best; score = Σ|ours − paper| / Σ paper over "
             "the five counts below:\n")
    L.append("| # | " + " | ".join(FIT_RANGES) + " | " + " | ".join(FIT_KEYS) + " | score |")
    L.append("|---:|" + "---:|" * (len(FIT_RANGES) + len(FIT_KEYS) + 1))
    L.append("| paper | " + " | ".join("" for _ in FIT_RANGES) + " | " + " | ".join(str(PAPER[k]) for k in FIT_KEYS) + " | |")
    for i, b in enumerate(best, 1):
        c = b["counts"]
        L.append(f"| {i} | " + " | ".join(f"{b['params'][k]:g}" for k in FIT_RANGES) + " | "
                 + " | ".join(str(c[k]) for k in FIT_KEYS) + f" | {b['score']:.3f} |")
    b = best[0]
    L.append("")
    L.append("Recommended if the goal is to approach the paper's counts (all within human-hand ranges): "
             + ", ".join(f"{k} = {b['params'][k]:g}" + ("" if k == "mu" else " mm") for k in FIT_RANGES) + ". "
             "They are fitted to five numbers, so they show that the paper's counts are reachable with a "
             "plausible hand, not what the paper's hand was; the several different designs with similar scores "
             "say the same. The shipped generator is unchanged.\n")
    L.append("## Timing\n")
    L.append(f"Grid run of the paper instance (10 × 10 per finger): {elapsed['grid']:.2f} s "
             + "(" + ", ".join(f"{k} {v:.3f} s" for k, v in run.times.items()) + "); figures "
             f"{elapsed['figures']:.1f} s; sensitivity {elapsed['sensitivity']:.0f} s; fit {elapsed['fit']:.0f} s.\n")
    path.write_text("\n".join(L))


def main(argv=None) -> int:
    ap = OneLineParser(prog="python -m cxopt.grid.reproduce", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/paper_reproduction.md")
    ap.add_argument("--figures", default="results/grid/paper_utah_mit_sphere")
    ap.add_argument("--samples", type=int, default=600)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    out, figdir = Path(args.out), Path(args.figures)
    figdir.mkdir(parents=True, exist_ok=True)
    t_all = time.perf_counter()
    elapsed = {}
    inst = load_instance(INSTANCE)
    t0 = time.perf_counter()
    main_c, run = counts(inst)
    elapsed["grid"] = time.perf_counter() - t0
    all_run = run_grid(inst, [10] * 4, sets="all")
    all_c = dict(all_run.stages)
    all_c["best Q"] = float(all_run.quality.max()) if len(all_run.quality) else 0.0
    t0 = time.perf_counter()
    write_figures(run, figdir)
    elapsed["figures"] = time.perf_counter() - t0
    write_grasps(figdir / "grasps.json", grid_grasps(run, top=10, total_time=elapsed["grid"]))
    (figdir / "counts.json").write_text(json.dumps({"command": COMMAND, "instance": INSTANCE, "resolution": 10,
                                                    "sets": "paper", "stages": dict(run.stages)}, indent=1) + "\n")
    space = CXSpace(inst)
    top_rows = []
    for rank, s_i in enumerate(run.order[:10], start=1):
        x = run.x_of(int(run.survivors[s_i]))
        cfg = space.point(x)
        deg = dict(zip(space.names, np.degrees(x)))
        cs = run.contacts[s_i]
        sides = {d.link: contact_side(inst, cfg, d) for d in cs}
        top_rows.append({
            "rank": rank, "q": float(run.quality[s_i]), "s_i": int(s_i),
            "thumb": f"{deg['thumb_proximal']:.0f}/{deg['thumb_medial']:.0f}",
            "index": f"{deg['index_proximal']:.0f}/{deg['index_medial']:.0f}",
            "contacts": ", ".join(f"{d.link}: {sides[d.link]}, {d.distance * 1e3:.1f}" for d in cs),
            "pen": max(0.0, -min(d.distance for d in cs)) * 1e3,
            })
    looks_best = {"rank": None, "q": 0.0}
    target = np.array([math.radians(LOOKS_BEST[n]) for n in space.names])
    for rank, s_i in enumerate(run.order, start=1):
        x = run.x_of(int(run.survivors[s_i]))
        if np.allclose(x, target, atol=1e-9):
            looks_best = {"rank": rank, "q": float(run.quality[s_i])}
            cfg = space.point(x)
            grasp_3d(inst, cfg, [d.contact("ball") for d in run.contacts[s_i]], figdir / "looks_best.png",
                     title=f"looks best: rank #{rank}, Q = {run.quality[s_i]:.4f}", around_payload=0.03)
            break
    zero = [i for i in range(len(run.quality)) if run.quality[i] <= 0]
    kinds: dict[str, int] = {}
    for i in zero:
        cfg = space.point(run.x_of(int(run.survivors[i])))
        s = {f: "/".join(sorted({contact_side(inst, cfg, d) for d in run.contacts[i] if d.link.startswith(f)}))
             for f in ("thumb", "index")}
        key = f"thumb {s['thumb']}, index {s['index']}"
        kinds[key] = kinds.get(key, 0) + 1
    nz = [-np.asarray(d.normal) for i in zero for d in run.contacts[i]]
    mean_n = np.mean(nz, axis=0) if nz else np.zeros(3)
    zero_sides = {"mean_normal": "[" + ", ".join(f"{v:+.2f}" for v in mean_n) + "]", "n": len(zero), "both_palm": kinds.get("thumb palm, index palm", 0),
                  "both_nail": kinds.get("thumb nail, index nail", 0), "text": "; ".join(f"{v} × ({k})" for k, v in sorted(kinds.items(), key=lambda t: -t[1])) or "none"}
    pens = np.array([max(0.0, -min(d.distance for d in cs)) for cs in run.contacts]) * 1e3
    pen = {"min": float(pens.min()), "max": float(pens.max()), "median": float(np.median(pens))} if len(pens) \
        else {"min": 0.0, "max": 0.0, "median": 0.0}
    alts = alternatives(inst, run)
    with tempfile.TemporaryDirectory(prefix="cxopt-repro-") as tmp:
        t0 = time.perf_counter()
        sens = sensitivity(Path(tmp))
        elapsed["sensitivity"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        best = fit(Path(tmp), args.samples, args.seed)
        elapsed["fit"] = time.perf_counter() - t0
        _, fitted_run = counts(variant(best[0]["params"], Path(tmp)))
        write_figures(fitted_run, figdir / "fitted")
    elapsed["total"] = time.perf_counter() - t_all
    write_page(out, figdir, main_c, run, all_c, alts, sens, best, top_rows, zero_sides, pen, elapsed,
               args.samples, args.seed, looks_best)
    print(f"wrote {out} and {figdir}/ in {elapsed['total']:.0f} s")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
