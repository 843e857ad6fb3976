"""A watertight triangle mesh from an OBJ/STL file, with a B-spline smooth distance."""

from __future__ import annotations

import hashlib
import os
from functools import cached_property
from pathlib import Path

import casadi as ca
import numpy as np

from .. import paths
from ..errors import GeometryError
from ..textfile import usable_path
from ._checks import positive, positive_vector
from ._spline import ORDERS, TensorSpline
from ._triangles import EAB, EBC, ECA, VA, VB, VC, closest_on_triangles
from .shape import Shape

_GRIDS: dict[str, np.ndarray] = {}  # in-memory cache of sampled grids, by content hash
_EPS = 1e-4  # [m] smoothing of the distance to the grid beyond it (0 on the grid)
_FACT = (1, 1, 2, 6)  # k! for the Taylor terms of order k ≤ 3


def _load(path: Path, scale: np.ndarray, source: str):
    import trimesh
    usable_path(path, GeometryError, source, "file")
    if not path.is_file():
        raise GeometryError(source, "file", f"no such mesh file: {path}")
    # degenerate faces (zero area) or no volume make trimesh divide by zero: no warning line
    # before the one error line (e.g. a mesh that encloses no volume)
    with np.errstate(divide="ignore", invalid="ignore"):
        try:
            mesh = trimesh.load(str(path), force="mesh", process=True)
        except Exception as exc:  # trimesh raises many types on bad input
            raise GeometryError(source, "file", f"unreadable mesh {path}: {exc}") from None
        if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
            raise GeometryError(source, "file", f"no triangles in {path}")
        mesh = trimesh.Trimesh(np.asarray(mesh.vertices, dtype=float) * scale, np.asarray(mesh.faces), process=True)
        mesh.merge_vertices(merge_tex=True, merge_norm=True)
        mesh.remove_unreferenced_vertices()
        if not mesh.is_watertight:
            raise GeometryError(source, "file", f"mesh {path.name} is not watertight (its signed distance is undefined)")
        if not mesh.is_winding_consistent:
            raise GeometryError(source, "file", f"mesh {path.name} has inconsistent face winding")
        if abs(mesh.volume) <= 1e-15:
            raise GeometryError(source, "file", f"mesh {path.name} encloses no volume")
    if mesh.volume < 0:
        mesh.invert()
    return mesh


