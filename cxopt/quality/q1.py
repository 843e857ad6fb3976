"""Ferrari–Canny grasp quality Q1 (L1 metric) for point contacts with Coulomb friction.

Conventions (see ``formulations/quality.md``):

* ``points`` shape=(N, 3) [m], contact points in one frame (world or object, any frame).
* ``normals`` shape=(N, 3), unit, pointing INTO the object: the direction of the force the
  finger applies. Slightly non-unit normals are renormalised.
* ``center`` shape=(3,) [m], the object's reference point (centre of mass); torques are taken
  about it.
* ``torque_scale`` L [m]: torques are divided by L so that force [N] and torque/L [N] are
  commensurable. Pass the object's bounding radius. ``None`` falls back to the largest contact
  distance ``max_i |p_i - c|`` (1 m if that is 0), which is also invariant under rigid motions.

The friction cone of contact i is linearised by ``n_edges`` = m edges
``f_ij = n_i + mu (cos(2 pi j/m) t1_i + sin(2 pi j/m) t2_i)`` (unit normal component). The tangent
basis (t1_i, t2_i) is built from the grasp itself (see :func:`tangent_basis`), so Q1 is exactly
invariant under a rigid motion of the whole grasp, except where no vector of the grasp gives
some contact a t1 and that contact is not one of an antipodal pair alone: e.g. contact points
whose scatter is isotropic (a regular tetrahedron's vertices on a ball), or a ball's pole with
a regular ring of contacts on its equator. There t1 comes from a world axis, and Q1 may change
with the pose, within the linearisation's bounds.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from ..errors import InputError

__all__ = [
    "QualitySpec",
    "friction_cone_edges",
    "friction_cone_facets",
    "primitive_wrenches",
    "q1",
    "q1_batch",
    "q1_of_wrenches",
    "q1_upper_bound",
    "tangent_basis",
    "unit_directions",
]

# A candidate reference vector defines t1 only if its tangential part is at least this fraction of
# its length (angle to the normal > ~0.06 deg), so that rounding noise cannot steer t1.
_TANGENT_MIN_SIN = 1e-3


# --------------------------------------------------------------------------------------------
# input checking
# --------------------------------------------------------------------------------------------


def _check_contacts(points, normals, center, name: str = "contacts"):
    """Validated float arrays points (N,3), unit normals (N,3), center (3,)."""
    p = np.asarray(points, dtype=float)
    n = np.asarray(normals, dtype=float)
    c = np.asarray(center, dtype=float)
    if p.size == 0 and n.size == 0:
        p = p.reshape(0, 3)
        n = n.reshape(0, 3)
    if p.ndim != 2 or p.shape[1] != 3:
        raise InputError(None, f"{name}.points", f"expected shape (N, 3), got {p.shape}")
    if n.shape != p.shape:
        raise InputError(None, f"{name}.normals", f"expected shape {p.shape}, got {n.shape}")
    if c.shape != (3,):
        raise InputError(None, f"{name}.center", f"expected shape (3,), got {c.shape}")
    for key, a in (("points", p), ("normals", n), ("center", c)):
        if not np.all(np.isfinite(a)):
            raise InputError(None, f"{name}.{key}", "contains NaN or infinity")
    norms = np.linalg.norm(n, axis=1)
    if np.any(norms < 1e-9):
        raise InputError(None, f"{name}.normals", "a normal has (near) zero length")
    return p, n / norms[:, None], c


def _check_mu(mu) -> float:
    try:
        mu = float(mu)
    except (TypeError, ValueError):
        raise InputError(None, "mu", f"friction coefficient must be a number, got {mu!r}") from None
    if not math.isfinite(mu) or mu < 0.0:
        raise InputError(None, "mu", f"friction coefficient must be finite and >= 0, got {mu}")
    return mu


def _check_n_edges(n_edges) -> int:
    if isinstance(n_edges, bool) or not isinstance(n_edges, (int, np.integer)) or n_edges < 3:
        raise InputError(None, "n_edges", f"must be an integer >= 3, got {n_edges!r}")
    return int(n_edges)


def _resolve_torque_scale(torque_scale, points: np.ndarray, center: np.ndarray) -> float:
    """L [m]: the given value, or max_i |p_i - c| (1 m when that is 0)."""
    if torque_scale is None:
        if len(points) == 0:
            return 1.0
        r = float(np.max(np.linalg.norm(points - center, axis=1)))
        return r if r > 0.0 else 1.0
    try:
        L = float(torque_scale)
    except (TypeError, ValueError):
        raise InputError(None, "torque_scale", f"must be a number, got {torque_scale!r}") from None
    if not math.isfinite(L) or L <= 0.0:
        raise InputError(None, "torque_scale", f"must be finite and > 0 [m], got {torque_scale}")
    return L


# --------------------------------------------------------------------------------------------
# friction cones
# --------------------------------------------------------------------------------------------


def tangent_basis(points, normals, center, *, signless: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Tangent basis t1, t2 (each shape=(N, 3)) with (t1, t2, n) right-handed orthonormal.

    t1_i is the tangential part of the first usable reference vector among ``p_i - c``,
    ``mean(p) - p_i`` and the principal axes of the contact points' scatter that have an
    eigenvalue of their own (all move with the grasp, so the linearised cones are rigid-motion
    covariant and independent of the contact order). The axes reach the symmetric grasps where
    the first two have no tangential part (contacts on a ring of a ball: the ring's axis). An
    axis has no sign of its own: ``signless`` (an even number of cone edges, whose polygon is the
    same for t1 and −t1) takes it as it is; otherwise it is oriented by the points' third moment
    along it, and skipped when that is 0. If no candidate is usable (e.g. an antipodal pair, or
    points whose scatter is isotropic), t1 comes from the world axis with the smallest
    ``|n_k|``: the same t1 for n and −n, so an antipodal pair's polygons are aligned, and stay
    so under any rotation.
    """
    p, n, c = _check_contacts(points, normals, center)
    N = len(p)
    t1 = np.empty((N, 3))
    centroid = p.mean(axis=0) if N else c
    axes = _own_axes(p - centroid, signless) if N else []
    for i in range(N):
        ni = n[i]
        chosen = None
        for v in (p[i] - c, centroid - p[i], *axes):
            vn = np.linalg.norm(v)
            if vn == 0.0:
                continue
            vt = v - (v @ ni) * ni
            vtn = np.linalg.norm(vt)
            if vtn > _TANGENT_MIN_SIN * vn:
                chosen = vt / vtn
                break
        if chosen is None:
            a = np.zeros(3)
            a[int(np.argmin(np.abs(ni)))] = 1.0
            vt = a - (a @ ni) * ni
            chosen = vt / np.linalg.norm(vt)
        t1[i] = chosen
    t2 = np.cross(n, t1)
    return t1, t2


