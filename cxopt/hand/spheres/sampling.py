"""Sampling of unions of primitives and of spheres, and the two-sided error of a sphere set.

Signed distances [m] of a union of primitives and of a union of spheres (centres shape=(k, 3),
radii shape=(k,) [m]) at points shape=(N, 3) -> (N,); surface samples of both unions (~h [m]
apart, shape=(N, 3)); re-sampling around the worst samples (:func:`_refine`); and
:func:`_errors`, ``(outside, uncovered)`` [m] of spheres against the union of primitives.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from scipy.spatial import cKDTree

from .primitives import _fib_sphere, _Prim

_TOL = 1e-9


def _spheres_sd(p: np.ndarray, centers: np.ndarray, radii: np.ndarray, k: int = 8) -> np.ndarray:
    """min_j |p - c_j| - r_j for points ``p`` shape=(N, 3) (exact; KD-trees per radius class)."""
    p = np.asarray(p, float).reshape(-1, 3)
    best = np.full(len(p), np.inf)
    if len(radii) == 0 or len(p) == 0:
        return best
    order = np.argsort(radii)
    r_sorted = radii[order]
    # radius classes within a factor 1.5, so the KD-tree bound below is tight
    cuts = [0]
    for i in range(1, len(r_sorted)):
        if r_sorted[i] > 1.5 * r_sorted[cuts[-1]] + 1e-12:
            cuts.append(i)
    cuts.append(len(r_sorted))
    for a, b in zip(cuts[:-1], cuts[1:]):
        idx_g = order[a:b]
        c, r = centers[idx_g], radii[idx_g]
        if len(r) <= k:
            d = np.min(np.linalg.norm(p[:, None, :] - c[None], axis=2) - r[None], axis=1)
            best = np.minimum(best, d)
            continue
        dist, idx = cKDTree(c).query(p, k=k)
        g = (dist - r[idx]).min(axis=1)
        # a sphere beyond the k nearest centres wins only if its centre is nearer than g + r_max
        unsure = np.nonzero((dist[:, -1] - r.max() < g) & (dist[:, -1] - r.max() < best))[0]
        for i0 in range(0, len(unsure), 20000):
            sel = unsure[i0:i0 + 20000]
            g[sel] = np.min(np.linalg.norm(p[sel, None, :] - c[None], axis=2) - r[None], axis=1)
        best = np.minimum(best, g)
    return best


def _union_sd(prims: Sequence[_Prim], p: np.ndarray) -> np.ndarray:
    """min_i sd_i: exact outside the union; inside, minus the depth in the deepest primitive."""
    return np.min([pr.sd(p) for pr in prims], axis=0)


def _exposed(prims: Sequence[_Prim], p: np.ndarray, i: int) -> np.ndarray:
    """Mask of points of primitive ``i``'s surface that are not inside another primitive."""
    keep = np.ones(len(p), bool)
    for j, other in enumerate(prims):
        if j != i:
            keep &= other.sd(p) >= -_TOL
    return keep


def _union_surface(prims: Sequence[_Prim], h: float, features: float | None = None, with_source: bool = False):
    """Points and outward normals on the surface of the union of ``prims`` (samples of each
    primitive that are not inside another one); with ``with_source`` also each point's primitive."""
    pts, nrm, src = [], [], []
    for i, pr in enumerate(prims):
        p, n = pr.surface(h, features)
        keep = _exposed(prims, p, i)
        pts.append(p[keep])
        nrm.append(n[keep])
        src.append(np.full(int(keep.sum()), i))
    out = np.vstack(pts), np.vstack(nrm)
    return (*out, np.concatenate(src)) if with_source else out


def _spheres_surface(centers: np.ndarray, radii: np.ndarray, h: float, n_max: int = 3000) -> np.ndarray:
    """Points on the surface of a union of spheres, shape=(N, 3): ~h apart, at most ``n_max`` per
    sphere (the shape's distance varies quadratically near its maximum on a sphere, so a coarser
    sampling of big spheres loses < 0.05 mm)."""
    pts = []
    if len(radii) == 0:
        return np.zeros((0, 3))
    tree = cKDTree(centers)
    rmax = radii.max()
    for k, (c, r) in enumerate(zip(centers, radii)):
        n = int(np.clip(4 * math.pi * r * r / h ** 2, 200, n_max))
        p = c + r * _fib_sphere(n)
        others = [j for j in tree.query_ball_point(c, r + rmax) if j != k]
        if others:
            p = p[_spheres_sd(p, centers[others], radii[others]) >= -_TOL]
        pts.append(p)
    return np.vstack(pts)


