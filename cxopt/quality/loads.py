"""Contact loads that balance an external wrench: a small QP solved with ProxQP (dense).

    minimise    sum_i |f_i|^2
    subject to  G f = -w_ext                       (equilibrium)
                a_ij . f_i >= 0,  j = 1..m         (linearised friction cone, see q1.py)
                n_i . f_i >= f_min                 (minimum normal force)

f shape=(3N,) [N] stacks the contact forces the fingers apply on the object; G shape=(6, 3N) is
the grasp map (:func:`grasp_matrix`). See ``formulations/quality.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from proxsuite import proxqp
from scipy.optimize import linprog

from ..errors import InputError
from ..values import whole_number_problem
from .q1 import (
    _check_contacts,
    _check_mu,
    _check_n_edges,
    _resolve_torque_scale,
    friction_cone_facets,
)

__all__ = [
    "LoadResult",
    "TEST_WRENCH_NAMES",
    "gravity_wrench",
    "grasp_matrix",
    "resist_test_wrenches",
    "solve_loads",
]

TEST_WRENCH_NAMES = (
    "+fx", "-fx", "+fy", "-fy", "+fz", "-fz", "+tx", "-tx", "+ty", "-ty", "+tz", "-tz",
)


@dataclass
class LoadResult:
    """Outcome of :func:`solve_loads`.

    Attributes:
        feasible: the returned forces meet equilibrium and the constraints to ``tol``.
        forces: contact forces on the object, shape=(N, 3) [N] (the solver's last iterate if
            infeasible).
        residual: equilibrium error ``|G f + w_ext|`` (2-norm, force [N] and torque [N m] mixed).
        status: ProxQP status name (``"PROXQP_SOLVED"``, ``"PROXQP_PRIMAL_INFEASIBLE"``,
            ``"PROXQP_MAX_ITER_REACHED"``, ...); ``"LP_INFEASIBLE"`` when the HiGHS LP proved
            infeasibility (ProxQP not run); ``"LP_SOLUTION (<ProxQP status>)"`` when the LP
            found forces but ProxQP did not reach the least-squares ones (``forces`` are then
            the LP's, checked like ProxQP's); ``"NO_CONTACTS"`` for N = 0.
        iterations: ProxQP iterations.
        solve_time: ProxQP setup + solve time [s].
        cone_violation: largest violation of the cone / minimum-force inequalities [N] (0 if met).
    """

    feasible: bool
    forces: np.ndarray
    residual: float
    status: str
    iterations: int
    solve_time: float
    cone_violation: float = 0.0


def grasp_matrix(points, center, *, torque_scale: float | None = None) -> np.ndarray:
    """Grasp map G, shape=(6, 3N): ``G f = sum_i [f_i; (p_i - c) x f_i]`` [N; N m].

    Args:
        points: contact points shape=(N, 3) [m]; center: torque reference shape=(3,) [m].
        torque_scale: if given, the torque rows are divided by L [m] (the Q1 wrench space).
    """
    p = np.asarray(points, dtype=float)
    if p.size == 0:
        p = p.reshape(0, 3)
    if p.ndim != 2 or p.shape[1] != 3:
        raise InputError(None, "points", f"expected shape (N, 3), got {p.shape}")
    c = np.asarray(center, dtype=float)
    if c.shape != (3,):
        raise InputError(None, "center", f"expected shape (3,), got {c.shape}")
    N = len(p)
    G = np.zeros((6, 3 * N))
    for i, r in enumerate(p - c):
        G[:3, 3 * i : 3 * i + 3] = np.eye(3)
        G[3:, 3 * i : 3 * i + 3] = np.array(
            [[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]]
        )
    if torque_scale is not None:
        G[3:] /= _resolve_torque_scale(torque_scale, p, c)
    return G


def gravity_wrench(mass: float, gravity=(0.0, 0.0, -9.81)) -> np.ndarray:
    """Weight of a payload applied at its centre, shape=(6,): ``[m g; 0]`` [N; N m], from ``mass``
    [kg] ≥ 0 and ``gravity`` [m/s²] shape=(3,), in gravity's frame (the hand root frame's in cxopt)."""
    mass = _nonnegative(mass, "mass", "[kg]")
    try:
        g = np.asarray(gravity, dtype=float)
    except (TypeError, ValueError):
        raise InputError(None, "gravity", f"expected 3 finite values [m/s^2], got {gravity!r}") from None
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise InputError(None, "gravity", f"expected 3 finite values [m/s^2], got {gravity!r}")
    return np.concatenate([mass * g, np.zeros(3)])


def _nonnegative(value, key: str, unit: str, positive: bool = False) -> float:
    """``value`` as a finite float ≥ 0 (> 0 when ``positive``), else an :class:`InputError`."""
    bound = "> 0" if positive else ">= 0"
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(None, key, f"must be a number {bound} {unit}".rstrip() + f", got {value!r}") from None
    if not math.isfinite(v) or v < 0.0 or (positive and v == 0.0):
        raise InputError(None, key, f"must be finite and {bound} {unit}".rstrip() + f", got {v:g}")
    return v


def solve_loads(
    points,
    normals,
    mu,
    center,
    w_ext,
    *,
    n_edges: int = 8,
    f_min: float = 0.0,
    tol: float = 1e-6,
    eps_abs: float = 1e-9,
    max_iter: int = 1000,
    lp_check: bool = True,
) -> LoadResult:
    """Minimum-norm contact forces that balance ``w_ext``; infeasible -> ``feasible=False``.

    Args:
        points: contact points shape=(N, 3) [m]; normals: unit inward normals shape=(N, 3).
        mu: friction coefficient; n_edges: edges m of the linearised cones (same cones as Q1).
        center: torque reference (centre of mass) shape=(3,) [m].
        w_ext: external wrench on the object about ``center``, shape=(6,) [N; N m].
        f_min: minimum normal force per contact [N] (>= 0).
        tol: feasibility tolerance, relative to ``max(1, |w_ext|)`` for equilibrium and to
            ``max(1, max|f|)`` for the inequalities.
        eps_abs, max_iter: ProxQP settings (max_iter counts outer iterations).
        lp_check: first decide feasibility with a HiGHS LP (least total normal force, ~1 ms);
            if infeasible, return at once with status ``"LP_INFEASIBLE"``, else solve the QP
            scaled by the LP's largest force (ProxQP alone may spend 10^5 inner iterations on an
            infeasible problem, and calls feasible problems that need large forces infeasible).
            ``False`` (the caller knows the wrench is resistible): ProxQP first, unscaled; the
            LP and the scaled QP only if it fails.
    """
    p, n, c = _check_contacts(points, normals, center)
    mu = _check_mu(mu)
    m = _check_n_edges(n_edges)
    try:
        w = np.asarray(w_ext, dtype=float)
    except (TypeError, ValueError):
        raise InputError(None, "w_ext", f"expected 6 finite values [N; N m], got {w_ext!r}") from None
    if w.shape != (6,) or not np.all(np.isfinite(w)):
        raise InputError(None, "w_ext", f"expected 6 finite values, got shape {w.shape}")
    f_min = _nonnegative(f_min, "f_min", "[N]")
    tol = _nonnegative(tol, "tol", "", positive=True)
    eps_abs = _nonnegative(eps_abs, "eps_abs", "", positive=True)
    problem = whole_number_problem(max_iter, 1)
    if problem:
        raise InputError(None, "max_iter", problem)
    N = len(p)
    wn = float(np.linalg.norm(w))
    if N == 0:
        return LoadResult(wn <= tol * max(1.0, wn), np.zeros((0, 3)), wn, "NO_CONTACTS", 0, 0.0)

    G = grasp_matrix(p, c)
    facets = friction_cone_facets(p, n, mu, c, n_edges=m)  # (N, m, 3)
    C = np.zeros((N * (m + 1), 3 * N))
    lo = np.zeros(N * (m + 1))
    for i in range(N):
        rows = slice(i * (m + 1), (i + 1) * (m + 1))
        C[rows, 3 * i : 3 * i + 3] = np.vstack([facets[i], n[i]])
        lo[(i + 1) * (m + 1) - 1] = f_min
    first = None
    if not lp_check:   # the caller knows it is feasible: the QP as it is, the LP only if it fails
        first = _least_squares(G, C, lo, w, 1.0, eps_abs, max_iter, tol)
        if first.feasible:
            return first
    # the least total normal force: feasibility, and the scale of the forces it takes
    lp = linprog(
        n.ravel(), A_ub=-C, b_ub=-lo, A_eq=G, b_eq=-w,
        bounds=[(None, None)] * (3 * N), method="highs",
    )
    if lp.status == 2:  # proven infeasible
        return LoadResult(False, np.zeros((N, 3)), wn, "LP_INFEASIBLE", 0, 0.0)
    if lp.status != 0:  # HiGHS undecided (numerics, limits): ProxQP decides alone
        return first if first is not None else _least_squares(G, C, lo, w, 1.0, eps_abs, max_iter, tol)
    scale = max(1.0, float(np.max(np.abs(lp.x))))
    if first is not None and scale == 1.0:
        res = first                     # the same QP
    else:
        res = _least_squares(G, C, lo, w, scale, eps_abs, max_iter, tol)
    if res.feasible:
        return res
    # feasible, but ProxQP did not reach the least-squares forces: HiGHS's forces, checked
    x = np.asarray(lp.x, dtype=float)
    ok, residual, viol = _meets(G, C, lo, w, x, tol)
    return LoadResult(ok, x.reshape(N, 3), residual, f"LP_SOLUTION ({res.status})", res.iterations,
                      res.solve_time, viol)


def _meets(G, C, lo, w, x, tol) -> tuple[bool, float, float]:
    """Forces ``x`` shape=(3N,) [N] meet equilibrium and the cones to ``tol`` (see
    :func:`solve_loads`): (ok, equilibrium residual, largest inequality violation [N])."""
    residual = float(np.linalg.norm(G @ x + w))
    viol = float(max(0.0, np.max(lo - C @ x)))
    fmax = float(np.max(np.abs(x))) if x.size else 0.0
    ok = residual <= tol * max(1.0, float(np.linalg.norm(w))) and viol <= tol * max(1.0, fmax)
    return bool(ok), residual, viol


def _least_squares(G, C, lo, w, scale, eps_abs, max_iter, tol) -> LoadResult:
    """ProxQP on min |f|² s.t. G f = −w, C f ≥ lo, solved for f / ``scale`` (forces of order
    one: ProxQP's infeasibility test misfires on forces of hundreds of N)."""
    n3 = G.shape[1]
    qp = proxqp.dense.QP(n3, 6, len(lo))
    qp.settings.eps_abs = eps_abs
    qp.settings.eps_rel = 0.0
    qp.settings.max_iter = int(max_iter)
    qp.settings.compute_timings = True
    qp.settings.verbose = False
    qp.init(2.0 * np.eye(n3), np.zeros(n3), G, -w / scale, C, lo / scale, np.full_like(lo, np.inf))
    qp.solve()
    res = qp.results
    x = np.array(res.x, dtype=float) * scale
    status = res.info.status.name
    ok, residual, viol = _meets(G, C, lo, w, x, tol)
    return LoadResult(
        feasible=ok and status == "PROXQP_SOLVED",
        forces=x.reshape(-1, 3),
        residual=residual,
        status=status,
        iterations=int(res.info.iter),
        solve_time=float(res.info.run_time) * 1e-6,  # ProxQP reports microseconds
        cone_violation=viol,
    )


def resist_test_wrenches(
    points,
    normals,
    mu,
    center,
    *,
    n_edges: int = 8,
    f_min: float = 0.0,
    torque_scale: float | None = None,
    magnitude: float = 1.0,
    tol: float = 1e-6,
    lp_check: bool = True,
) -> dict[str, LoadResult]:
    """Solve :func:`solve_loads` for the 12 test wrenches ``+fx, -fx, ..., +tz, -tz``.

    Force tests are ``magnitude`` [N] along ±x, ±y, ±z; torque tests are ``magnitude * L`` [N m]
    about ±x, ±y, ±z, with L = ``torque_scale`` [m] as in Q1 (``None``: max_i |p_i - c|). So each
    test wrench has unit norm ``magnitude`` in the scaled wrench space ``[f; tau / L]`` of Q1.
    """
    p, n, c = _check_contacts(points, normals, center)
    L = _resolve_torque_scale(torque_scale, p, c)
    magnitude = float(magnitude)
    if not math.isfinite(magnitude) or magnitude <= 0.0:
        raise InputError(None, "magnitude", f"must be finite and > 0, got {magnitude}")
    out: dict[str, LoadResult] = {}
    for k, name in enumerate(TEST_WRENCH_NAMES):
        axis = k // 2
        w = np.zeros(6)
        w[axis] = (1.0 if name[0] == "+" else -1.0) * magnitude * (L if axis >= 3 else 1.0)
        out[name] = solve_loads(
            p, n, mu, c, w, n_edges=n_edges, f_min=f_min, tol=tol, lp_check=lp_check
        )
    return out
