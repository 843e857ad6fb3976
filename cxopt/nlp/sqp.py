"""An SQP solver for the same programme: CasADi's ``sqpmethod`` with proxsuite's ProxQP.

A formulation with ``[solver] method = "sqp"`` solves each start first by sequential quadratic
programming: each iteration one convex QP in the step (the Lagrangian's exact Hessian, the
linearised rows and the bounds), solved by ProxQP (or ``qrqp`` / ``qpOASES``), then an ℓ1-merit
line search. It calls the same compiled oracles as Ipopt (:mod:`cxopt.nlp.compile`): the
objective gradient and constraint Jacobian through a ``jac_fg`` wrapper, and the Lagrangian's
Hessian made symmetric from Ipopt's upper triangle, shifted to positive definite by CasADi's
``regularize`` strategy unless ``convexify_strategy = "none"``. A start the SQP does not solve
is solved again by Ipopt (:meth:`cxopt.nlp.solve.NLP.solve`): its result is then Ipopt's, its
time the two solves'. Where the SQP does solve a start, its point is the SQP's (on the paper
instance within 2 mrad of Ipopt's); whether it is faster depends on the programme: measured in
``formulations/adequate_sqp.md`` (faster on the paper's 4-D instance, 5–7× slower on 19-D ones).

:func:`option_problem` checks a formulation's ``[sqp]`` table: each key one of ``sqpmethod``'s
own number, whole-number, boolean or string options (CasADi's list), of its type and range;
values CasADi 3.8 crashes on are refused (:data:`_REFUSED`).
"""

from __future__ import annotations

import math

import casadi as ca

NAME = "cxopt_sqp"            # the solver Function's name: what NLP._run tells the two solvers by
QP_SOLVERS = ("proxqp", "qrqp", "qpoases")
# each QP silent and its failure a status, not an exception; ProxQP at most 200 iterations a QP
# (its default is 10⁴)
QP_OPTIONS = {"proxqp": {"error_on_fail": False, "proxqp": {"max_iter": 200}},
              "qrqp": {"error_on_fail": False, "print_iter": False, "print_header": False, "print_info": False},
              "qpoases": {"error_on_fail": False, "printLevel": "none"}}
# the shift keeps each QP convex: without it, on utah_mit_sphere one start's iterates diverged
# (|z| ~1e17) and one solve took 158 s inside ProxQP (formulations/adequate_sqp.md)
SQP_DEFAULTS = {"qpsol": "proxqp", "max_iter": 50, "convexify_strategy": "regularize"}
_FORCED = ("print_header", "print_iteration", "print_status")
# "none": no shift (cxopt's word: CasADi takes no value for it, the option is left out)
_CHOICES = {"qpsol": QP_SOLVERS, "hessian_approximation": ("exact", "limited-memory"),
            "convexify_strategy": ("regularize", "none")}
# CasADi 3.8.2: eigen-reflect and eigen-clip end every solve in a RuntimeError from stats()
# ("basic_string: construction from null"); a memory of 0 kills the process (SIGFPE)
_REFUSED = {"convexify_strategy": ("eigen-reflect", "eigen-clip")}
_AT_LEAST_ONE = ("merit_memory", "lbfgs_memory")
_OPEN_UNIT = ("beta", "c1")   # line-search factors in (0, 1)
_TYPES = {"OT_DOUBLE": "a number", "OT_INT": "a whole number", "OT_BOOL": "true or false", "OT_STRING": "a string"}


def option_problem(key: str, value) -> str | None:
    """What is wrong with the ``sqpmethod`` option ``key = value``, in a few words; None if nothing."""
    names = ca.nlpsol_options("sqpmethod")
    if key in _FORCED:
        return "is set by cxopt (the solver is always silent)"
    if key not in names:
        return ("is not one of CasADi's sqpmethod options (its general solver options, e.g. "
                "print_time, are set by cxopt)")
    kind = ca.nlpsol_option_type("sqpmethod", key)
    if kind not in _TYPES:
        return f"cannot be set from a formulation (its type is {kind})"
    ok = {"OT_DOUBLE": isinstance(value, (int, float)) and not isinstance(value, bool),
          "OT_INT": isinstance(value, int) and not isinstance(value, bool),
          "OT_BOOL": isinstance(value, bool), "OT_STRING": isinstance(value, str)}[kind]
    if not ok:
        return f"must be {_TYPES[kind]}, got {value!r}"
    if key in _REFUSED and value in _REFUSED[key]:
        return (f"{value!r} is refused: CasADi {ca.__version__}'s sqpmethod fails every solve with it "
                f"(one of {', '.join(_CHOICES[key])})")
    if key in _CHOICES and value not in _CHOICES[key]:
        return f"must be one of {', '.join(_CHOICES[key])}, got {value!r}"
    if kind in ("OT_DOUBLE", "OT_INT"):
        if not math.isfinite(value) or value < 0:
            return f"must be a finite number ≥ 0, got {value!r}"
        if kind == "OT_INT" and value > 2**31 - 1:
            return f"must be at most {2**31 - 1}, got {value!r}"
        if key in _AT_LEAST_ONE and value < 1:
            return f"must be at least 1, got {value!r}"
        if key in _OPEN_UNIT and not 0 < value < 1:
            return f"must be between 0 and 1 (exclusive), got {value!r}"
    return None


def make_sqp(compiled, options: dict) -> ca.Function:
    """The SQP solver of ``compiled`` (:class:`~cxopt.nlp.compile.CompiledNLP`) with
    ``options`` over :data:`SQP_DEFAULTS`; called like the Ipopt solver (x0, p, lbx, ubx, lbg, ubg)."""
    opts = {**SQP_DEFAULTS, **options}
    if opts["convexify_strategy"] == "none":
        del opts["convexify_strategy"]
    o = compiled.derivative_oracles()
    nlp = compiled.nlp
    X, P = ca.MX.sym("x", nlp["x"].sparsity()), ca.MX.sym("p", nlp["p"].sparsity())
    f, grad = o["grad_f"](X, P)
    g, jac = o["jac_g"](X, P)
    jac_fg = ca.Function("nlp_jac_fg", [X, P], [f, grad.T, g, jac], ["x", "p"], ["f", "jac_f_x", "g", "jac_g_x"])
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", nlp["g"].numel(), 1)
    upper = o["hess_lag"](X, P, lam_f, lam_g)           # Ipopt's triangle; sqpmethod needs it whole
    hess = ca.Function("nlp_hess_l", [X, P, lam_f, lam_g], [upper + upper.T - ca.diag(ca.diag(upper))],
                       ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])
    return ca.nlpsol(NAME, "sqpmethod", nlp, {
        **opts, "qpsol_options": QP_OPTIONS.get(opts["qpsol"], {}), "jac_fg": jac_fg, "hess_lag": hess,
        "print_header": False, "print_iteration": False, "print_status": False,
        "print_time": False, "error_on_fail": False, "calc_lam_p": False})
