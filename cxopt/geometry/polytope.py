"""A convex polytope, from its vertices or from half-spaces A x <= b."""

from __future__ import annotations

from functools import cached_property

import casadi as ca
import numpy as np

from ..errors import GeometryError
from ._checks import array, positive
from ._smooth import smax_tree
from ._triangles import nearest_on_mesh_brute
from .shape import Shape

_ARC_STEP = np.radians(15.0)  # largest angle between plane normals sampled across an edge
_DIR_MIN = np.radians(2.0)    # extra directions closer than this to another one are dropped


def _hull(points: np.ndarray, source: str, key: str):
    from scipy.spatial import ConvexHull, QhullError
    try:
        hull = ConvexHull(points)
    except (QhullError, ValueError) as exc:
        raise GeometryError(source, key, "degenerate polytope: the points span no volume "
                            f"(fewer than 4, coplanar or collinear) ({str(exc).splitlines()[0]})") from None
    scale = float(np.ptp(points, axis=0).max())
    if hull.volume <= 1e-12 * scale ** 3:
        raise GeometryError(source, key, "degenerate polytope: zero volume")
    return hull


def _from_halfspaces(A: np.ndarray, b: np.ndarray, source: str) -> np.ndarray:
    """Vertices of ``{x : A x <= b}`` (GeometryError if empty, flat or unbounded)."""
    from scipy.optimize import linprog
    from scipy.spatial import HalfspaceIntersection, QhullError
    norms = np.linalg.norm(A, axis=1)
    if np.any(norms < 1e-12):
        raise GeometryError(source, "A", "has a zero row")
    # Chebyshev centre: max r s.t. A x + ‖A_i‖ r <= b, 0 <= r <= 1e3 (flags unboundedness)
    res = linprog(np.r_[0, 0, 0, -1.0], A_ub=np.c_[A, norms], b_ub=b,
                  bounds=[(None, None)] * 3 + [(0, 1e3)], method="highs")
    if res.status != 0 or res.x[3] <= 1e-9 * max(1.0, float(np.abs(b).max())):
        raise GeometryError(source, "A", "the half-spaces A x <= b enclose no volume")
    if res.x[3] >= 1e3 - 1e-6:
        raise GeometryError(source, "A", "the half-spaces A x <= b are unbounded")
    try:
        hs = HalfspaceIntersection(np.c_[A, -b], res.x[:3])
    except QhullError as exc:
        raise GeometryError(source, "A", f"degenerate half-spaces ({str(exc).splitlines()[0]})") from None
    return hs.intersections


