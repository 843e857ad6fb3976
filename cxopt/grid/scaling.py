"""Where the grid stops being practical: time and memory against CX-space dimension, measured.

    python -m cxopt.grid.scaling              # writes results/grid_scaling.md (about an hour)

Each case is a variant of the paper's instance (Utah-MIT hand, ball of radius 30 mm at
[50, 0, 50] mm, thumb roll -13°, forces-only Q1 for every case so the quality cost is comparable)
with more joints, more fingers or the ball's position free. Every case runs in a fresh child
process (``--case NAME --resolution N``) so its peak memory (ru_maxrss) is its own; a case that
exceeds the time budget is stopped and reported as such.
"""

from __future__ import annotations

import json
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ..cli.parser import OneLineParser

COMMAND = "python -m cxopt.grid.scaling"
PITCH = ("proximal", "medial", "distal")
# name -> (fingers, joints per finger (suffixes), free ball components)
CASES = {
    "2f×2j (paper)": (("thumb", "index"), ("proximal", "medial"), ()),
    "2f×3j": (("thumb", "index"), PITCH, ()),
    "2f×4j": (("thumb", "index"), ("roll", *PITCH), ()),
    "3f×2j": (("thumb", "index", "middle"), ("proximal", "medial"), ()),
    "4f×2j": (("thumb", "index", "middle", "ring"), ("proximal", "medial"), ()),
    "2f×2j + ball x": (("thumb", "index"), ("proximal", "medial"), ("x",)),
    "2f×2j + ball xyz": (("thumb", "index"), ("proximal", "medial"), ("x", "y", "z")),
    "3f×3j": (("thumb", "index", "middle"), PITCH, ()),
    "2f×4j + ball xyz": (("thumb", "index"), ("roll", *PITCH), ("x", "y", "z")),
    "4f×4j + ball xyz (utah_mit_sphere)": (("thumb", "index", "middle", "ring"), ("roll", *PITCH), ("x", "y", "z")),
}
RUNS = [("2f×2j (paper)", 10), ("2f×2j (paper)", 20), ("2f×2j (paper)", 40), ("2f×2j (paper)", 80),
        ("2f×3j", 6), ("2f×3j", 10), ("2f×3j", 14), ("2f×4j", 6), ("2f×4j", 10),
        ("3f×2j", 10), ("4f×2j", 10), ("3f×3j", 6), ("3f×3j", 10),
        ("2f×2j + ball x", 10), ("2f×2j + ball xyz", 6), ("2f×2j + ball xyz", 10),
        ("2f×4j + ball xyz", 4), ("2f×4j + ball xyz", 6),
        ("4f×4j + ball xyz (utah_mit_sphere)", 3), ("4f×4j + ball xyz (utah_mit_sphere)", 4)]
LOWER = {"x": 0.04, "y": -0.01, "z": 0.04}
UPPER = {"x": 0.06, "y": 0.01, "z": 0.06}


def case_toml(name: str) -> str:
    fingers, joints, free = CASES[name]
    free_joints = [f"{f}_{j}" for f in fingers for j in joints]
    lines = ['name = "scaling"', 'hand = "utah_mit"', "[joints]",
             "free = [" + ", ".join(f'"{j}"' for j in free_joints) + "]"]
    if "thumb_roll" not in free_joints:
        lines.append("values = { thumb_roll = -13.0 }")
    lines += ["[[payloads]]", 'name = "ball"', 'shape = "sphere"', "radius = 0.03", "mass = 0.1",
              "position = [0.05, 0.0, 0.05]"]
    if free:
        lines.append("free = [" + ", ".join(f'"{c}"' for c in free) + "]")
        lines.append("position_lower = [" + ", ".join(str(LOWER.get(c, v)) if c in free else str(v)
                                                      for c, v in zip("xyz", (0.05, 0.0, 0.05))) + "]")
        lines.append("position_upper = [" + ", ".join(str(UPPER.get(c, v)) if c in free else str(v)
                                                      for c, v in zip("xyz", (0.05, 0.0, 0.05))) + "]")
    lines += ["[contact]", "friction = 0.5", "[quality]", 'measure = "q1_forces"', "friction_edges = 8"]
    return "\n".join(lines) + "\n"