def _own_axes(d: np.ndarray, signless: bool) -> list[np.ndarray]:
    """Unit principal axes of the points ``d`` shape=(N, 3) (about their centroid) whose scatter
    eigenvalue is apart from the other two (by > 1e-6 of the largest: an axis of a repeated
    eigenvalue is no property of the points), most isolated first; oriented by the third moment
    unless ``signless`` (then an axis of zero third moment is kept as well)."""
    lam, V = np.linalg.eigh(d.T @ d)
    tol = 1e-6 * max(float(lam[-1]), 1e-300)
    gaps = [min(abs(lam[k] - lam[j]) for j in range(3) if j != k) for k in range(3)]
    out = []
    for k in sorted(range(3), key=lambda k: -gaps[k]):
        if gaps[k] <= tol:
            continue
        a = V[:, k]
        m3 = float(np.sum((d @ a) ** 3))
        if abs(m3) > 1e-9 * float(np.sum(np.abs(d @ a) ** 3) + 1e-300):
            a = a if m3 > 0 else -a
        elif not signless:
            continue
        out.append(a)
    return out


def friction_cone_edges(points, normals, mu, center, *, n_edges: int = 8) -> np.ndarray:
    """Edge forces of the linearised cones, shape=(N, m, 3) [N per unit normal force].

    ``f_ij = n_i + mu (cos(2 pi j/m) t1_i + sin(2 pi j/m) t2_i)``, j = 0..m-1.
    """
    p, n, c = _check_contacts(points, normals, center)
    mu = _check_mu(mu)
    m = _check_n_edges(n_edges)
    t1, t2 = tangent_basis(p, n, c, signless=m % 2 == 0)
    th = 2.0 * np.pi * np.arange(m) / m
    return (
        n[:, None, :]
        + mu * np.cos(th)[None, :, None] * t1[:, None, :]
        + mu * np.sin(th)[None, :, None] * t2[:, None, :]
    )