class ConvexPolytope(Shape):
    """Convex polytope from ``vertices`` (N, 3) [m] (their convex hull, scipy/Qhull) or from
    half-spaces ``A`` (M, 3), ``b`` (M,) [m], ``{x : A x <= b}``. Keeps both representations:
    ``vertices`` (hull vertices), ``triangles`` (outward hull triangles, indices into vertices)
    and ``A``, ``b`` (unit-normal facets, coplanar triangles merged).

    Exact: inside ``sd = max_j (A_j p − b_j)`` (normal A_j of the nearest facet), outside the
    distance to the nearest hull triangle (normal from it to p).
    Smooth (C¹): ``sd(p) = max_{‖n‖=1} (n·p − h(n))`` with the support ``h(n) = max_v n·v``
    holds exactly for a convex body, inside and out. The directions are sampled (rows of U): the
    facet normals, arcs between adjacent facet normals (every 15°) and 162 icosphere directions
    (those within 2° of another dropped), and the maximum is smoothed by the pairwise
    :func:`smax` tree of width κ = ``rounding`` (default 1 mm, at most 0.1 × the inradius):
    ``smax_tree(U p − h, κ)``. Every term is a supporting plane (a lower bound of sd) and smax
    never exceeds the max, so the smooth sd is <= the exact one: it is exact inside away from
    edges (the facets), and low by the smoothing (<= 2κ/27 per tree level, where planes nearly
    tie: edges and vertices) plus the direction-sampling gap outside near vertices (measured:
    ``smooth_tolerance``).
    """

    kind = "polytope"

    def __init__(self, vertices=None, *, A=None, b=None, rounding: float = 1e-3, source: str = "polytope"):
        if vertices is not None and (A is not None or b is not None):
            raise GeometryError(source, "vertices", "give either vertices or A and b, not both")
        if vertices is not None:
            pts = array(source, "vertices", vertices, (-1, 3))
            key = "vertices"
        elif A is not None and b is not None:
            A = array(source, "A", A, (-1, 3))
            b = array(source, "b", b, (len(A),))
            if len(A) < 4:
                raise GeometryError(source, "A", f"needs at least 4 half-spaces, got {len(A)}")
            pts, key = _from_halfspaces(A, b, source), "A"
        else:
            raise GeometryError(source, "vertices", "give vertices, or A and b")
        if len(pts) < 4:
            raise GeometryError(source, key, f"degenerate polytope: needs at least 4 points, got {len(pts)}")
        hull = _hull(pts, source, key)
        self.input_kind = key
        idx = hull.vertices
        remap = np.full(len(pts), -1)
        remap[idx] = np.arange(len(idx))
        self.vertices = pts[idx].copy()
        tri = remap[hull.simplices]
        # orient triangles outward (Qhull simplices are not consistently ordered)
        eq = hull.equations
        v0, v1, v2 = (self.vertices[tri[:, i]] for i in range(3))
        flip = np.einsum("ij,ij->i", np.cross(v1 - v0, v2 - v0), eq[:, :3]) < 0
        tri[flip] = tri[flip][:, [0, 2, 1]]
        self.triangles = tri
        # merge coplanar triangles into facets
        scale = float(np.linalg.norm(self.vertices, axis=1).max()) or 1.0
        key_rows = np.round(np.c_[eq[:, :3], eq[:, 3] / scale], 9)
        _, first, facet_of = np.unique(key_rows, axis=0, return_index=True, return_inverse=True)
        self.A = eq[first, :3].copy()
        self.b = -eq[first, 3].copy()
        self._facet_of_triangle = facet_of.ravel()
        self._neighbors = hull.neighbors
        inradius = float(-np.max(self.A @ self.vertices.mean(axis=0) - self.b))
        self.rounding = min(positive(source, "rounding", rounding), 0.1 * inradius)
        self._U = self._directions()
        self._h = np.max(self._U @ self.vertices.T, axis=1)

    def _directions(self) -> np.ndarray:
        import trimesh
        dirs = [self.A]
        f = self._facet_of_triangle
        pairs = {tuple(sorted((f[i], f[j]))) for i, nb in enumerate(self._neighbors) for j in nb if f[i] != f[j]}
        for i, j in pairs:
            n1, n2 = self.A[i], self.A[j]
            ang = np.arccos(np.clip(n1 @ n2, -1.0, 1.0))
            k = int(np.ceil(ang / _ARC_STEP))
            if k > 1:  # slerp strictly between the two facet normals
                t = np.arange(1, k)[:, None] / k
                s = np.sin(ang)
                dirs.append((np.sin((1 - t) * ang) * n1 + np.sin(t * ang) * n2) / s)
        extra = np.concatenate(dirs[1:] + [trimesh.creation.icosphere(subdivisions=2).vertices])
        extra /= np.linalg.norm(extra, axis=1, keepdims=True)
        cos_min = np.cos(_DIR_MIN)
        U = self.A
        for d in extra:
            if np.max(U @ d) < cos_min:
                U = np.vstack([U, d])
        return U

    def sd(self, p):
        return self.sd_normal(p)[0]

    def sd_normal(self, p):
        p = np.atleast_2d(np.asarray(p, dtype=float))
        a = p @ self.A.T - self.b
        j = np.argmax(a, axis=1)
        sd = a[np.arange(len(p)), j]
        n = self.A[j].copy()
        out = sd > 0
        if out.any():
            d, q, _, _ = nearest_on_mesh_brute(p[out], self.vertices, self.triangles)
            sd[out] = d
            ok = d > 0
            n_out = n[out]
            n_out[ok] = (p[out][ok] - q[ok]) / d[ok, None]
            n[out] = n_out
        return sd, n

    def smooth_sd(self, p):
        return smax_tree(ca.mtimes(ca.DM(self._U), p) - ca.DM(self._h), self.rounding)

    @property
    def smooth_tolerance(self) -> float:
        return self._measured_tolerance()

    def feature_points(self):
        e = self.vertices[self.triangles]
        mids = np.concatenate([(e[:, 0] + e[:, 1]) / 2, (e[:, 1] + e[:, 2]) / 2, (e[:, 2] + e[:, 0]) / 2])
        return np.concatenate([self.vertices, mids])

    def coal_geometry(self):
        import coal
        pts = coal.StdVec_Vec3s()
        for v in self.vertices:
            pts.append(np.asarray(v, dtype=float))
        tris = coal.StdVec_Triangle()
        for t in self.triangles:
            tris.append(coal.Triangle(int(t[0]), int(t[1]), int(t[2])))
        return coal.Convex(pts, tris)

    @cached_property
    def center_of_mass(self) -> np.ndarray:
        """The solid's centroid [m] shape=(3,): tetrahedra from the vertex mean to each
        (outward) triangle, weighted by volume."""
        c = self.vertices.mean(axis=0)
        v0, v1, v2 = (self.vertices[self.triangles[:, k]] - c for k in range(3))
        vol = np.einsum("ij,ij->i", v0, np.cross(v1, v2))
        m = c + (vol[:, None] * (v0 + v1 + v2)).sum(axis=0) / (4.0 * vol.sum())
        return np.zeros(3) if np.linalg.norm(m) < 1e-9 else m

    @cached_property
    def center_radius(self) -> float:
        """Radius [m] of a ball about :attr:`center_of_mass` that contains the polytope."""
        c = self.center_of_mass
        return self.bounding_radius if not c.any() else float(np.linalg.norm(self.vertices - c, axis=1).max())

    @property
    def bounding_radius(self) -> float:
        return float(np.linalg.norm(self.vertices, axis=1).max())

    def aabb(self):
        return self.vertices.min(axis=0), self.vertices.max(axis=0)

    def to_dict(self) -> dict:
        lo, hi = self.aabb()
        return {"shape": "polytope", "size": ((hi - lo) / 2).tolist(), "vertices": self.vertices.tolist()}
