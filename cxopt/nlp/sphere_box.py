"""A self-collision row of spheres against a box, as a call of one shared function.

Written out term by term, the Allegro's 103 sphere–box rows are ~1100 copies of the same
arithmetic with other constants, ~670 kB of machine code that every evaluation streams through:
the rows cost four times per instruction what the rest of the programme does. Here each row is
one call node (CasADi's ``never_inline``) of a function of its size class K: the code is one
body per K, run again and again from cache; the constants (sphere centres, radii, the box's half
extents) are its arguments. A row with k < K spheres is padded with spheres of radius −1 m,
whose terms are exp(−1 m/τ) = 0 in the soft minimum: the value and its weights are those of the
k spheres. The function also returns the row's wrench (:mod:`cxopt.nlp.twists`), from which the
row's gradient follows.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from . import twists
from .smoothmath import box_distance_gradient

_SIZES = (2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64, 96, 128)
_PAD_RADIUS = -1.0      # [m]: a padded term's gap ≥ ~1 m, its soft-min weight exactly 0
_FUNCTIONS: dict[tuple[int, float], ca.Function] = {}


def padded_size(k: int) -> int:
    """The size class of a row of ``k`` spheres: the least of 2, 3, 4, 6, 8, 12, … that is ≥ k."""
    size = _SIZES[0]
    for size in _SIZES:
        if size >= k:
            return size
    while size < k:
        size = size * 3 // 2
    return size


def sphere_box_function(K: int, tau: float) -> ca.Function:
    """``(R (3,3), t (3), S (3,K), r (K), h (3)) -> (value, N (3), M (3))``, cached per (K, τ):
    the soft minimum (temperature ``tau`` [m]) over k of sd_box(R s_k + t) − r_k, the box's
    half extents h [m] at the origin of its frame, the spheres' centres S in their link's frame
    placed at (R, t) in the box's; and the wrench N = Σ w_k n_k, M = Σ w_k p_k × n_k in the box's
    frame (w the soft minimum's weights, n_k the gradient at p_k = R s_k + t)."""
    key = (K, float(tau))
    if key not in _FUNCTIONS:
        R, t, S, r, h = (ca.SX.sym("R", 3, 3), ca.SX.sym("t", 3), ca.SX.sym("S", 3, K), ca.SX.sym("r", K),
                         ca.SX.sym("h", 3))
        P = ca.mtimes(R, S) + ca.repmat(t, 1, K)
        gaps, normals = [], []
        for k in range(K):
            sd, n = box_distance_gradient(P[:, k], h)
            gaps.append(sd - r[k])
            normals.append(n)
        v = ca.vertcat(*gaps)
        m = ca.mmin(v)
        e = ca.exp((v - m) * (-1.0 / tau))
        total = ca.sum1(e)
        N, M = twists.wrench(P, ca.horzcat(*normals), e / total)
        _FUNCTIONS[key] = ca.Function(f"sphere_box_{K}", [R, t, S, r, h], [m - tau * ca.log(total), N, M],
                                      ["R", "t", "S", "r", "h"], ["value", "N", "M"], {"never_inline": True})
    return _FUNCTIONS[key]


def sphere_box_row(sym, a: str, b: str, keep: np.ndarray):
    """(value [m], N shape=(3,1), M shape=(3,1) in the root frame) of the row "spheres ``keep``
    of link ``a`` against link ``b``'s one box primitive" (τ = ``sym.tau``)."""
    prim = sym.primitives[b][0]
    Rb, tb = sym.primitive_placement(b, 0)
    Ra, ta = sym.link_placement(a)
    K = padded_size(len(keep))
    S, r = np.zeros((3, K)), np.full(K, _PAD_RADIUS)
    S[:, :len(keep)] = sym.spheres[a].centers[keep].T
    r[:len(keep)] = sym.radii(a)[keep]
    value, N, M = sphere_box_function(K, sym.tau)(ca.mtimes(Rb.T, Ra), ca.mtimes(Rb.T, ta - tb), ca.DM(S),
                                                   ca.DM(r), ca.DM(np.asarray(prim.shape.half_extents, float)))
    N = ca.mtimes(Rb, N)
    return value, N, ca.mtimes(Rb, M) + ca.cross(tb, N)


def is_box(sym, link: str) -> bool:
    """The link's exact shape is one box (:func:`sphere_box_row` applies)."""
    prims = sym.primitives.get(link) or []
    return len(prims) == 1 and getattr(prims[0].shape, "kind", "") == "box"
