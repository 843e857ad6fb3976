"""A small SQP of cxopt's own: dense QPs over the variables the programme uses, an eigenvalue-clipped
Hessian, an ℓ1-merit line search.

``[solver] method = "dense_sqp"`` (maths and measurements: ``formulations/adequate_geometry.md``).
Each iteration at the iterate z, with the multipliers λ of the last QP:

    min_d  ½ dᵀ B d + ∇f(z)ᵀ d    s.t.  lbg − g(z) ≤ J(z) d ≤ ubg − g(z),   lbx − z ≤ d ≤ ubx − z

over the *used* free variables only (a variable with no Jacobian, Hessian or objective-gradient
entry, e.g. the forces of a programme without the quality set, is held where it starts).
B is the Lagrangian's Hessian as Ipopt gets it (the compiled oracle, made symmetric; the
clearance rows linearised, ``clearance_curvature = false``) with its eigenvalues clipped at ``EIGEN_FLOOR`` × max(1, |λ|max): a convex QP that keeps the curvature
CasADi's Gershgorin ``regularize`` shift flattens (on the Allegro's geometry rows that shift made
the steps shrink by a constant factor, 24 iterations on one start where the clipped Hessian takes 8). The QP
is proxsuite's dense ProxQP. The step is cut back (halved, at most ``MAX_BACKTRACKS`` times) until
the ℓ1 merit f + ν Σ violation decreases by an Armijo fraction of its model decrease, ν at least
1.1 × the largest QP multiplier. It stops when the rows' violation (summed over the rows) ≤
``tol_pr`` and the Lagrangian's gradient ≤ ``tol_du`` (largest entry; both unscaled), after ``max_iter`` iterations, when the
QP fails or when the line search does; a start it does not solve is solved again by Ipopt
(:meth:`cxopt.nlp.solve.NLP.solve`).

It calls the compiled functions in place on numpy arrays (CasADi's ``Function.buffer``: no DM
conversions per call), and costs O(n³) per iteration in the used variables n: meant for the 19–30 variables
of a geometry programme, not for one with a force per contact and test wrench (hundreds).
"""

from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np
from proxsuite import proxqp

from ..errors import InputError

NAME = "cxopt_dense_sqp"
DEFAULTS = {"max_iter": 50, "tol_pr": 1e-4, "tol_du": 1e-3}
EIGEN_FLOOR = 1e-6       # the smallest eigenvalue of B, relative to max(1, |λ|max)
QP_EPS = 1e-7            # ProxQP's absolute tolerance
QP_MAX_ITER = 200
MAX_BACKTRACKS = 12
ARMIJO = 1e-4
MERIT_FACTOR = 1.1


def option_problem(key: str, value) -> str | None:
    """What is wrong with the dense SQP's option ``key = value``; None if nothing."""
    if key not in DEFAULTS:
        return f"is not an option of the dense SQP (its options: {', '.join(DEFAULTS)})"
    if key == "max_iter":
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            return f"must be a whole number ≥ 1, got {value!r}"
    elif isinstance(value, bool) or not isinstance(value, (int, float)) or not (value > 0 and math.isfinite(value)):
        return f"must be a finite number > 0, got {value!r}"
    return None


class _Call:
    """A CasADi Function evaluated in place: inputs copied into fixed numpy arrays, outputs read
    from fixed arrays (each output's nonzeros, in its sparsity's order)."""

    def __init__(self, fn: ca.Function):
        self._buf, self._eval = fn.buffer()
        self.args = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self.outs = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        for i, a in enumerate(self.args):
            self._buf.set_arg(i, memoryview(a))
        for i, o in enumerate(self.outs):
            self._buf.set_res(i, memoryview(o))

    def __call__(self, *args) -> list[np.ndarray]:
        for a, v in zip(self.args, args):
            a[:] = v
        self._eval()
        return self.outs


