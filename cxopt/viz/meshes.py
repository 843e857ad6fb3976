"""Triangle meshes of the exact shapes, for drawing: (vertices shape=(n, 3) [m], faces shape=(m, 3)).

Primitives are in their local frame with MuJoCo / URDF / coal conventions (cylinders and
capsules along local z, sizes as radii, half extents and half lengths).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull, QhullError

Mesh = tuple[np.ndarray, np.ndarray]


def _grid_faces(n_rings: int, n_seg: int) -> np.ndarray:
    """Faces of a (n_rings × n_seg) grid closed around the segments."""
    faces = []
    for i in range(n_rings - 1):
        for j in range(n_seg):
            a, b = i * n_seg + j, i * n_seg + (j + 1) % n_seg
            c, d = a + n_seg, b + n_seg
            faces += [(a, b, d), (a, d, c)]
    return np.array(faces, dtype=int)


def ellipsoid(radii, n: int = 16) -> Mesh:
    """An ellipsoid with semi-axes ``radii`` (a sphere if all equal)."""
    theta = np.linspace(0, np.pi, n + 1)[1:-1]
    phi = np.linspace(0, 2 * np.pi, 2 * n, endpoint=False)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    ring = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=-1).reshape(-1, 3)
    V = np.vstack([[0, 0, 1], ring, [0, 0, -1]]) * np.asarray(radii, float)
    ns, nr = 2 * n, len(theta)
    F = [(0, 1 + j, 1 + (j + 1) % ns) for j in range(ns)]
    F += [tuple(f + 1) for f in _grid_faces(nr, ns)]
    last = len(V) - 1
    F += [(last, 1 + (nr - 1) * ns + (j + 1) % ns, 1 + (nr - 1) * ns + j) for j in range(ns)]
    return V, np.array(F, dtype=int)[:, ::-1].copy()


def sphere(radius: float, n: int = 16) -> Mesh:
    return ellipsoid([radius] * 3, n)


def box(half_extents) -> Mesh:
    h = np.asarray(half_extents, float)
    V = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float) * h
    F = np.array([(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
                  (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)], dtype=int)
    return V, F


def cylinder(radius: float, half_length: float, n: int = 24) -> Mesh:
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.stack([radius * np.cos(a), radius * np.sin(a)], axis=1)
    V = np.vstack([np.c_[ring, np.full(n, -half_length)], np.c_[ring, np.full(n, half_length)],
                   [[0, 0, -half_length], [0, 0, half_length]]])
    F = list(_grid_faces(2, n))
    F += [(2 * n, (j + 1) % n, j) for j in range(n)]
    F += [(2 * n + 1, n + j, n + (j + 1) % n) for j in range(n)]
    return V, np.array(F, dtype=int)


def capsule(radius: float, half_length: float, n: int = 16) -> Mesh:
    """A capsule: a sphere of ``radius`` split at its equator, the halves ``half_length`` apart."""
    V, F = sphere(radius, n)
    V = V.copy()
    V[:, 2] += np.where(V[:, 2] >= 0, half_length, -half_length)
    return V, F


def convex_hull(points) -> Mesh:
    """The convex hull of ``points`` shape=(k, 3), outward-oriented."""
    P = np.asarray(points, float)
    try:
        hull = ConvexHull(P)
    except QhullError:
        return P, np.zeros((0, 3), dtype=int)
    F = hull.simplices.copy()
    centre = P[hull.vertices].mean(axis=0)
    n = np.cross(P[F[:, 1]] - P[F[:, 0]], P[F[:, 2]] - P[F[:, 0]])
    flip = np.einsum("ij,ij->i", n, P[F[:, 0]] - centre) < 0
    F[flip] = F[flip][:, ::-1]
    return P, F


def square(centre, normal, half_side: float) -> Mesh:
    """A square patch of a plane, centred at ``centre`` [m] (3,), normal to ``normal`` (3,), with
    half side ``half_side`` [m]; both faces drawn."""
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    u = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    c = np.asarray(centre, float)
    V = np.array([c + half_side * (a * u + b * v) for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
    return V, np.array([(0, 1, 2), (0, 2, 3), (0, 2, 1), (0, 3, 2)], dtype=int)


def transform(mesh: Mesh, R: np.ndarray, t: np.ndarray) -> Mesh:
    """The mesh moved by rotation ``R`` (3, 3) and translation ``t`` [m] (3,)."""
    V, F = mesh
    return np.asarray(V) @ np.asarray(R).T + np.asarray(t), F


def coal_mesh(geometry) -> Mesh | None:
    """A mesh of a coal collision geometry (Pinocchio's collision objects); None if unknown."""
    import coal

    if isinstance(geometry, coal.Box):
        return box(np.asarray(geometry.halfSide))
    if isinstance(geometry, coal.Sphere):
        return sphere(geometry.radius)
    if isinstance(geometry, coal.Capsule):
        return capsule(geometry.radius, geometry.halfLength)
    if isinstance(geometry, coal.Cylinder):
        return cylinder(geometry.radius, geometry.halfLength)
    if isinstance(geometry, coal.Ellipsoid):
        return ellipsoid(np.asarray(geometry.radii))
    if isinstance(geometry, coal.BVHModelBase):
        V = np.asarray(geometry.vertices(), float)
        F = np.array([[geometry.tri_indices(i)[k] for k in range(3)] for i in range(geometry.num_tris)], dtype=int)
        return V, F
    if isinstance(geometry, coal.ConvexBase):
        return convex_hull(np.asarray(geometry.points(), float))
    return None