def _tangent_offsets(n: np.ndarray, half: float, m: int = 7) -> np.ndarray:
    """Offsets shape=(N, m*m, 3) on an m x m grid of half-width ``half`` in the planes normal to n."""
    a = np.where(np.abs(n[:, :1]) < 0.9, np.array([[1.0, 0, 0]]), np.array([[0, 1.0, 0]]))
    t1 = np.cross(n, a)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(n, t1)
    g = np.linspace(-half, half, m)
    A, B = (x.ravel() for x in np.meshgrid(g, g))
    return A[None, :, None] * t1[:, None, :] + B[None, :, None] * t2[:, None, :]


def _refine(f, pts, nrm, owner, project, h: float, top: int = 48, rounds: int = 3):
    """Samples of a surface refined where f is largest: from samples ``pts`` (~h apart, outward
    normals ``nrm``, each on surface piece ``owner``), re-sample finely around the ``top`` worst
    ones in their tangent planes, projecting with ``project(points, owners) -> (points, valid)``,
    ``rounds`` times with windows shrinking 4x. Returns all points and their f values."""
    val = f(pts)
    if len(pts) == 0:
        return pts, val
    all_p, all_v = [pts], [val]
    for r in range(rounds):
        k = np.argsort(-val)[:top]
        half = h * 0.75 / (4 ** r)
        off = _tangent_offsets(nrm[k], half)
        Q = (pts[k][:, None, :] + off).reshape(-1, 3)
        seed = np.repeat(k, off.shape[1])
        Q, ok = project(Q, owner[seed])
        Q, seed = Q[ok], seed[ok]
        if not len(Q):
            break
        v = f(Q)
        all_p.append(Q)
        all_v.append(v)
        # the best refined point of each seed joins the samples (seeds of the next round)
        order = np.lexsort((-v, seed))
        pick = order[np.unique(seed[order], return_index=True)[1]]
        pts = np.vstack([pts, Q[pick]])
        nrm = np.vstack([nrm, nrm[seed[pick]]])
        owner = np.concatenate([owner, owner[seed[pick]]])
        val = np.concatenate([val, v[pick]])
    return np.vstack(all_p), np.concatenate(all_v)


def _shape_projector(prims):
    def project(q, owner):
        out, ok = q.copy(), np.zeros(len(q), bool)
        for i in np.unique(owner):
            sel = np.nonzero(owner == i)[0]
            out[sel] = prims[i].project(q[sel])
            ok[sel] = _exposed(prims, out[sel], i) if prims[i].kind != "hull" else False
        return out, ok
    return project


def _errors(prims: Sequence[_Prim], centers, radii, h: float) -> tuple[float, float]:
    """(outside, uncovered) [m], sampled at ~h and refined around the worst samples."""
    # outside: union-of-spheres surface vs the shape
    tree = cKDTree(centers)
    rmax = radii.max()
    sp_pts, sp_idx = [], []
    for k, (c, r) in enumerate(zip(centers, radii)):
        n = int(np.clip(4 * math.pi * r * r / h ** 2, 200, 3000))
        sp_pts.append(c + r * _fib_sphere(n))
        sp_idx.append(np.full(n, k))
    sp_pts, sp_idx = np.vstack(sp_pts), np.concatenate(sp_idx)

    def exposed_on_spheres(q, owner):
        keep = np.ones(len(q), bool)
        for k in np.unique(owner):
            sel = np.nonzero(owner == k)[0]
            others = [j for j in tree.query_ball_point(centers[k], radii[k] + rmax) if j != k]
            if others:
                keep[sel] = _spheres_sd(q[sel], centers[others], radii[others]) >= -_TOL
        return keep

    keep = exposed_on_spheres(sp_pts, sp_idx)
    sp_pts, sp_idx = sp_pts[keep], sp_idx[keep]
    sp_nrm = (sp_pts - centers[sp_idx]) / radii[sp_idx, None]

    def proj_spheres(q, owner):
        v = q - centers[owner]
        q = centers[owner] + radii[owner, None] * v / np.linalg.norm(v, axis=1, keepdims=True)
        return q, exposed_on_spheres(q, owner)

    outside = _refine(lambda q: _union_sd(prims, q), sp_pts, sp_nrm, sp_idx, proj_spheres, h, top=200)[1].max()

    # uncovered: shape surface vs the union of spheres
    pts, nrm, src = _union_surface(prims, h, h / 2, with_source=True)

    uncovered = _refine(lambda q: _spheres_sd(q, centers, radii), pts, nrm, src, _shape_projector(prims), h,
                        top=200)[1].max()
    return max(float(outside), 0.0), max(float(uncovered), 0.0)

