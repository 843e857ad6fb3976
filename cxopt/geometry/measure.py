"""Measure smooth-vs-exact deviations: ``python -m cxopt.geometry.measure [--n N] [--ycb DIR]``.

For each representative shape prints ``smooth_tolerance`` (1.25 × the largest deviation on a
fixed sample, plus 1e-9) and the largest and mean |smooth_sd − sd| [m] over a fresh sample of N
points within ``smooth_band`` (0.02 m) of the surface. The numbers in
``formulations/geometry.md`` come from this command.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from . import Box, Capsule, ConvexPolytope, Cylinder, Ellipsoid, HalfSpace, Sphere, TriangleMesh
from ..cli.parser import OneLineParser


def shapes(ycb: Path | None = None) -> list[tuple[str, object]]:
    """(label, shape) pairs of the table."""
    rng = np.random.default_rng(0)
    repo = Path(__file__).resolve().parents[2]
    out = [
        ("sphere r=35mm", Sphere(0.035)),
        ("sphere r=10mm (band > 0.98 r)", Sphere(0.01)),
        ("capsule r=25mm h=35mm", Capsule(0.025, 0.035)),
        ("box 25x30x40mm (half)", Box([0.025, 0.03, 0.04])),
        ("box 50x40x3mm (thin)", Box([0.05, 0.04, 0.003])),
        ("cylinder r=30mm h=45mm", Cylinder(0.03, 0.045)),
        ("cylinder r=40mm h=4mm (disc)", Cylinder(0.04, 0.004)),
        ("ellipsoid 45x30x20mm", Ellipsoid([0.045, 0.03, 0.02])),
        ("ellipsoid 60x12x12mm (prolate)", Ellipsoid([0.06, 0.012, 0.012])),
        ("ellipsoid 40x40x10mm (oblate)", Ellipsoid([0.04, 0.04, 0.01])),
        ("ellipsoid 80x20x10mm", Ellipsoid([0.08, 0.02, 0.01])),
        ("polytope: hull of 25 normal points (σ=30mm)", ConvexPolytope(rng.normal(size=(25, 3)) * 0.03)),
        ("polytope: tetrahedron", ConvexPolytope(np.array([[0.03, 0, -0.01], [-0.02, 0.025, -0.01],
                                                           [-0.02, -0.025, -0.01], [0, 0, 0.035]]))),
        ("plane", HalfSpace([0.3, -0.2, 1.0], 0.01)),
        ("mesh peanut.obj, 2 mm grid", TriangleMesh(repo / "instances" / "meshes" / "peanut.obj")),
        ("mesh peanut.obj, 32 cells (4.6 mm)", TriangleMesh(repo / "instances" / "meshes" / "peanut.obj", max_cells=32)),
    ]
    if ycb is not None and (ycb / "014_lemon.obj").is_file():
        out.append(("mesh YCB 014_lemon, 2 mm grid", TriangleMesh(ycb / "014_lemon.obj")))
        out.append(("mesh YCB 077_rubiks_cube, 2 mm grid", TriangleMesh(ycb / "077_rubiks_cube.obj")))
    return out


def main(argv=None) -> int:
    ap = OneLineParser(prog="python -m cxopt.geometry.measure", description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20000, help="fresh sample size per shape")
    default_ycb = os.environ.get("CXOPT_YCB_DIR", Path(__file__).resolve().parents[3] / "shared" / "objects" / "ycb")
    ap.add_argument("--ycb", type=Path, default=Path(default_ycb))
    args = ap.parse_args(argv)
    print("| shape | smooth_tolerance [m] | max dev [m] | mean dev [m] | time [s] |")
    print("|---|---|---|---|---|")
    for label, s in shapes(args.ycb if args.ycb.is_dir() else None):
        t = time.time()
        tol = s.smooth_tolerance
        n = args.n if s.kind != "mesh" else min(args.n, 5000)
        p = s.band_points(n, seed=2024)
        dev = np.abs(s.smooth_sd_eval(p) - s.sd(p))
        print(f"| {label} | {tol:.2e} | {dev.max():.2e} | {dev.mean():.1e} | {time.time() - t:.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