def friction_cone_facets(points, normals, mu, center, *, n_edges: int = 8) -> np.ndarray:
    """Inward facet normals a_ij of the linearised cones, shape=(N, m, 3).

    Force f_i lies in the linearised cone of contact i iff ``a_ij . f_i >= 0`` for all j, with
    ``a_ij = mu cos(pi/m) n_i - (cos phi_j t1_i + sin phi_j t2_i)``, ``phi_j = 2 pi (j + 1/2)/m``:
    the plane through the origin and edges j, j+1 of :func:`friction_cone_edges`.
    """
    p, n, c = _check_contacts(points, normals, center)
    mu = _check_mu(mu)
    m = _check_n_edges(n_edges)
    t1, t2 = tangent_basis(p, n, c, signless=m % 2 == 0)
    ph = 2.0 * np.pi * (np.arange(m) + 0.5) / m
    return (
        mu * math.cos(math.pi / m) * n[:, None, :]
        - np.cos(ph)[None, :, None] * t1[:, None, :]
        - np.sin(ph)[None, :, None] * t2[:, None, :]
    )


# --------------------------------------------------------------------------------------------
# Q1
# --------------------------------------------------------------------------------------------


def primitive_wrenches(
    points,
    normals,
    mu,
    center,
    *,
    n_edges: int = 8,
    torque_scale: float | None = None,
    forces_only: bool = False,
) -> np.ndarray:
    """Primitive contact wrenches, shape=(N*m, 6) (or (N*m, 3) when ``forces_only``).

    Row ``i*m + j`` is ``[f_ij; (p_i - c) x f_ij / L]`` [N], f_ij from :func:`friction_cone_edges`
    and L the torque scale [m].
    """
    p, n, c = _check_contacts(points, normals, center)
    edges = friction_cone_edges(p, n, mu, c, n_edges=n_edges)  # (N, m, 3)
    f = edges.reshape(-1, 3)
    if forces_only:
        return f
    L = _resolve_torque_scale(torque_scale, p, c)
    r = np.repeat(p - c, edges.shape[1], axis=0)
    return np.hstack([f, np.cross(r, f) / L])


def q1_of_wrenches(wrenches) -> float:
    """Q1 of a set of wrenches, shape=(K, d): distance from the origin to the boundary of their
    convex hull if the origin is strictly inside, else 0. Degenerate hulls give 0."""
    W = np.asarray(wrenches, dtype=float)
    if W.ndim != 2 or W.shape[0] == 0:
        return 0.0
    K, d = W.shape
    if K < d + 1 or not np.all(np.isfinite(W)):
        return 0.0
    scale = float(np.max(np.abs(W)))
    if scale == 0.0:
        return 0.0
    # A flat hull (affine rank < d) cannot contain the origin strictly; skip qhull for it.
    sv = np.linalg.svd(W - W.mean(axis=0), compute_uv=False)
    if sv[-1] <= 1e-10 * sv[0]:
        return 0.0
    E = _hull_equations(W, scale)
    if E is None:
        return 0.0
    # equations: [unit outward normal, offset], normal . x + offset <= 0 inside.
    dist = -E[:, -1]
    q = float(np.min(dist))
    return q if q > 1e-12 * scale else 0.0


def _hull_equations(W: np.ndarray, scale: float) -> np.ndarray | None:
    """Facet equations of conv(W) (qhull), shape=(F, d + 1); None if qhull fails.

    First without facet merging (qhull ``Q0``: 2–3× faster in 6-D than the default exact
    pre-merging ``Qx``), kept only if every point lies inside every facet to round-off (each
    facet is then a supporting hyperplane through d of the points); otherwise, or on a qhull
    error, with qhull's default options. Over 1307 random contact sets (2–9 contacts, 4–8 cone
    edges, near-duplicate contacts included) both gave the same Q1 to 2e-13 relative."""
    try:
        E = ConvexHull(W, qhull_options="Q0").equations
        if np.max(E[:, :-1] @ W.T + E[:, -1:]) <= 1e-9 * scale:
            return E
    except (QhullError, ValueError):
        pass
    try:
        return ConvexHull(W).equations
    except (QhullError, ValueError):
        return None


def unit_directions(d: int, n: int = 256, seed: int = 0) -> np.ndarray:
    """``2d + n`` unit vectors in R^d, shape=(2d + n, d): ±e_i, then n seeded random ones."""
    rng = np.random.default_rng(seed)
    U = rng.standard_normal((n, d))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    return np.vstack([np.eye(d), -np.eye(d), U])


def q1_upper_bound(wrenches, directions) -> float:
    """An upper bound on :func:`q1_of_wrenches` from support values: ``min_u max_i u·w_i``
    over the unit ``directions`` u, shape=(M, d) (Q1 is this minimum over *every* unit u when
    the origin is inside the hull), plus a round-off slack of 1e-9·max|w|, clipped at 0.
    0 means Q1 = 0: some direction leaves every wrench strictly on one side of the origin.
    ``wrenches`` shape=(K, d); K = 0 gives 0."""
    W = np.asarray(wrenches, dtype=float)
    if W.ndim != 2 or W.shape[0] == 0:
        return 0.0
    support = np.max(np.asarray(directions, dtype=float) @ W.T, axis=1)
    return max(float(np.min(support)) + 1e-9 * float(np.max(np.abs(W))), 0.0)


