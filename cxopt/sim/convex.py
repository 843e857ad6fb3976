"""Convex pieces of a (possibly non-convex) closed triangle mesh, for MuJoCo collisions.

MuJoCo collides a mesh geom as its convex hull, so a non-convex payload is split into cells (boxes
in the mesh's principal frame), each replaced by the hull of the solid's part inside it: the mesh
triangles clipped to the cell, with the cell's corners that lie inside the solid. Such a hull
contains that part, so the pieces together cover the solid; where it bridges a concavity it lies
*outside* the surface, and a hand link touching the true surface there starts inside the
simulated payload. The piece whose hull lies farthest outside (its *deviation*: the largest exact
signed distance of points sampled on its hull's faces: a lower estimate) is split in two, across
the one of the three principal axes and at the fraction (¼, ½, ¾) of its extent whose two hulls
have the least volume, until every deviation is at most ``deviation`` or there are
``max_pieces`` pieces.

The pieces' masses are shared by hull volume, a uniform density over the simulated geometry.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.spatial import ConvexHull, QhullError

SAMPLES = 1500           # points sampled on a hull's faces to measure its deviation
FRACTIONS = (0.25, 0.5, 0.75)


@dataclass(frozen=True)
class Decomposition:
    """Convex pieces: ``pieces`` vertex arrays shape=(k_i, 3) [m]; ``volumes`` their hull volumes
    [m³]; ``mesh_volume`` [m³]; ``excess`` = Σ hull volumes / mesh volume − 1; ``deviation``: the
    largest sampled distance [m] of a piece's hull outside the mesh surface."""

    pieces: list[np.ndarray]
    volumes: list[float]
    mesh_volume: float
    excess: float
    deviation: float


def mesh_volume(V: np.ndarray, F: np.ndarray) -> float:
    """Signed volume [m³] of a closed triangle mesh (vertices shape=(n, 3), faces shape=(m, 3))."""
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def _clip(poly: list[np.ndarray], lo: np.ndarray, hi: np.ndarray) -> list[np.ndarray]:
    """Sutherland–Hodgman clip of one polygon (points in the principal frame) to the box lo ≤ p ≤ hi."""
    for axis in range(3):
        for sign, bound in ((1.0, lo[axis]), (-1.0, -hi[axis])):
            out = []
            n = len(poly)
            for i in range(n):
                p, q = poly[i], poly[(i + 1) % n]
                dp, dq = sign * p[axis] - bound, sign * q[axis] - bound
                if dp >= 0:
                    out.append(p)
                if (dp >= 0) != (dq >= 0):
                    out.append(p + (q - p) * (dp / (dp - dq)))
            poly = out
            if len(poly) < 3:
                return []
    return poly


def _hull(points: np.ndarray) -> ConvexHull | None:
    if len(points) < 4:
        return None
    try:
        return ConvexHull(points)
    except QhullError:
        return None


@dataclass
class _Piece:
    lo: np.ndarray           # the cell, principal frame [m]
    hi: np.ndarray
    hull: ConvexHull
    deviation: float         # [m]
    final: bool = False      # a cut left nothing on one side: not split again


