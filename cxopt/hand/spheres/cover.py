"""Construction of a sphere set covering a union of primitives (see :mod:`cxopt.hand.spheres`).

Spheres stay spheres, capsules become lines of equal spheres, everything else is covered greedily
from candidate centres on inward normals, then pruned and patched on a denser check sampling.
Output: centres shape=(k, 3) [m] in the link frame, radii shape=(k,) [m].
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from .primitives import _Capsule, _Prim
from .sampling import _refine, _shape_projector, _spheres_sd, _union_sd, _union_surface


def _capsule_line(r: float, L: float, n: int, t: float, e_out: float):
    """(feasible, R, inset) for n spheres on a capsule segment of length L, uncovered target t:
    R = r + min(t, e_out), end spheres inset by min(o + t, L/2), dips between spheres <= t."""
    o = min(t, e_out)
    R = r + o
    inset = min(o + t, L / 2)
    if n == 1:
        return r + L / 2 - R <= t + 1e-15, R, L / 2
    s = (L - 2 * inset) / (n - 1)
    return math.sqrt(r * r + s * s / 4) - R <= t + 1e-15, R, inset


def _capsule_spheres(c: _Capsule, e_out: float, e_unc: float):
    """The fewest spheres on the capsule's segment that meet the targets: radius R = r + o
    (o <= e_out outside), end spheres inset by up to o + e_unc from the segment ends (the cap's
    apex is then r + inset - R from them), equal spacing s with dips sqrt(r² + s²/4) - R;
    then the smallest uncovered target t <= e_unc that still works with that count (balanced)."""
    r, L = c.r, 2 * c.half
    n = 1
    while not _capsule_line(r, L, n, e_unc, e_out)[0]:
        n += 1
    lo, hi = 0.0, e_unc
    for _ in range(50):
        mid = (lo + hi) / 2
        lo, hi = (lo, mid) if _capsule_line(r, L, n, mid, e_out)[0] else (mid, hi)
    _, R, inset = _capsule_line(r, L, n, hi, e_out)
    z = np.linspace(-c.half + inset, c.half - inset, n) if n > 1 else np.zeros(1)
    return c.to_link(np.stack([0 * z, 0 * z, z], axis=1)), np.full(n, R)


def _candidates(prims, e_out, h_c, E):
    """Candidate centres (inward from surface points) with their largest admissible radius."""
    p, n = _union_surface(prims, h_c)
    ext = np.ptp(p, axis=0).max()
    ts = np.linspace(0, ext / 2 + h_c, 48)[1:]
    depth = np.stack([-_union_sd(prims, p - n * t) for t in ts], axis=1)  # (N, T)
    best = np.argmax(depth, axis=1)
    levels = [0.5 * E, E, 1.5 * E, 2 * E, 3 * E, 4.5 * E, 7 * E, 10 * E, 15 * E]
    cands = [p - n * ts[best][:, None]]
    for lv in levels:
        ok = ts[best] > lv
        cands.append(p[ok] - n[ok] * lv)
    c = np.vstack(cands)
    c = np.unique(np.round(c / (h_c / 4)), axis=0) * (h_c / 4)
    d = -_union_sd(prims, c)
    keep = d > 0
    return c[keep], d[keep] + e_out


def _greedy(samples, centers0, radii0, cand_c, cand_r, reach_extra, pivot_order):
    """Add candidates to the spheres (centers0, radii0) until every sample is within
    ``reach_extra`` of the union; pivots (the next uncovered sample to cover) in ``pivot_order``."""
    covered = np.zeros(len(samples), bool)
    if len(radii0):
        covered |= _spheres_sd(samples, centers0, radii0) <= reach_extra
    chosen = []
    cand_tree = cKDTree(cand_c)
    rmax = cand_r.max() + reach_extra
    order = pivot_order
    pos = 0
    while True:
        while pos < len(order) and covered[order[pos]]:
            pos += 1
        if pos >= len(order):
            break
        piv = samples[order[pos]]
        near = np.array(cand_tree.query_ball_point(piv, rmax), dtype=int)
        if len(near):
            near = near[np.linalg.norm(cand_c[near] - piv, axis=1) <= cand_r[near] + reach_extra]
        if not len(near):  # nothing reaches it: give up on this sample (reported by the check)
            covered[order[pos]] = True
            continue
        unc = np.nonzero(~covered)[0]
        tree = cKDTree(samples[unc])
        counts = tree.query_ball_point(cand_c[near], cand_r[near] + reach_extra, return_length=True)
        # prefer the largest coverage; among ties the bigger sphere
        k = near[np.lexsort((-cand_r[near], -np.asarray(counts)))[0]]
        chosen.append(k)
        hit = tree.query_ball_point(cand_c[k], cand_r[k] + reach_extra)
        covered[unc[hit]] = True
        covered[order[pos]] = True
    return np.vstack([centers0, cand_c[chosen]]) if chosen else centers0, \
        np.concatenate([radii0, cand_r[chosen]])


def _prune(samples, centers, radii, n_fixed, reach_extra):
    """Drop non-fixed spheres whose samples are all covered by others (least useful first)."""
    if len(radii) <= n_fixed:
        return centers, radii
    tree = cKDTree(samples)
    hits = [np.asarray(h, dtype=int) for h in tree.query_ball_point(centers, radii + reach_extra)]
    count = np.zeros(len(samples), int)
    for h in hits:
        count[h] += 1
    alive = np.ones(len(radii), bool)
    for k in np.argsort([len(h) for h in hits], kind="stable"):
        if k < n_fixed:
            continue
        if np.all(count[hits[k]] >= 2):
            alive[k] = False
            count[hits[k]] -= 1
    return centers[alive], radii[alive]


def _cover(prims: list[_Prim], e_out: float, e_unc: float):
    """Centres shape=(k, 3) and radii shape=(k,) covering the union of ``prims``."""
    fixed_c, fixed_r, rest = [], [], []
    for pr in prims:
        if pr.kind == "sphere":
            fixed_c.append(pr.t[None])
            fixed_r.append([pr.r])
        elif pr.kind == "capsule":
            c, r = _capsule_spheres(pr, e_out, e_unc)
            fixed_c.append(c)
            fixed_r.append(r)
        else:
            rest.append(pr)
    fc = np.vstack(fixed_c) if fixed_c else np.zeros((0, 3))
    fr = np.concatenate(fixed_r) if fixed_r else np.zeros(0)
    if not rest:
        return fc, fr
    E = e_out + e_unc
    h_f = min(E / 12, 5e-4)            # edge sampling [m]
    reach = e_unc - 0.025 * E          # coverage target: 2.5 % below the bound, for sampling slack
    h_s = max(E / 4, 2 * h_f)          # construction (and check) sampling of faces
    h_c = max(E / 2, h_s)              # candidate seeds
    samples, _ = _union_surface(prims, h_s, h_f)
    samples = samples[np.unique(np.round(samples / 1e-7), axis=0, return_index=True)[1]]
    cand_c, cand_r = _candidates(prims, e_out, h_c, E)
    center = samples.mean(axis=0)
    centers, radii = fc, fr
    check, check_n, check_src = _union_surface(prims, h_s, h_f, with_source=True)
    project = _shape_projector(prims)
    for _ in range(8):
        order = np.argsort(-np.linalg.norm(samples - center, axis=1), kind="stable")
        centers, radii = _greedy(samples, centers, radii, cand_c, cand_r, reach, order)
        centers, radii = _prune(samples, centers, radii, len(fr), reach)
        pts, val = _refine(lambda q: _spheres_sd(q, centers, radii), check, check_n, check_src, project,
                           h_s, top=600)
        bad = val > reach + 1e-12
        if not bad.any():
            break
        samples = np.vstack([samples, pts[bad]])
    return centers, radii