class DenseSQP:
    """Called like CasADi's nlpsol (keywords ``x0, p, lbx, ubx, lbg, ubg`` → dict ``x, f, g,
    lam_g, lam_x``, numpy, shapes (n,), (), (m,), (m,), (n,)), with :meth:`stats`
    (``return_status``, ``success``, ``iter_count``, ``t_wall_qp`` [s]) and :meth:`name`.
    ``compiled``: a :class:`~cxopt.nlp.compile.CompiledNLP` (its oracles and programme);
    ``options``: :data:`DEFAULTS`' keys (:func:`option_problem`; a bad one is an
    :class:`~cxopt.errors.InputError` naming it; :meth:`NLP._solver` names the formulation's
    ``sqp.<key>`` first)."""

    def __init__(self, compiled, options: dict | None = None):
        opts = {**DEFAULTS, **(options or {})}
        for k, v in opts.items():
            problem = option_problem(k, v)
            if problem:
                raise InputError(None, f"sqp.{k}", problem)
        self.max_iter, self.tol_pr, self.tol_du = int(opts["max_iter"]), float(opts["tol_pr"]), float(opts["tol_du"])
        o = compiled.derivative_oracles()
        nlp = compiled.nlp
        self.n, self.m = nlp["x"].numel(), nlp["g"].numel()
        self._grad, self._jac, self._hess = _Call(o["grad_f"]), _Call(o["jac_g"]), _Call(o["hess_lag"])
        self._fg = _Call(ca.Function("nlp_fg", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]]))
        js, hs, gs = o["jac_g"].sparsity_out(1), o["hess_lag"].sparsity_out(0), o["grad_f"].sparsity_out(1)
        self._jr, self._jc = (np.asarray(v, int) for v in js.get_triplet())
        self._hr, self._hc = (np.asarray(v, int) for v in hs.get_triplet())
        self._gi = np.asarray(gs.get_triplet()[0 if gs.size2() == 1 else 1], int)
        self.used = np.zeros(self.n, bool)        # shape=(n,): variables in a row, the Hessian or f
        self.used[self._jc] = self.used[self._hr] = self.used[self._hc] = True
        self.used[_gradient_columns(compiled)] = True
        self._stats: dict = {}

    def name(self) -> str:
        return NAME

    def stats(self) -> dict:
        return dict(self._stats)

    def _point(self, z, p):
        """(f, ∇f shape=(n,), g shape=(m,), J shape=(m, n) dense) at ``z``."""
        f, gnz = self._grad(z, p)
        grad = np.zeros(self.n)
        grad[self._gi] = gnz
        g, jnz = self._jac(z, p)
        J = np.zeros((self.m, self.n))
        J[self._jr, self._jc] = jnz
        return float(f[0]), grad, g.copy(), J

    def _hessian(self, z, p, lam_g, F) -> np.ndarray:
        """The Lagrangian's Hessian on the free used variables ``F``, convexified, shape=(|F|, |F|)."""
        (hnz,) = self._hess(z, p, 1.0, lam_g)
        H = np.zeros((self.n, self.n))
        H[self._hr, self._hc] = hnz
        H[self._hc, self._hr] = hnz
        return convexified(H[np.ix_(F, F)])

    def __call__(self, *, x0, p, lbx, ubx, lbg, ubg) -> dict:
        lbx, ubx, lbg, ubg = (np.asarray(v, float).reshape(-1) for v in (lbx, ubx, lbg, ubg))
        p = np.asarray(p, float).reshape(-1)
        z = np.clip(np.asarray(x0, float).reshape(-1).copy(), lbx, ubx)
        F = np.flatnonzero((lbx < ubx) & self.used)
        rows = np.flatnonzero(np.isfinite(lbg) | np.isfinite(ubg))        # rows with a bound
        eq, ineq = rows[lbg[rows] == ubg[rows]], rows[lbg[rows] < ubg[rows]]
        lam_g, lam_x, nu = np.zeros(self.m), np.zeros(self.n), 1.0

        def violation(g) -> float:
            return float(np.sum(np.maximum(g[rows] - ubg[rows], 0.0)) + np.sum(np.maximum(lbg[rows] - g[rows], 0.0)))

        f, grad, g, J = self._point(z, p)
        it, status, t_qp = 0, "Maximum_Iterations_Exceeded", 0.0
        if not len(F):          # nothing to move: the start is the answer if it meets the rows
            status = "Solve_Succeeded" if violation(g) <= self.tol_pr else "Infeasible_Problem_Detected"
        qp = proxqp.dense.QP(len(F), len(eq), len(ineq), True) if len(F) else None
        if qp is not None:
            qp.settings.eps_abs, qp.settings.max_iter, qp.settings.verbose = QP_EPS, QP_MAX_ITER, False
        while qp is not None:
            V = violation(g)
            stationarity = grad[F] + J[:, F].T @ lam_g + lam_x[F]
            if it > 0 and V <= self.tol_pr and np.max(np.abs(stationarity)) <= self.tol_du:
                status = "Solve_Succeeded"
                break
            if it >= self.max_iter:
                break
            JF, t = J[:, F], time.perf_counter()
            qp.init(self._hessian(z, p, lam_g, F), grad[F], JF[eq], (lbg - g)[eq], JF[ineq], (lbg - g)[ineq],
                    (ubg - g)[ineq], (lbx - z)[F], (ubx - z)[F])
            qp.solve()
            t_qp += time.perf_counter() - t
            r = qp.results
            if r.info.status != proxqp.QPSolverOutput.PROXQP_SOLVED:
                status = f"QP_Failed ({r.info.status.name})"
                break
            lg, lx = np.zeros(self.m), np.zeros(self.n)
            lg[eq], lg[ineq], lx[F] = r.y, r.z[:len(ineq)], r.z[len(ineq):]    # ProxQP: box multipliers last
            nu = max(nu, MERIT_FACTOR * float(np.max(np.abs(lg), initial=0.0)))
            step = self._line_search(z, p, F, np.asarray(r.x), f + nu * V, float(grad[F] @ r.x) - nu * V, nu, violation)
            if step is None:
                status = "Search_Direction_Becomes_Too_Small"
                break
            z, alpha = step
            lam_g += alpha * (lg - lam_g)
            lam_x += alpha * (lx - lam_x)
            f, grad, g, J = self._point(z, p)
            it += 1
        self._stats = {"return_status": status, "success": status == "Solve_Succeeded", "iter_count": it,
                       "t_wall_qp": t_qp}
        return {"x": z, "f": f, "g": g, "lam_g": lam_g, "lam_x": lam_x}

    def _line_search(self, z, p, F, d, merit, slope, nu, violation):
        """(z + α d, α) for the first α in 1, ½, ¼ … (``MAX_BACKTRACKS`` halvings) whose ℓ1 merit
        f + ν·violation is at most ``merit`` + ``ARMIJO`` α ``slope``; None if none is."""
        alpha = 1.0
        for _ in range(MAX_BACKTRACKS + 1):
            trial = z.copy()
            trial[F] += alpha * d
            ft, gt = self._fg(trial, p)
            if float(ft[0]) + nu * violation(gt) <= merit + ARMIJO * alpha * slope:
                return trial, alpha
            alpha *= 0.5
        return None


def convexified(H: np.ndarray) -> np.ndarray:
    """``H`` (symmetric, shape=(n, n)) with its eigenvalues clipped at ``EIGEN_FLOOR`` ×
    max(1, |λ|max): the nearest convex model in each eigendirection (on allegro_sphere's 16
    starts 179 iterations; reflecting the negative ones 272, a floor of 10⁻⁴ or 10⁻³ 194 and 240)."""
    if not len(H):
        return H
    w, Q = np.linalg.eigh(H)
    return (Q * np.maximum(w, EIGEN_FLOOR * max(1.0, float(np.max(np.abs(w)))))) @ Q.T


def _gradient_columns(compiled) -> np.ndarray:
    """The variables the objective depends on (structurally), from the symbolic programme."""
    pb = compiled.problem
    z = pb.layout.z()
    return np.asarray(ca.jacobian(pb.f, z).sparsity().get_col(), int)
