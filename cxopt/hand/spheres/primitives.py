"""Convex primitives of a link's collision geometry, placed in the link's body frame.

A :class:`_Prim` (sphere, capsule, box, cylinder, or the convex hull of a mesh) maps link-frame
points to its local frame by ``(p - t) @ R`` (R 3x3, t shape=(3,) [m]) and gives the signed
distance [m] at points shape=(N, 3) -> (N,), the nearest surface points shape=(N, 3), and surface
samples with outward normals, shape=(N, 3) each (~h [m] apart, edges and rims at ``features``).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import ConvexHull


def _fib_sphere(n: int) -> np.ndarray:
    """n nearly uniform unit vectors, shape=(n, 3)."""
    n = max(int(n), 1)
    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    phi = i * math.pi * (3 - math.sqrt(5))
    r = np.sqrt(np.maximum(0.0, 1 - z * z))
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def _grid(lo: float, hi: float, h: float) -> np.ndarray:
    return np.linspace(lo, hi, max(int(math.ceil((hi - lo) / h)), 1) + 1)


class _Prim:
    """One convex primitive in the link frame: points map to local by ``(p - t) @ R``."""

    kind: str

    def __init__(self, R: np.ndarray, t: np.ndarray):
        self.R = np.asarray(R, float)
        self.t = np.asarray(t, float)

    def to_local(self, p):
        return (p - self.t) @ self.R

    def to_link(self, pl, nl=None):
        p = pl @ self.R.T + self.t
        return p if nl is None else (p, nl @ self.R.T)

    def sd(self, p):
        return self.sd_local(self.to_local(p))

    def project(self, p):
        """Nearest surface points (link frame) of points near the surface, shape=(N, 3)."""
        return self.to_link(self.project_local(self.to_local(p)))

    def project_local(self, pl):
        return pl

    def surface(self, h: float, features: float | None = None):
        """Surface points and outward normals in the link frame (spacing ~h; edges/rims at
        ``features`` spacing), shape=(N, 3) each."""
        pl, nl = self.surface_local(h, features or h)
        return self.to_link(pl, nl)

    def key(self):
        return (self.kind, tuple(np.round(self.params(), 12)), tuple(np.round(self.R, 12).ravel()),
                tuple(np.round(self.t, 12)))


class _Sphere(_Prim):
    kind = "sphere"

    def __init__(self, R, t, r):
        super().__init__(R, t)
        self.r = float(r)

    def params(self):
        return [self.r]

    def sd_local(self, pl):
        return np.linalg.norm(pl, axis=1) - self.r

    def surface_local(self, h, features):
        n = _fib_sphere(math.ceil(4 * math.pi * self.r ** 2 / h ** 2) + 8)
        return n * self.r, n

    def project_local(self, pl):
        return self.r * pl / np.maximum(np.linalg.norm(pl, axis=1, keepdims=True), 1e-15)


class _Axial(_Prim):
    """A primitive of radius ``r`` [m] and half-length ``half`` [m] along its local z."""

    def __init__(self, R, t, r, half):
        super().__init__(R, t)
        self.r, self.half = float(r), float(half)

    def params(self):
        return [self.r, self.half]


class _Capsule(_Axial):
    kind = "capsule"

    def sd_local(self, pl):
        z = np.clip(pl[:, 2], -self.half, self.half)
        return np.linalg.norm(pl - np.stack([0 * z, 0 * z, z], axis=1), axis=1) - self.r

    def project_local(self, pl):
        z = np.clip(pl[:, 2], -self.half, self.half)
        a = np.stack([0 * z, 0 * z, z], axis=1)
        q = pl - a
        return a + self.r * q / np.maximum(np.linalg.norm(q, axis=1, keepdims=True), 1e-15)

    def surface_local(self, h, features):
        r, L = self.r, self.half
        zs = _grid(-L, L, h)
        nth = max(int(math.ceil(2 * math.pi * r / h)), 8)
        th = np.arange(nth) * 2 * math.pi / nth
        Z, T = np.meshgrid(zs, th)
        nrm = np.stack([np.cos(T).ravel(), np.sin(T).ravel(), 0 * T.ravel()], axis=1)
        pts = nrm * r + np.stack([0 * Z.ravel(), 0 * Z.ravel(), Z.ravel()], axis=1)
        u = _fib_sphere(math.ceil(4 * math.pi * r * r / h ** 2) + 8)
        top, bot = u[u[:, 2] >= 0], u[u[:, 2] <= 0]
        pts = np.vstack([pts, top * r + [0, 0, L], bot * r - [0, 0, L]])
        return pts, np.vstack([nrm, top, bot])


class _Box(_Prim):
    kind = "box"

    def __init__(self, R, t, half):
        super().__init__(R, t)
        self.half = np.asarray(half, float)

    def params(self):
        return list(self.half)

    def sd_local(self, pl):
        q = np.abs(pl) - self.half
        return np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(axis=1), 0)

    def project_local(self, pl):
        out = np.clip(pl, -self.half, self.half)
        inside = np.all(np.abs(pl) <= self.half, axis=1)
        if inside.any():
            q = pl[inside]
            ax = np.argmax(np.abs(q) - self.half, axis=1)
            rows = np.arange(len(q))
            q[rows, ax] = np.where(q[rows, ax] >= 0, 1.0, -1.0) * self.half[ax]
            out[inside] = q
        return out

    def surface_local(self, h, features):
        pts, nrm = [], []
        a = self.half
        for ax in range(3):
            u, v = [i for i in range(3) if i != ax]
            U, V = np.meshgrid(_grid(-a[u], a[u], h), _grid(-a[v], a[v], h))
            for s in (-1.0, 1.0):
                p = np.zeros((U.size, 3))
                p[:, u], p[:, v], p[:, ax] = U.ravel(), V.ravel(), s * a[ax]
                n = np.zeros_like(p)
                n[:, ax] = s
                pts.append(p)
                nrm.append(n)
            # the 4 edges parallel to `ax`, finely (the union's uncovered maxima sit on edges)
            w = _grid(-a[ax], a[ax], features)
            for su in (-1.0, 1.0):
                for sv in (-1.0, 1.0):
                    p = np.zeros((w.size, 3))
                    p[:, ax], p[:, u], p[:, v] = w, su * a[u], sv * a[v]
                    n = np.zeros_like(p)
                    n[:, u] = su
                    pts.append(p)
                    nrm.append(n)
        return np.vstack(pts), np.vstack(nrm)


class _Cylinder(_Axial):
    kind = "cylinder"

    def sd_local(self, pl):
        d = np.stack([np.linalg.norm(pl[:, :2], axis=1) - self.r, np.abs(pl[:, 2]) - self.half], axis=1)
        return np.linalg.norm(np.maximum(d, 0), axis=1) + np.minimum(d.max(axis=1), 0)

    def project_local(self, pl):
        rho = np.linalg.norm(pl[:, :2], axis=1)
        u = pl[:, :2] / np.maximum(rho, 1e-15)[:, None]
        z = pl[:, 2]
        inside = (rho <= self.r) & (np.abs(z) <= self.half)
        radial = inside & (self.r - rho <= self.half - np.abs(z))
        rho2 = np.where(radial, self.r, np.minimum(rho, self.r))
        z2 = np.where(inside & ~radial, np.sign(z + 1e-300) * self.half, np.clip(z, -self.half, self.half))
        return np.column_stack([u * rho2[:, None], z2])

    def surface_local(self, h, features):
        r, L = self.r, self.half
        nth = max(int(math.ceil(2 * math.pi * r / h)), 8)
        th = np.arange(nth) * 2 * math.pi / nth
        Z, T = np.meshgrid(_grid(-L, L, h), th)
        side_n = np.stack([np.cos(T).ravel(), np.sin(T).ravel(), 0 * T.ravel()], axis=1)
        side = side_n * r + np.stack([0 * Z.ravel(), 0 * Z.ravel(), Z.ravel()], axis=1)
        pts, nrm = [side], [side_n]
        for rho in _grid(0, r, h):
            m = max(int(math.ceil(2 * math.pi * rho / h)), 1)
            a = np.arange(m) * 2 * math.pi / m
            for s in (-1.0, 1.0):
                pts.append(np.stack([rho * np.cos(a), rho * np.sin(a), s * L + 0 * a], axis=1))
                nrm.append(np.tile([0.0, 0.0, s], (m, 1)))
        m = max(int(math.ceil(2 * math.pi * r / features)), 8)
        a = np.arange(m) * 2 * math.pi / m
        for s in (-1.0, 1.0):
            pts.append(np.stack([r * np.cos(a), r * np.sin(a), s * L + 0 * a], axis=1))
            nrm.append(np.tile([0.0, 0.0, s], (m, 1)))
        return np.vstack(pts), np.vstack(nrm)


class _Hull(_Prim):
    """A mesh, approximated by the convex hull of its vertices (conservative for a non-convex mesh)."""

    kind = "hull"

    def __init__(self, R, t, vertices):
        super().__init__(R, t)
        hull = ConvexHull(np.asarray(vertices, float))
        self.vertices = hull.points[hull.vertices]
        self.eq = hull.equations  # n·p + d <= 0 inside, unit n
        self.tris = hull.points[hull.simplices]  # (m, 3, 3)
        self._coal = None

    def params(self):
        return list(np.round(self.vertices, 9).ravel())

    def sd_local(self, pl):
        plane = pl @ self.eq[:, :3].T + self.eq[:, 3]
        sd = plane.max(axis=1)
        out = np.nonzero(sd > 0)[0]
        if len(out):
            sd[out] = self._exact_outside(pl[out])
        return sd

    def _exact_outside(self, pl):
        import coal

        if self._coal is None:
            self._coal = coal.Convex.convexHull(_vec3s(self.vertices), False, None)
        probe, req, ident = coal.Sphere(1e-12), coal.DistanceRequest(), coal.Transform3s()
        out = np.empty(len(pl))
        for i, p in enumerate(pl):
            res = coal.DistanceResult()
            out[i] = coal.distance(self._coal, ident, probe, coal.Transform3s(np.eye(3), p), req, res)
        return out

    def surface_local(self, h, features):
        rng = np.random.default_rng(0)
        pts, nrm = [], []
        for tri, eq in zip(self.tris, self.eq):
            area = 0.5 * np.linalg.norm(np.cross(tri[1] - tri[0], tri[2] - tri[0]))
            n = max(int(math.ceil(2 * area / h ** 2)), 1)
            uv = rng.random((n, 2))
            flip = uv.sum(axis=1) > 1
            uv[flip] = 1 - uv[flip]
            p = tri[0] + uv[:, :1] * (tri[1] - tri[0]) + uv[:, 1:] * (tri[2] - tri[0])
            for a, b in ((0, 1), (1, 2), (2, 0)):
                w = np.linspace(0, 1, max(int(math.ceil(np.linalg.norm(tri[b] - tri[a]) / features)), 1) + 1)
                p = np.vstack([p, tri[a] + w[:, None] * (tri[b] - tri[a])])
            pts.append(p)
            nrm.append(np.tile(eq[:3], (len(p), 1)))
        return np.vstack(pts), np.vstack(nrm)


def _vec3s(points):
    import coal

    v = coal.StdVec_Vec3s()
    for p in np.asarray(points, float):
        v.append(p)
    return v
