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
        # a point's 4×4×4 coefficient block as flat indices: its corner's plus these
        self._flat = np.ascontiguousarray(self.c).ravel()
        o = np.arange(4)
        n1, n2 = self.n[1], self.n[2]
        self._block = (o[:, None, None] * n1 * n2 + o[None, :, None] * n2 + o[None, None, :]).ravel()
        self._orders = tuple(np.array([o[ax] for o in ORDERS]) for ax in range(3))

    def derivatives(self, points: np.ndarray) -> np.ndarray:
        """Value and partial derivatives (:data:`ORDERS`) at ``points``, shape=(K, 3) -> shape=(K, 20)."""
        P = np.atleast_2d(np.asarray(points, float))
        K = len(P)
        basis, corner = [], 0
        d = np.zeros((K, 4, 4))     # d^r/du^r of (1, u, u², u³), r = 0..3: shape=(K, 4 orders, 4 powers)
        d[:, 0, 0], d[:, 1, 1], d[:, 2, 2], d[:, 3, 3] = 1.0, 1.0, 2.0, 6.0
        for ax in range(3):
            t, n = self.t[ax], self.n[ax]
            i = np.clip(np.searchsorted(t, P[:, ax], side="right") - 1, 3, n - 1)
            u = P[:, ax] - t[i]
            d[:, 0, 1], d[:, 0, 2], d[:, 0, 3] = u, u * u, u * u * u
            d[:, 1, 2], d[:, 1, 3] = 2 * u, 3 * u * u
            d[:, 2, 3] = 6 * u
            coef = self._poly[ax][i - 3]                                          # (K, 4 basis, 4 powers)
            basis.append(np.matmul(d, coef.transpose(0, 2, 1)))                   # (K, 4 orders, 4 basis)
            corner = corner * n + (i - 3)
        block = self._flat[corner[:, None] + self._block]                          # (K, 4x·4y·4z)
        # contract z, then y, then x: T[k, rx, ry, rz] = Σ block · Bx[rx] By[ry] Bz[rz]
        T = np.matmul(block.reshape(K, 16, 4), basis[2].transpose(0, 2, 1))       # (K, 4x·4y, rz)
        T = np.matmul(basis[1], T.reshape(K, 4, 4, 4).transpose(0, 2, 1, 3).reshape(K, 4, 16))  # (K, ry, 4x·rz)
        T = np.matmul(basis[0], T.reshape(K, 4, 4, 4).transpose(0, 2, 1, 3).reshape(K, 4, 16))  # (K, rx, ry·rz)
        a, b, c = self._orders
        return T.reshape(K, 4, 4, 4)[:, a, b, c]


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