def child(name: str, N: int, max_combos: int) -> dict:
    from ..cxspace import CXSpace
    from ..instance import load_instance
    from .search import GridTooLarge, run_grid

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "case.toml"
        path.write_text(case_toml(name))
        inst = load_instance(path)
    space = CXSpace(inst)
    t0 = time.perf_counter()
    out = {"case": name, "resolution": N, "cx_dim": space.dim, "eq11": inst.largest_subspace_dim,
           "full_cells": float(N) ** space.dim}
    try:
        run = run_grid(inst, [N] * space.dim, sets="paper", max_cells=10**9, max_combos=max_combos,
                       progress=lambda msg: print(json.dumps({"progress": msg}), flush=True))
        out.update(status="done", stages=dict(run.stages), times=run.times,
                   subspaces=[(s.set, s.dim, s.full_cells, s.evaluated) for s in run.subspaces],
                   best_q=float(run.quality.max()) if len(run.quality) else 0.0)
    except GridTooLarge as exc:
        out.update(status=f"stopped: {exc}", stages=dict(exc.stages), times=exc.times,
                   subspaces=[(s.set, s.dim, s.full_cells, s.evaluated) for s in exc.subspaces])
    out["time"] = time.perf_counter() - t0
    out["max_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return out


def run_case(name: str, N: int, budget: float, max_combos: int) -> dict:
    cmd = [sys.executable, "-m", "cxopt.grid.scaling", "--case", name, "--resolution", str(N),
           "--max-combos", str(max_combos)]
    t0 = time.perf_counter()
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=budget)
    except subprocess.TimeoutExpired as exc:
        text = exc.stdout.decode() if isinstance(exc.stdout, bytes) else (exc.stdout or "")
        done = [json.loads(line)["progress"] for line in text.splitlines() if line.startswith('{"progress"')]
        last = [m for m in done if not m.startswith("payload collision")]
        fingers, joints, free = CASES[name]
        n, m = len(joints), len(free)
        dim = len(fingers) * n + m
        return {"case": name, "resolution": N, "time": time.perf_counter() - t0, "cx_dim": dim,
                "eq11": n + max(n if len(fingers) > 1 else 0, m), "full_cells": float(N) ** dim,
                "status": f"stopped at the {budget:.0f} s budget" + (f" after: {'; '.join(last)}" if last else "")}
    if p.returncode != 0:
        return {"case": name, "resolution": N, "status": "failed: " + p.stderr.strip().splitlines()[-1],
                "time": time.perf_counter() - t0}
    return json.loads(p.stdout.strip().splitlines()[-1])


def _cands(r: dict) -> str:
    s = r.get("stages", {})
    return str(s.get("every active finger on its boundary", "–"))


def q1_costs(repeats: int = 20) -> list[tuple[int, float, float]]:
    """Time [s] of one Q1 evaluation against the number of contacts (random contacts on a 30 mm
    sphere, seed 0): (contacts, forces only, full 6-D wrenches)."""
    import numpy as np

    from ..quality.q1 import q1

    rng = np.random.default_rng(0)
    out = []
    for n in (2, 4, 6, 8, 12):
        p = rng.normal(size=(n, 3))
        p = 0.03 * p / np.linalg.norm(p, axis=1)[:, None]
        times = []
        for forces_only in (True, False):
            t0 = time.perf_counter()
            for _ in range(repeats):
                q1(p, -p / 0.03, 0.5, np.zeros(3), n_edges=8, torque_scale=0.03, forces_only=forces_only)
            times.append((time.perf_counter() - t0) / repeats)
        out.append((n, *times))
    return out


