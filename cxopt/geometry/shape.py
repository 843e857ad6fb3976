"""The interface every payload and obstacle shape implements.

A shape lives in its own local frame. Points are given in that frame; callers transform world
points with the shape's pose first (see :mod:`cxopt.geometry.pose`). Signed distances are in
metres, negative inside.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import casadi as ca
import numpy as np


class Shape(ABC):
    """A rigid shape with an exact and a smooth signed distance.

    Subclasses set ``kind`` (the grasp-file name: ``"sphere"``, ``"box"``, ...).
    """

    kind: ClassVar[str]

    @abstractmethod
    def sd(self, p: np.ndarray) -> np.ndarray:
        """Exact signed distance [m] of local points ``p``, shape=(N, 3) -> shape=(N,)."""

    @abstractmethod
    def sd_normal(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Exact signed distance shape=(N,) and outward unit normal shape=(N, 3) at the nearest
        surface point of each local point ``p``, shape=(N, 3)."""

    @abstractmethod
    def smooth_sd(self, p: ca.SX | ca.MX) -> ca.SX | ca.MX:
        """A C¹ (at least) CasADi signed distance of one local point ``p``, shape=(3, 1) -> scalar.

        Equals :meth:`sd` where the exact distance is smooth; elsewhere it deviates by at most
        :attr:`smooth_tolerance` within ``smooth_band`` of the surface.
        """

    @abstractmethod
    def coal_geometry(self):
        """The exact shape as a ``coal.CollisionGeometry`` in the same local frame."""

    @property
    @abstractmethod
    def bounding_radius(self) -> float:
        """Radius [m] of a ball about the local origin that contains the shape."""

    @property
    def center_of_mass(self) -> np.ndarray:
        """Centre of mass [m] shape=(3,) of the shape as a uniform solid, in its local frame:
        the origin for the shapes symmetric about it (sphere, box, cylinder, capsule, ellipsoid)."""
        return np.zeros(3)

    @property
    def center_radius(self) -> float:
        """Radius [m] of a ball about :attr:`center_of_mass` that contains the shape (Q1's
        default torque scale)."""
        return self.bounding_radius

    @abstractmethod
    def to_dict(self) -> dict:
        """Grasp-file fields of the shape: ``shape``, ``size`` (and ``vertices``/``mesh``/``scale``)."""

    def penetration(self, geometry, T, hint_point: np.ndarray, hint_normal: np.ndarray):
        """The depth [m] of a convex hand geometry (coal, placed at ``T`` in this shape's frame)
        in this shape, with the contact point on it, the link's point and the outward normal
        (this shape's frame), for shapes whose coal distance does not measure it (a non-convex
        mesh: :mod:`cxopt.geometry.penetration`): (depth ≥ 0, point shape=(3,) [m], link point
        shape=(3,) [m], unit normal shape=(3,)); None when they do not overlap, and for every
        shape whose coal geometry is convex, where coal's own (EPA) depth is exact. ``hint_point``
        [m] and ``hint_normal``, shape=(3,): coal's witness point on the link and its direction
        (outward), in this shape's frame."""
        return None

    def sd_lower_bound(self, p: np.ndarray) -> np.ndarray | None:
        """A lower bound [m] on :meth:`sd` at local points ``p``, shape=(N, 3) -> shape=(N,),
        cheaper than the exact query, for a broad phase; None where the shape offers none (its
        exact coal query is cheap already)."""
        return None

    # Largest |smooth_sd - sd| [m] within `smooth_band` [m] of the surface (0 where exact).
    smooth_tolerance: float = 0.0
    smooth_band: float = 0.02

    # ------------------------------------------------------------------ concrete helpers
    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        """Local axis-aligned bounding box (lower shape=(3,), upper shape=(3,)) [m]."""
        r = self.bounding_radius
        return np.full(3, -r), np.full(3, r)

    def smooth_sd_function(self) -> ca.Function:
        """Cached SX ``ca.Function`` ``p (3,1) -> smooth_sd`` (for numeric evaluation)."""
        f = self.__dict__.get("_smooth_fn")
        if f is None:
            p = ca.SX.sym("p", 3, 1)
            f = ca.Function(f"smooth_sd_{self.kind}", [p], [self.smooth_sd(p)])
            self.__dict__["_smooth_fn"] = f
        return f

    def smooth_sd_eval(self, p: np.ndarray) -> np.ndarray:
        """:meth:`smooth_sd` evaluated at points ``p``, shape=(N, 3) -> shape=(N,) [m]."""
        p = np.atleast_2d(np.asarray(p, dtype=float))
        if len(p) == 0:
            return np.zeros(0)
        return np.asarray(self.smooth_sd_function().map(len(p))(p.T)).ravel()

    def feature_points(self) -> np.ndarray:
        """Surface points where the smooth distance deviates most (edges, corners), shape=(K, 3)."""
        return np.zeros((0, 3))

    def band_points(self, n: int = 4000, seed: int = 0) -> np.ndarray:
        """Random local points with ``|sd| <= smooth_band``, shape=(~n, 3) [m].

        Half are nearest surface points of uniform samples offset along the normal by
        ``t ~ U(-band, band)`` (so ``|sd| <= |t|``), half uniform samples of the padded AABB kept
        when in the band, plus :meth:`feature_points` offset along their diagonals.
        """
        rng = np.random.default_rng(seed)
        band = self.smooth_band
        lo, hi = self.aabb()
        lo, hi = lo - band, hi + band
        u = rng.uniform(lo, hi, size=(n, 3))
        d, nrm = self.sd_normal(u)
        surf = u - d[:, None] * nrm
        t = rng.uniform(-band, band, size=n)
        near = surf[: n // 2] + t[: n // 2, None] * nrm[: n // 2]
        far = u[n // 2:][np.abs(d[n // 2:]) <= band]
        f = self.feature_points()
        if len(f):
            fd, fn = self.sd_normal(f)
            ts = np.linspace(-band, band, 9)
            dirs = f / np.maximum(np.linalg.norm(f, axis=1, keepdims=True), 1e-300)
            feat = np.concatenate([f + s * dirs for s in ts] + [f + s * fn for s in ts])
            feat = feat[np.abs(self.sd(feat)) <= band]
        else:
            feat = np.zeros((0, 3))
        return np.concatenate([near, far, feat])

    def measure_smooth_deviation(self, n: int = 4000, seed: int = 0) -> float:
        """Largest |smooth_sd - sd| [m] over :meth:`band_points` (``n`` samples, ``seed``)."""
        p = self.band_points(n, seed)
        return float(np.max(np.abs(self.smooth_sd_eval(p) - self.sd(p)))) if len(p) else 0.0

    def _measured_tolerance(self, n: int = 20000, safety: float = 1.25) -> float:
        """``safety`` × :meth:`measure_smooth_deviation` on a fixed sample, cached (a measured
        bound, not a proven one)."""
        tol = self.__dict__.get("_tol")
        if tol is None:
            tol = safety * self.measure_smooth_deviation(n, seed=12345) + 1e-9
            self.__dict__["_tol"] = tol
        return tol

    def __repr__(self) -> str:
        d = self.to_dict()
        return f"{type(self).__name__}(size={d.get('size')})"