def q1(
    points,
    normals,
    mu,
    center,
    *,
    n_edges: int = 8,
    torque_scale: float | None = None,
    forces_only: bool = False,
) -> float:
    """Ferrari–Canny Q1 (L1 metric) of a point-contact grasp; 0 if not force closure.

    Args:
        points: contact points, shape=(N, 3) [m].
        normals: unit inward normals (finger force direction), shape=(N, 3).
        mu: Coulomb friction coefficient (>= 0).
        center: torque reference point (centre of mass), shape=(3,) [m].
        n_edges: edges m of each linearised friction cone (>= 3).
        torque_scale: L [m]; torques are divided by L. ``None``: max_i |p_i - c|.
        forces_only: only the 3 force components (no torques).

    Returns:
        Q1 [N per unit total normal force]: radius of the largest origin-centred ball inside the
        convex hull of :func:`primitive_wrenches`; 0 when the origin is not strictly inside or
        the hull is degenerate (fewer than d+1 points, flat), or for zero contacts.
    """
    W = primitive_wrenches(
        points, normals, mu, center,
        n_edges=n_edges, torque_scale=torque_scale, forces_only=forces_only,
    )
    return q1_of_wrenches(W)


def q1_batch(
    points,
    normals,
    mu,
    centers,
    *,
    n_edges: int = 8,
    torque_scale: float | Sequence[float | None] | None = None,
    forces_only: bool = False,
) -> np.ndarray:
    """Q1 of B grasps, shape=(B,).

    Args:
        points, normals: shape=(B, N, 3) arrays, or length-B sequences of (N_b, 3) arrays.
        mu: friction coefficient, shared.
        centers: shape=(B, 3), or (3,) shared by all grasps.
        torque_scale: one L [m] for all, ``None``, or a length-B sequence (entries may be None).
    """
    if len(points) != len(normals):
        raise InputError(
            None, "normals", f"{len(normals)} grasps of normals for {len(points)} of points"
        )
    B = len(points)
    C = np.asarray(centers, dtype=float)
    if C.shape == (3,):
        C = np.broadcast_to(C, (B, 3))
    if C.shape != (B, 3):
        raise InputError(None, "centers", f"expected shape ({B}, 3) or (3,), got {C.shape}")
    if torque_scale is None or np.isscalar(torque_scale):
        scales: Sequence = [torque_scale] * B
    else:
        scales = list(torque_scale)
        if len(scales) != B:
            raise InputError(None, "torque_scale", f"expected {B} values, got {len(scales)}")
    return np.array(
        [
            q1(points[b], normals[b], mu, C[b], n_edges=n_edges,
               torque_scale=scales[b], forces_only=forces_only)
            for b in range(B)
        ],
        dtype=float,
    )


# --------------------------------------------------------------------------------------------
# spec
# --------------------------------------------------------------------------------------------

_MEASURES = ("q1", "q1_forces")


@dataclass(frozen=True)
class QualitySpec:
    """Which quality measure to evaluate and how.

    Attributes:
        measure: ``"q1"`` (6-D wrenches) or ``"q1_forces"`` (3 force components only).
        mu: friction coefficient (>= 0).
        n_edges: edges of the linearised friction cone (>= 3).
        torque_scale: L [m] (object bounding radius); ``None``: max contact distance.
    """

    measure: Literal["q1", "q1_forces"] = "q1"
    mu: float = 0.5
    n_edges: int = 8
    torque_scale: float | None = None

    def __post_init__(self):
        if self.measure not in _MEASURES:
            raise InputError(
                None, "quality.measure", f"must be one of {_MEASURES}, got {self.measure!r}"
            )
        object.__setattr__(self, "mu", _check_mu(self.mu))
        object.__setattr__(self, "n_edges", _check_n_edges(self.n_edges))
        if self.torque_scale is not None:
            L = _resolve_torque_scale(self.torque_scale, None, None)
            object.__setattr__(self, "torque_scale", L)

    def evaluate(self, points, normals, center) -> float:
        """The measure of one grasp: points, normals shape=(N, 3), center shape=(3,)."""
        return q1(
            points, normals, self.mu, center,
            n_edges=self.n_edges, torque_scale=self.torque_scale,
            forces_only=self.measure == "q1_forces",
        )