def write_page(path: Path, rows: list[dict], budget: float, max_combos: int, total: float,
               costs: list[tuple[int, float, float]]) -> None:
    L = ["# Grid baseline: time and memory against dimension\n",
         f"Regenerate with:\n\n    {COMMAND}\n",
         f"Machine: {platform.processor() or platform.machine()}, one core, Python {platform.python_version()}. "
         f"Each case runs in its own process (peak RSS is that process's); budget {budget:.0f} s per case, "
         f"at most {max_combos:,} candidate combinations. Total {total / 60:.1f} min.\n",
         "Cases are the paper's instance (Utah-MIT, ball r = 30 mm at [50, 0, 50] mm, forces-only Q1) with "
         "more free joints per finger, more fingers, or the ball's position free (x ∈ [40, 60] mm, "
         "y ∈ [−10, 10] mm, z ∈ [40, 60] mm). `N` values per coordinate. Columns: the CX dimension n + m, "
         "the largest decomposed search (eq. 11), the cells of the full product grid N^(n+m) that a search "
         "without decomposition would test, the cells actually tested by exact collision queries (all "
         "decomposed sets), candidates (one boundary cell per finger, joined on the pose), survivors (free "
         "of self-collision, each needing a Q1 hull), wall time, peak memory.\n",
         "The *undecomposed* column estimates how long testing every cell of the full product grid would "
         "take at this run's measured cost per exact payload-collision cell (one test per active finger per "
         "cell); the grid's own time is the *time* column (the search only, instance loading excluded).\n",
         "| case | N | n+m | eq. 11 | full grid | undecomposed [s] | cells tested | boundary cells / finger | "
         "candidates | survivors | time [s] | Ψ_pyld / self / Q [s] | peak RSS [MB] | best Q |",
         "|---|---:|---:|---:|---:|---:|---:|---|---:|---:|---:|---|---:|---:|"]
    for r in rows:
        s = r.get("stages", {})
        t = r.get("times", {})
        tested = sum(e for _, _, _, e in r.get("subspaces", []))
        bnd = "/".join(str(v) for k, v in s.items() if k.startswith("boundary ")) or "–"
        done = r.get("status") == "done"
        free = f"{s['free of self-collision']:,}" if "free of self-collision" in s else "–"
        status = "" if done else f" ({r['status']})"
        pay = [(e, r["times"].get("payload", 0.0)) for name, _, _, e in r.get("subspaces", []) if name.startswith("payload[")]
        n_cells = sum(e for e, _ in pay)
        est = (f"{r.get('full_cells', 0) * (r['times']['payload'] / n_cells) * len(CASES[r['case']][0]):.3g}"
               if n_cells else "–")
        L.append(f"| {r['case']} | {r['resolution']} | {r.get('cx_dim', '')} | {r.get('eq11', '')} | "
                 f"{r.get('full_cells', 0):.3g} | {est} | {tested or '–'} | {bnd} | {_cands(r)} | {free} | "
                 f"{r['time']:.1f}{status} | {t.get('payload', 0):.1f} / {t.get('self', 0):.1f} / "
                 f"{t.get('quality', 0):.1f} | {r.get('max_rss_mb', 0):.0f} | "
                 + (f"{r['best_q']:.3f}" if done else "–") + " |")
    L.append("")
    L.append("Cost of one Q1 evaluation (`cxopt.quality.q1`, 8 cone edges, qhull) against the number of "
             "contacts — the grid pays it once per survivor:\n")
    L.append("| contacts | forces only [ms] | full 6-D wrenches [ms] |\n|---:|---:|---:|")
    for n, a, b in costs:
        L.append(f"| {n} | {a * 1e3:.2f} | {b * 1e3:.1f} |")
    L.append("")
    done = [r for r in rows if r.get("status") == "done" and r["stages"]["free of self-collision"] > 0]
    if done:
        per_q = [r["times"]["quality"] / r["stages"]["free of self-collision"] for r in done]
        per_c = [r["times"]["payload"] / max(1, r["subspaces"][0][3]) for r in done]
        L.append(f"Measured unit costs: one exact payload-collision cell {1e6 * min(per_c):.0f}–"
                 f"{1e6 * max(per_c):.0f} µs (forward kinematics + coal, Python loop); one survivor's contacts "
                 f"and Q1 {1e3 * min(per_q):.2f}–{1e3 * max(per_q):.2f} ms.\n")
    zero = [r for r in rows if r.get("status") == "done" and r["stages"]["every active finger on its boundary"] == 0]
    for r in zero:
        none = [k[len("boundary "):] for k, v in r["stages"].items() if k.startswith("boundary ") and v == 0]
        L.append(f"{r['case']} at N = {r['resolution']}: no candidate, because {', '.join(none)} never touches "
                 "the ball (every active finger must be on its boundary).\n")
    finished = [r for r in rows if r.get("status") == "done" and r["stages"]["free of self-collision"] > 0]
    stopped = [r for r in rows if r.get("status") != "done"]
    if finished:
        tq = sum(r["times"].get("quality", 0.0) for r in finished)
        tt = sum(r["time"] for r in finished)
        big = max(finished, key=lambda r: r["stages"]["free of self-collision"])
        L.append(f"Over the finished runs, {100 * tq / tt:.0f}% of the search time is the quality step (contacts "
                 f"and Q1 of every survivor). The largest finished run, {big['case']} at N = {big['resolution']}, "
                 f"had {big['stages']['every active finger on its boundary']:,} candidates and "
                 f"{big['stages']['free of self-collision']:,} survivors in {big['time']:.0f} s and "
                 f"{big['max_rss_mb']:.0f} MB.\n")
    if stopped:
        L.append("Stopped: " + "; ".join(f"{r['case']} at N = {r['resolution']} ({r['status']})" for r in stopped)
                 + ".\n")
    L.append("## Where it stops\n")
    L.append("* The decomposition keeps the *collision* searches small: a finger's Ψ_pyld,i grid has "
             "N^(n_i + m) cells, not N^(n + m), and Ψ_self,ij is only evaluated on the boundary cells' pairs.\n"
             "* What grows without bound is the *combination* step: candidates are the product of the fingers' "
             "boundary-cell counts (joined on the pose), and every one free of self-collision needs its own "
             "contact set and a Q1 hull. With the pose free, each finger's boundary is an (n_i + m − 1)-D "
             "surface in its grid, so candidates grow like N^(Σ(n_i + m − 1) − (F − 1)·m) for F fingers.\n"
             "* Cells themselves are cheap (a few µs: Pinocchio's C++ loop over the collision pairs); the "
             "cost is per *survivor*: about half a millisecond for its contacts and a forces-only Q1 hull, "
             "10–40 ms for a full 6-D Q1 hull with 6–12 contacts (table above). Tens of thousands of "
             "survivors take seconds; millions take longer than the budget.\n"
             "* So the grid stays practical for two or three fingers with two or three free joints each, or "
             "a free pose at a coarse N; with four joints per finger (8-D at N = 10), a free pose at N ≥ 6 "
             "with four joints per finger, or the full 19-D Utah-MIT problem beyond N = 3 (3 values per "
             "coordinate: nearly no resolution), it is stopped by the candidate limit or the time budget.\n")
    path.write_text("\n".join(L))


def main(argv=None) -> int:
    ap = OneLineParser(prog="python -m cxopt.grid.scaling", description=__doc__.splitlines()[0])
    ap.add_argument("--case")
    ap.add_argument("--resolution", type=int, default=10)
    ap.add_argument("--max-combos", type=int, default=5_000_000)
    ap.add_argument("--budget", type=float, default=600.0)
    ap.add_argument("--out", default="results/grid_scaling.md")
    ap.add_argument("--only", help="comma-separated run indices (for a partial run)")
    args = ap.parse_args(argv)
    if args.case:
        print(json.dumps(child(args.case, args.resolution, args.max_combos)))
        return 0
    rows = []
    t0 = time.perf_counter()
    runs = RUNS if not args.only else [RUNS[int(i)] for i in args.only.split(",")]
    for name, N in runs:
        r = run_case(name, N, args.budget, args.max_combos)
        print(f"{name} N={N}: {r.get('status')} {r.get('time', 0):.1f} s", flush=True)
        rows.append(r)
    costs = q1_costs()
    write_page(Path(args.out), rows, args.budget, args.max_combos, time.perf_counter() - t0, costs)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
