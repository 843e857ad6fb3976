"""How deep a convex hand link sits in a non-convex mesh payload, on exact geometry.

coal's distance between a convex shape and a triangle mesh (a BVH of triangles, a surface)
reports, when they overlap, the depth of the convex shape into the *triangle* it crosses: not
into the solid, and with a direction that can lie almost in the surface (a box edge through one
triangle: depth 0.10 mm and a normal 76° off the surface for a link 0.55 mm inside). This module
measures the depth into the solid instead:

* directions out of the mesh: the outward normal at the nearest surface point of coal's witness
  point on the link and of the link's deepest sampled surface point (sampled on a grid of its
  faces; a sphere by its centre), and coal's own direction;
* along each, the least translation of the link after which coal finds no overlap (bisection on
  ``coal.collide``, to 10⁻⁹ m); the depth is the least of these, an upper bound on the true
  penetration depth (the least translation in *any* direction), so the verifier's
  "penetration ≤ 1 mm" never holds on a smaller number than the truth; its direction is the
  contact normal, and the touching points after that translation are the contact points.

A link wholly inside the mesh (no triangle crossed, coal's distance positive) is found by the
sign of the mesh's signed distance at coal's witness point, and measured the same way.
"""

from __future__ import annotations

import coal
import numpy as np

TOLERANCE = 1e-9    # [m] bisection tolerance of a depth
REACH = 0.2         # [m] farthest translation tried (a link deeper than this is reported that deep)


def surface_samples(geometry, k: int = 7) -> np.ndarray:
    """Points on the surface of a hand link's coal geometry in its own frame, shape=(n, 3) [m]:
    a k×k grid on each box face, k rings of 2k points on a cylinder or capsule (with its caps),
    the vertices of a convex hull; empty for a sphere (measured by its centre)."""
    s = np.linspace(-1.0, 1.0, k)
    if isinstance(geometry, coal.Box):
        h = np.asarray(geometry.halfSide, float)
        a, b = (g.ravel() for g in np.meshgrid(s, s))
        faces = []
        for ax in range(3):
            u, v = [i for i in range(3) if i != ax]
            for sign in (-1.0, 1.0):
                P = np.zeros((len(a), 3))
                P[:, ax], P[:, u], P[:, v] = sign, a, b
                faces.append(P * h)
        return np.vstack(faces)
    if isinstance(geometry, (coal.Cylinder, coal.Capsule)):
        r, hl = float(geometry.radius), float(geometry.halfLength)
        phi = np.linspace(0.0, 2 * np.pi, 2 * k, endpoint=False)
        ring = np.stack([r * np.cos(phi), r * np.sin(phi)], axis=1)
        side = [np.column_stack([ring, np.full(len(phi), z)]) for z in hl * s]
        caps = [np.column_stack([f * ring, np.full(len(phi), z)]) for z in (-hl, hl) for f in np.linspace(0, 1, k)]
        if isinstance(geometry, coal.Capsule):       # hemispheres instead of flat caps
            caps = []
            for z0, sgn in ((-hl, -1.0), (hl, 1.0)):
                for t in np.linspace(0.0, np.pi / 2, k):
                    caps.append(np.column_stack([np.cos(t) * ring, np.full(len(phi), z0 + sgn * r * np.sin(t))]))
        return np.vstack(side + caps)
    if isinstance(geometry, coal.ConvexBase):
        return np.array([np.asarray(p, float) for p in geometry.points()])
    return np.zeros((0, 3))


def mesh_penetration(mesh, geometry, T: coal.Transform3s, hint_point: np.ndarray, hint_normal: np.ndarray
                     ) -> tuple[float, np.ndarray, np.ndarray, np.ndarray] | None:
    """Depth [m] of hand geometry ``geometry`` at ``T`` (its placement in the mesh's frame) into
    ``mesh`` (a :class:`~cxopt.geometry.mesh.TriangleMesh`), with the contact point on the mesh,
    the link's point and the mesh's outward normal (all in the mesh's frame, shape=(3,)); None
    when they do not overlap. ``hint_point``: coal's witness point on the link; ``hint_normal``:
    coal's direction, mesh outward (both in the mesh's frame)."""
    bvh = mesh._bvh_model()
    identity = coal.Transform3s()
    R, t = np.asarray(T.getRotation()), np.asarray(T.getTranslation())

    request = coal.CollisionRequest()
    request.gjk_tolerance = 1e-10          # coal's 1e-6 default reads a 1 µm gap as an overlap

    def overlaps(shift) -> bool:
        res = coal.CollisionResult()
        return coal.collide(geometry, coal.Transform3s(R, t + shift), bvh, identity, request, res) > 0

    probes = [np.asarray(hint_point, float)]
    if isinstance(geometry, coal.Sphere):
        probes.append(t)
    samples = surface_samples(geometry)
    if len(samples):
        probes.append(samples @ R.T + t)
    P = np.vstack(probes)
    d, n = mesh.sd_normal(P)
    if not overlaps(np.zeros(3)) and not (d < 0).any():   # apart, or wholly inside (a probe is)
        return None
    anchor = P[int(np.argmin(d))]             # the deepest probe: out of the solid once the link is

    def bad(shift) -> bool:
        return overlaps(shift) or float(mesh.sd(anchor + shift)[0]) < 0.0

    directions = [n[0], n[int(np.argmin(d))], np.asarray(hint_normal, float)]
    best, best_u = np.inf, None
    for u in directions:
        norm = np.linalg.norm(u)
        if not np.isfinite(norm) or norm < 1e-12:
            continue
        u = u / norm
        lo, hi = 0.0, max(1e-4, 2.0 * float(-d.min()))
        while bad(hi * u) and hi < REACH:
            lo, hi = hi, 2.0 * hi
        if hi >= REACH or lo >= best:
            continue
        while hi - lo > TOLERANCE:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if bad(mid * u) else (lo, mid)
        if hi < best:
            best, best_u = hi, u
    if best_u is None:
        return REACH, t, t, n[0]             # deeper than REACH: reported that deep (verification fails)
    res = coal.DistanceResult()
    coal.distance(geometry, coal.Transform3s(R, t + best * best_u), bvh, identity, coal.DistanceRequest(), res)
    on_mesh = np.asarray(res.getNearestPoint2(), float)
    on_link = np.asarray(res.getNearestPoint1(), float) - best * best_u
    return float(best), on_mesh, on_link, best_u


__all__ = ["mesh_penetration", "surface_samples"]