class TriangleMesh(Shape):
    """Watertight triangle mesh read from ``file`` (OBJ/STL, via trimesh), vertices times
    ``scale`` (a number or [sx, sy, sz]) [m], in the file's own frame.

    Exact: the nearest triangle from a coal BVH (OBBRSS) query, the nearest point on it
    recomputed exactly (Ericson), and the sign from the angle-weighted pseudo-normal of the
    nearest feature (face, edge or vertex; Bærentzen & Aanæs 2005), which is exact for a closed,
    consistently oriented mesh. Normal: ``±(p − q)/‖p − q‖``, outward.
    Smooth (C² on the grid): the exact sd sampled on a tensor grid, spacing h (``resolution``,
    default 2 mm, coarsened to at most ``max_cells`` nodes per axis) over the bounding box padded
    by ``smooth_band + 4h``, then nodes ``far_growth`` times farther apart each step out to
    ``far_field`` beyond the box (where only the sign of a distance row matters), interpolated
    by a tensor cubic B-spline (not-a-knot, the same spline as ``ca.interpolant(name, 'bspline',
    grid, values)``; coefficients fitted with scipy, evaluated by ``ca.Function.bspline``).
    Beyond the grid: the spline at the nearest grid point plus the (smoothed) distance to it.
    The NLP reads the same spline through taps (:meth:`taylor_sd`, :mod:`cxopt.nlp.taps`).
    The deviation is the interpolation error, largest at sharp creases (measured:
    ``smooth_tolerance``). Grids are cached in memory and in ``<cache root>/sdf`` (``.npz``;
    :func:`cxopt.paths.cache_root`).
    """

    kind = "mesh"
    far_field = 0.3      # [m] beyond the bounding box that the grid reaches
    far_growth = 1.5     # ratio of successive node spacings outside the fine grid

    def __init__(self, file, scale=1.0, *, resolution: float = 2e-3, max_cells: int = 64,
                 source: str | None = None):
        source = source or str(file)
        if isinstance(file, (str, os.PathLike)) and str(file):
            self.path = Path(file)
        else:
            raise GeometryError(source, "file", f"must be a path, got {file!r}")
        if isinstance(scale, (list, tuple, np.ndarray)):
            s = positive_vector(source, "scale", scale, 3)
            self.scale = s.tolist()
        else:
            s = np.full(3, positive(source, "scale", scale))
            self.scale = float(s[0])
        self.resolution = positive(source, "resolution", resolution)
        if isinstance(max_cells, bool) or not isinstance(max_cells, (int, np.integer)) or max_cells < 8:
            raise GeometryError(source, "max_cells", f"must be an integer >= 8, got {max_cells!r}")
        self.max_cells = int(max_cells)
        self.mesh = _load(self.path, s, source)
        self.vertices = np.asarray(self.mesh.vertices, dtype=float)
        self.faces = np.asarray(self.mesh.faces, dtype=np.int64)
        fn = np.asarray(self.mesh.face_normals, dtype=float)
        self._fn = fn
        vn = np.zeros_like(self.vertices)
        np.add.at(vn, self.faces.ravel(), (fn[:, None, :] * self.mesh.face_angles[:, :, None]).reshape(-1, 3))
        self._vn = vn
        fue = np.asarray(self.mesh.faces_unique_edges)
        en = np.zeros((len(self.mesh.edges_unique), 3))
        np.add.at(en, fue.ravel(), np.repeat(fn, 3, axis=0))
        self._en = en[fue]  # (F, 3, 3): pseudo-normal of edges (01, 12, 20) of each face
        self._bvh = None

    # ------------------------------------------------------------------ exact
    def _bvh_model(self):
        import coal
        if self._bvh is None:
            bvh = coal.BVHModelOBBRSS()
            bvh.beginModel(len(self.faces), len(self.vertices))
            bvh.addVertices(np.ascontiguousarray(self.vertices))
            bvh.addTriangles(np.ascontiguousarray(self.faces))
            bvh.endModel()
            self._bvh = bvh
        return self._bvh

    def nearest_triangles(self, p: np.ndarray) -> np.ndarray:
        """Index into ``faces`` of the nearest triangle of each point ``p`` (N, 3) [m], shape=(N,) int64
        (coal BVH queries)."""
        import coal
        bvh = self._bvh_model()
        probe = coal.Sphere(1e-9)
        fn = coal.ComputeDistance(bvh, probe)
        req, res = coal.DistanceRequest(), coal.DistanceResult()
        I, T = coal.Transform3s(), coal.Transform3s()
        out = np.empty(len(p), dtype=np.int64)
        for i, x in enumerate(p):
            T.setTranslation(x)
            res.clear()
            fn(I, T, req, res)
            out[i] = res.b1
        return out

    def sd(self, p):
        return self.sd_normal(p)[0]

    def sd_normal(self, p):
        p = np.atleast_2d(np.asarray(p, dtype=float))
        if len(p) == 0:
            return np.zeros(0), np.zeros((0, 3))
        t = self.nearest_triangles(p)
        f = self.faces[t]
        q, region = closest_on_triangles(p, *(self.vertices[f[:, i]] for i in range(3)))
        pseudo = self._fn[t].copy()
        for code, k in ((VA, 0), (VB, 1), (VC, 2)):
            m = region == code
            pseudo[m] = self._vn[f[m, k]]
        for code, k in ((EAB, 0), (EBC, 1), (ECA, 2)):
            m = region == code
            pseudo[m] = self._en[t[m], k]
        diff = p - q
        d = np.linalg.norm(diff, axis=1)
        sign = np.where(np.einsum("ij,ij->i", diff, pseudo) >= 0, 1.0, -1.0)
        n = pseudo / np.linalg.norm(pseudo, axis=1, keepdims=True)
        ok = d > 1e-12
        n[ok] = sign[ok, None] * diff[ok] / d[ok, None]
        return sign * d, n

    # ------------------------------------------------------------------ smooth
    def grid(self) -> tuple[list[np.ndarray], np.ndarray]:
        """Grid axes (3 arrays) [m] and exact sd values shape=(n0, n1, n2) of the smooth sd."""
        lo, hi = self.aabb()
        size = float((hi - lo).max())
        band = self.smooth_band
        h = max(self.resolution, (size + 2 * band) / (self.max_cells - 9))
        pad = band + 4 * h
        axes = []
        for i in range(3):
            n = int(np.ceil((hi[i] - lo[i] + 2 * pad) / h)) + 1
            c = 0.5 * (lo[i] + hi[i])
            fine = c + (np.arange(n) - (n - 1) / 2) * h
            out, step = [fine[-1]], h
            while out[-1] < hi[i] + self.far_field:
                step *= self.far_growth
                out.append(out[-1] + step)
            right = np.array(out[1:])
            axes.append(np.concatenate([2 * c - right[::-1], fine, right]))
        key = hashlib.sha1(self.vertices.tobytes() + self.faces.tobytes()
                           + np.concatenate(axes).tobytes()).hexdigest()
        values = _GRIDS.get(key)
        file = paths.cache_dir("sdf") / f"{key}.npz"
        if values is None and file.is_file():
            try:
                with np.load(file) as z:
                    values = z["values"]
            except Exception:
                values = None
        if values is None or values.shape != tuple(len(a) for a in axes):
            X = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
            values = self.sd(X).reshape(tuple(len(a) for a in axes))
            try:
                file.parent.mkdir(parents=True, exist_ok=True)
                tmp = file.with_suffix(f".{os.getpid()}.tmp.npz")
                np.savez_compressed(tmp, values=values)
                os.replace(tmp, file)
            except OSError:
                pass  # a read-only cache only costs time
        _GRIDS[key] = values
        return axes, values

    def sd_lower_bound(self, p: np.ndarray) -> np.ndarray:
        """sd(n) − |p − n| at the nearest grid node n (:meth:`grid`, exact sd at the nodes): a
        lower bound, since a signed distance is 1-Lipschitz; within 2·|p − n| ≤ √3·h of the exact
        value on the fine grid (h = 2 mm by default; up to ~2.9 mm measured on the peanut), looser
        in the far field and beyond the grid."""
        lattice = self.__dict__.get("_lattice")
        if lattice is None:
            axes, values = self.grid()
            lattice = (axes, [0.5 * (a[1:] + a[:-1]) for a in axes], values)
            self.__dict__["_lattice"] = lattice
        axes, mids, values = lattice
        p = np.atleast_2d(np.asarray(p, dtype=float))
        idx = [np.searchsorted(m, p[:, ax]) for ax, m in enumerate(mids)]       # the nearest node per axis
        gap2 = sum((p[:, ax] - a[i]) ** 2 for ax, (a, i) in enumerate(zip(axes, idx)))
        return values[idx[0], idx[1], idx[2]] - np.sqrt(gap2)

    def _spline(self) -> ca.Function:
        f = self.__dict__.get("_spline_fn")
        if f is None:
            from scipy.interpolate import make_interp_spline
            axes, c = self.grid()
            knots = []
            for i in range(3):
                s = make_interp_spline(axes[i], c, k=3, axis=i)  # not-a-knot, as ca.interpolant
                c, t = s.c, s.t
                knots.append(list(map(float, t)))
            f = ca.Function.bspline("mesh_sdf", knots, np.asarray(c).ravel(order="C").tolist(), [3, 3, 3], 1, {})
            self.__dict__["_spline_fn"] = f
            self.__dict__["_tensor_spline"] = TensorSpline(knots, np.asarray(c).transpose(2, 1, 0))  # c is (z, y, x)
            # the grid's box and its finest spacing h
            self.__dict__["_grid_box"] = (np.array([a[0] for a in axes]), np.array([a[-1] for a in axes]),
                                          float(np.diff(axes[0]).min()))
        return f

    def smooth_sd(self, p):
        f = self._spline()
        glo, ghi, _ = self.__dict__["_grid_box"]
        if not isinstance(p, (ca.SX, ca.MX)):
            p = ca.DM(p)
        pc = ca.fmin(ca.fmax(p, ca.DM(glo)), ca.DM(ghi))          # nearest grid point
        spline = f.call([pc], False, True)[0] if isinstance(p, ca.SX) else f(pc)
        e = p - pc                                                # 0 on the grid
        return spline + ca.sqrt(ca.dot(e, e) + _EPS ** 2) - _EPS

    # the same distance for the NLP, read through taps (cxopt.nlp.taps): the spline's
    # Taylor model about data points ȳ, exact where the caller sets ȳ = clamp(p)
    def grid_clamp(self, p):
        """The nearest grid point of ``p`` (SX/MX/DM, shape=(3, k)), where the spline is read."""
        lo, hi = self.grid_bounds()
        k = p.shape[1]
        return ca.fmin(ca.fmax(p, ca.repmat(ca.DM(lo), 1, k)), ca.repmat(ca.DM(hi), 1, k))

    def grid_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Corners of the spline's grid, shape=(3,) each [m]."""
        self._spline()
        glo, ghi, _ = self.__dict__["_grid_box"]
        return glo, ghi

    def spline_derivatives(self, points: np.ndarray) -> np.ndarray:
        """The spline's value and partials of order ≤ 3 at grid points, shape=(k, 3) -> shape=(k, 20)
        (:data:`cxopt.geometry._spline.ORDERS`)."""
        self._spline()
        return self.__dict__["_tensor_spline"].derivatives(points)

    @staticmethod
    def taylor_sd(p, data, order: int = 3):
        """:meth:`smooth_sd` at ``p`` (SX, shape=(3, 1)) with the spline replaced by its Taylor
        model of ``order`` (2 or 3) about ȳ = ``data[:3]`` with partials ``data[3:23]``, the grid
        between corners ``data[23:26]`` and ``data[26:29]`` (the model holds no constant of the
        mesh); equal to :meth:`smooth_sd` up to derivatives of that order in p where ȳ is the
        grid point nearest p (:meth:`grid_clamp`)."""
        pc = ca.fmin(ca.fmax(p, data[23:26]), data[26:29])
        d = pc - data[:3]
        pw = [[1.0, d[i], d[i] * d[i], d[i] * d[i] * d[i]] for i in range(3)]
        model = 0
        for col, (a, b, c) in enumerate(ORDERS):
            if a + b + c <= order:
                model += data[3 + col] * (pw[0][a] * pw[1][b] * pw[2][c] / (_FACT[a] * _FACT[b] * _FACT[c]))
        e = p - pc
        return model + ca.sqrt(ca.dot(e, e) + _EPS ** 2) - _EPS

    @property
    def smooth_tolerance(self) -> float:
        return self._measured_tolerance(n=8000, safety=1.5)  # heavy-tailed near creases

    def band_points(self, n: int = 4000, seed: int = 0) -> np.ndarray:
        import trimesh
        rng = np.random.default_rng(seed)
        surf, fi = trimesh.sample.sample_surface(self.mesh, n, seed=seed)
        t = rng.uniform(-self.smooth_band, self.smooth_band, n)
        return np.asarray(surf) + t[:, None] * self._fn[fi]  # |sd| <= |t|

    def penetration(self, geometry, T, hint_point, hint_normal):
        if self.mesh.is_convex:          # coal.Convex: EPA's depth is exact
            return None
        from .penetration import mesh_penetration
        return mesh_penetration(self, geometry, T, hint_point, hint_normal)

    # ------------------------------------------------------------------ misc
    def coal_geometry(self):
        import coal
        if self.mesh.is_convex:
            pts = coal.StdVec_Vec3s()
            for v in self.vertices:
                pts.append(v.copy())
            tris = coal.StdVec_Triangle()
            for t in self.faces:
                tris.append(coal.Triangle(int(t[0]), int(t[1]), int(t[2])))
            return coal.Convex(pts, tris)
        bvh = coal.BVHModelOBBRSS()
        bvh.beginModel(len(self.faces), len(self.vertices))
        bvh.addVertices(np.ascontiguousarray(self.vertices))
        bvh.addTriangles(np.ascontiguousarray(self.faces))
        bvh.endModel()
        return bvh

    @property
    def bounding_radius(self) -> float:
        return float(np.linalg.norm(self.vertices, axis=1).max())

    @cached_property
    def center_of_mass(self) -> np.ndarray:
        """The enclosed solid's centroid [m] shape=(3,), in the file's frame (not its origin
        unless the mesh is centred there; within 1 nm of it, the origin exactly)."""
        c = np.asarray(self.mesh.center_mass, dtype=float)
        return np.zeros(3) if np.linalg.norm(c) < 1e-9 else c

    @cached_property
    def center_radius(self) -> float:
        """Radius [m] of a ball about :attr:`center_of_mass` that contains the mesh."""
        c = self.center_of_mass
        return self.bounding_radius if not c.any() else float(np.linalg.norm(self.vertices - c, axis=1).max())

    def aabb(self):
        return self.vertices.min(axis=0), self.vertices.max(axis=0)

    def to_dict(self) -> dict:
        lo, hi = self.aabb()
        return {"shape": "mesh", "size": ((hi - lo) / 2).tolist(), "mesh": str(self.path), "scale": self.scale}
