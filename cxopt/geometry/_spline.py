"""A tensor cubic B-spline evaluated with all its partial derivatives up to third order (numpy).

The mesh's smooth distance is one spline (:class:`~cxopt.geometry.mesh.TriangleMesh`); CasADi's
``Function.bspline`` evaluates it inside expressions, but its second and third derivatives
there go through generic call-node AD, one derivative function call per direction and point.
This evaluates the value and every partial derivative of order ≤ 3 at many points at once, so
the NLP can take them as data at the current iterate (:mod:`cxopt.nlp.taps`).

Per axis the B-spline basis is converted once to cubic polynomials per knot interval; a point
then costs an interval lookup, four polynomial evaluations per axis and order, and a contraction
with its 4×4×4 coefficient block.
"""

from __future__ import annotations

import itertools

import numpy as np

# partial derivative orders (a, b, c), a + b + c ≤ 3, in the order of :meth:`TensorSpline.derivatives`:
# value; x, y, z; xx, xy, xz, yy, yz, zz; xxx, xxy, xxz, xyy, xyz, xzz, yyy, yyz, yzz, zzz
ORDERS = [(0, 0, 0)] + [o for n in (1, 2, 3) for o in sorted(
    {tuple(sum(1 for i in combo if i == ax) for ax in range(3))
     for combo in itertools.combinations_with_replacement(range(3), n)}, reverse=True)]


class TensorSpline:
    """Cubic tensor B-spline: knots ``t[i]`` (len n_i + 4) and coefficients ``c``, shape=(n0, n1, n2)."""

    def __init__(self, knots, coefficients):
        self.t = [np.asarray(k, float) for k in knots]
        self.c = np.asarray(coefficients, float)
        self.n = self.c.shape
        # per axis: polynomial coefficients of the 4 basis functions alive on each interval,
        # shape=(n_intervals, 4 basis, 4 powers) in u = x − t[i]
        self._poly = [_interval_polynomials(t, n) for t, n in zip(self.t, self.n)]

    def derivatives(self, points: np.ndarray) -> np.ndarray:
        """Value and partial derivatives (:data:`ORDERS`) at ``points``, shape=(K, 3) -> shape=(K, 20)."""
        P = np.atleast_2d(np.asarray(points, float))
        K = len(P)
        idx, basis = [], []
        for ax in range(3):
            t, n = self.t[ax], self.n[ax]
            i = np.clip(np.searchsorted(t, P[:, ax], side="right") - 1, 3, n - 1)
            u = P[:, ax] - t[i]
            one, zero = np.ones(K), np.zeros(K)
            # d^r/du^r of (1, u, u², u³), r = 0..3: shape=(K, 4 orders, 4 powers)
            d = np.stack([np.stack([one, u, u * u, u * u * u], axis=1),
                          np.stack([zero, one, 2 * u, 3 * u * u], axis=1),
                          np.stack([zero, zero, 2 * one, 6 * u], axis=1),
                          np.stack([zero, zero, zero, 6 * one], axis=1)], axis=1)
            coef = self._poly[ax][i - 3]                                          # (K, 4 basis, 4 powers)
            basis.append(np.matmul(d, coef.transpose(0, 2, 1)))                   # (K, 4 orders, 4 basis)
            idx.append(i - 3)
        o = np.arange(4)
        block = self.c[(idx[0][:, None, None, None] + o[None, :, None, None]),
                       (idx[1][:, None, None, None] + o[None, None, :, None]),
                       (idx[2][:, None, None, None] + o[None, None, None, :])]      # (K, 4x, 4y, 4z)
        # contract z, then y, then x: T[k, rx, ry, rz] = Σ block · Bx[rx] By[ry] Bz[rz]
        T = np.matmul(block.reshape(K, 16, 4), basis[2].transpose(0, 2, 1))       # (K, 4x·4y, rz)
        T = np.matmul(basis[1], T.reshape(K, 4, 4, 4).transpose(0, 2, 1, 3).reshape(K, 4, 16))  # (K, ry, 4x·rz)
        T = np.matmul(basis[0], T.reshape(K, 4, 4, 4).transpose(0, 2, 1, 3).reshape(K, 4, 16))  # (K, rx, ry·rz)
        T = T.reshape(K, 4, 4, 4)
        return np.stack([T[:, a, b, c] for a, b, c in ORDERS], axis=1)


def _interval_polynomials(t: np.ndarray, n: int) -> np.ndarray:
    """For each interval [t[i], t[i+1]), i = 3 … n−1, the power-basis coefficients of the four
    basis functions B_{i−3} … B_i in u = x − t[i], shape=(n − 3, 4, 4)."""
    from scipy.interpolate import BSpline, PPoly

    out = np.zeros((n - 3, 4, 4))
    for j in range(n):
        e = np.zeros(n)
        e[j] = 1.0
        pp = PPoly.from_spline(BSpline(t, e, 3, extrapolate=False))
        # pp.x == t; pp.c[:, i] holds the cubic on [t[i], t[i+1]) in powers (u³, u², u, 1)
        for i in range(max(3, j), min(n - 1, j + 3) + 1):
            out[i - 3, j - (i - 3)] = pp.c[::-1, i]
    return out