class _Cells:
    """The mesh in its principal frame and the hulls of its parts in boxes of that frame."""

    def __init__(self, V: np.ndarray, F: np.ndarray, sd: Callable[[np.ndarray], np.ndarray]):
        self.centre = V.mean(axis=0)
        _, _, self.R = np.linalg.svd(V - self.centre, full_matrices=False)   # rows: principal axes
        self.V = (V - self.centre) @ self.R.T
        self.tri = self.V[F]                                                # (m, 3, 3)
        self.tmin, self.tmax = self.tri.min(axis=1), self.tri.max(axis=1)
        self.sd = lambda P: np.asarray(sd(P @ self.R + self.centre), float)
        self.rng = np.random.default_rng(0)

    def points(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Extreme-point candidates of the solid inside the box: clipped triangles' vertices and
        the box corners inside the solid."""
        inside = np.all(self.tmin >= lo, axis=1) & np.all(self.tmax <= hi, axis=1)
        touch = ~inside & np.all(self.tmax >= lo, axis=1) & np.all(self.tmin <= hi, axis=1)
        pts = [self.tri[inside].reshape(-1, 3)]
        for t in self.tri[touch]:
            poly = _clip(list(t), lo, hi)
            if poly:
                pts.append(np.array(poly))
        corners = np.array([[(lo, hi)[(k >> a) & 1][a] for a in range(3)] for k in range(8)])
        pts.append(corners[self.sd(corners) < 0.0])
        return np.concatenate(pts, axis=0)

    def piece(self, lo: np.ndarray, hi: np.ndarray) -> _Piece | None:
        h = _hull(self.points(lo, hi))
        return None if h is None else _Piece(lo, hi, h, self.deviation(h))

    def deviation(self, h: ConvexHull) -> float:
        """Largest exact signed distance [m] of points sampled (by area) on the hull's faces."""
        tri = h.points[h.simplices]
        area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
        k = self.rng.choice(len(tri), SAMPLES, p=area / area.sum())
        u, v = self.rng.random(SAMPLES), self.rng.random(SAMPLES)
        flip = u + v > 1.0
        u[flip], v[flip] = 1.0 - u[flip], 1.0 - v[flip]
        t = tri[k]
        P = t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])
        return max(float(self.sd(np.vstack([P, h.points[h.vertices]])).max()), 0.0)

    def split(self, p: _Piece) -> tuple[_Piece, ...]:
        """The piece cut in two across one principal axis where its two hulls have the least volume."""
        pts = p.hull.points
        best = None
        for axis in range(3):
            a, b = pts[:, axis].min(), pts[:, axis].max()
            for frac in FRACTIONS:
                hi_left, lo_right = p.hi.copy(), p.lo.copy()
                hi_left[axis] = lo_right[axis] = a + frac * (b - a)
                hulls = [_hull(self.points(lo, hi)) for lo, hi in ((p.lo, hi_left), (lo_right, p.hi))]
                vol = sum(h.volume for h in hulls if h is not None)
                if best is None or vol < best[0]:
                    best = (vol, (p.lo, hi_left, hulls[0]), (lo_right, p.hi, hulls[1]))
        return tuple(_Piece(lo, hi, h, self.deviation(h)) for lo, hi, h in best[1:] if h is not None)

    def world(self, h: ConvexHull) -> np.ndarray:
        return h.points[h.vertices] @ self.R + self.centre


def convex_pieces(V: np.ndarray, F: np.ndarray, sd: Callable[[np.ndarray], np.ndarray],
                  deviation: float = 2e-4, max_pieces: int = 48) -> Decomposition:
    """Split a closed mesh (vertices [m] shape=(n, 3), faces shape=(m, 3)) into convex pieces whose
    hulls lie at most ``deviation`` [m] outside it (or ``max_pieces`` pieces); ``sd``: the mesh's
    exact signed distance, points shape=(k, 3) [m] → shape=(k,) [m], negative inside."""
    V = np.asarray(V, dtype=float)
    F = np.asarray(F, dtype=int)
    total = abs(mesh_volume(V, F))
    cells = _Cells(V, F, sd)
    first = cells.piece(cells.V.min(axis=0) - 1e-9, cells.V.max(axis=0) + 1e-9)
    pieces = [first] if first is not None else []
    while len(pieces) < max_pieces:
        open_ = [i for i, p in enumerate(pieces) if not p.final and p.deviation > deviation]
        if not open_:
            break
        k = max(open_, key=lambda i: pieces[i].deviation)
        parts = cells.split(pieces[k])
        if len(parts) < 2:
            pieces[k].final = True
        else:
            pieces[k:k + 1] = parts
    volumes = [float(p.hull.volume) for p in pieces]
    return Decomposition([cells.world(p.hull) for p in pieces], volumes, total,
                         sum(volumes) / total - 1.0 if total > 0 else 0.0,
                         max((p.deviation for p in pieces), default=0.0))
