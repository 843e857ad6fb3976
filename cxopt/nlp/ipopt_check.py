"""Ipopt options checked by Ipopt itself, one at a time, on a one-variable problem.

CasADi passes options through to Ipopt, which rejects a bad one only when the solver object is
created, with a ``RuntimeError`` that does not say which option ("Invalid options were
detected by Ipopt") and prints the reason on stdout. :func:`option_problem` creates a solver of
``min x²`` with the one option (about a millisecond; remembered per value) and turns Ipopt's
complaint into a few words: an unknown option, a value of the wrong type, or a value outside
the option's range or list (Ipopt's own range, e.g. ``0 < tol <= +inf``). A float with a
fraction for an integer option (which CasADi would truncate) is a wrong type too, and so is a
whole number beyond Ipopt's 32-bit integers (which CasADi would wrap: ``max_iter = 2**40`` ran
0 iterations); a NaN or an infinity is no number for any option (Ipopt would take ``tol = nan``
and stop at once).
"""

from __future__ import annotations

import contextlib
import io
import math
import re

from ..values import is_finite, shown

_PROBLEMS: dict[tuple[str, str, str], str | None] = {}
_TYPES = {"is_int()": "a whole number", "is_double()": "a number", "is_string()": "a string"}
INT_MIN, INT_MAX = -2**31, 2**31 - 1         # Ipopt's integer options are C ints


def _create(key: str, value) -> tuple[str, str]:
    """(CasADi's error text, Ipopt's stdout) of creating a solver with ``key = value`` ("" if fine)."""
    import casadi as ca

    x = ca.SX.sym("x")
    out = io.StringIO()
    with contextlib.redirect_stdout(out):        # Ipopt prints its reason through CasADi's stdout
        try:
            ca.nlpsol("cxopt_option_check", "ipopt", {"x": x, "f": x * x},
                      {"ipopt": {key: value, "print_level": 0, "sb": "yes"}, "print_time": False})
            return "", out.getvalue()
        except RuntimeError as exc:
            return str(exc), out.getvalue()


def _invalid_setting(key: str, value, printed: str) -> str:
    """Ipopt's documentation of ``key`` (printed after its complaint) as a valid range or list."""
    lines = printed.splitlines()
    if "Valid Settings:" in lines:
        start = lines.index("Valid Settings:") + 1
        names = [ln.split()[0] for ln in lines[start:] if ln.startswith("\t") and ln.split()]
        if names:
            return f"{shown(value)} is not a valid setting (one of {', '.join(names)})"
    for ln in lines:
        m = re.fullmatch(r"\s*(\S+ <=? )\(.*\)( <=? \S+)\s*", ln)
        if m:
            return f"{shown(value)} is not a valid setting (Ipopt needs {m.group(1)}{key}{m.group(2)})"
    return f"{shown(value)} is not a valid setting"


def option_problem(key: str, value) -> str | None:
    """What Ipopt finds wrong with the option ``key = value``, in a few words; None if nothing."""
    memo = (key, type(value).__name__, repr(value))
    if memo in _PROBLEMS:
        return _PROBLEMS[memo]
    problem = _number_problem(key, value)
    if problem is not None:
        _PROBLEMS[memo] = problem
        return problem
    error, printed = _create(key, value)
    if "No such IPOPT option" in error:
        problem = "not an Ipopt option"
    elif isinstance(value, bool):            # CasADi would pass true/false on as 1/0
        problem = f"must be a number or a string, got {str(value).lower()} (Ipopt's yes/no options take \"yes\" or \"no\")"
    elif "type mismatch" in error:
        kind = next((v for k, v in _TYPES.items() if k in error), "another type")
        problem = f"must be {kind}, got {shown(value)}"
    elif "is not a valid setting" in printed:
        problem = _invalid_setting(key, value, printed)
    elif error:
        problem = f"Ipopt rejects {shown(value)} ({error.strip().splitlines()[-1]})"
    elif isinstance(value, float) and not value.is_integer() and "is_int()" in _create(key, "")[0]:
        problem = f"must be a whole number, got {shown(value)}"
    _PROBLEMS[memo] = problem
    return problem


def _number_problem(key: str, value) -> str | None:
    """What CasADi would pass on to Ipopt wrong (None if nothing, or not a number option): a
    NaN or an infinity, an integer no float holds, a whole number outside
    [:data:`INT_MIN`, :data:`INT_MAX`] for an integer option."""
    big = isinstance(value, int) and not isinstance(value, bool) and not INT_MIN <= value <= INT_MAX
    if not (big or isinstance(value, float) and not math.isfinite(value)):
        return None
    error = _create(key, "")[0]                  # a number option refuses a string: its type
    if "No such IPOPT option" in error:
        return "not an Ipopt option"
    if "type mismatch" not in error:             # a string option: the type check says so
        return None
    if big and "is_int()" in error:
        return f"must be a whole number from {INT_MIN} to {INT_MAX} (Ipopt's integers), got {shown(value)}"
    if not is_finite(value):
        return f"must be a finite number, got {shown(value)}"
    return None


def check_options(options: dict, fail) -> None:
    """Check every option of ``options``; ``fail(key, problem)`` raises for the first bad one."""
    for key, value in options.items():
        problem = option_problem(key, value)
        if problem is not None:
            fail(key, problem)


_TABLES = ("ipopt_retry_mesh", "ipopt_retry", "ipopt_mesh", "ipopt")   # the last one given wins


def raise_for_options(options: dict, formulation) -> None:
    """After Ipopt refused ``options`` (creating a solver raised): a
    :class:`~cxopt.errors.FormulationError` naming ``formulation``'s file and the table and key
    of the first bad option (``options.KEY`` for one the caller gave in code); returns when
    every option is fine (the error was something else)."""
    from ..errors import FormulationError

    for key, value in options.items():
        problem = option_problem(key, value)
        if problem is not None:
            table = next((t for t in _TABLES if getattr(formulation, t, {}).get(key) == value), "options")
            raise FormulationError(_source(formulation), f"{table}.{key}", problem)


HSL_SOLVERS = ("ma27", "ma57", "ma77", "ma86", "ma97")   # need HSL's libhsl at run time


def invalid_option_problem(retry: bool) -> str:
    """What a formulation's error says when Ipopt ended ``Invalid_Option`` (``retry``: the
    retry's options, ``[ipopt_retry]`` over ``[ipopt]``)."""
    return ("Ipopt refused an option (Invalid_Option): a linear_solver whose library (HSL's libhsl) "
            "is not installed, an option value out of its range, or options it refuses together "
            "(mehrotra_algorithm with monotone μ" + (", the retry's [ipopt_retry] over [ipopt])" if retry else ")"))


_SETS: dict[str, bool] = {}


def option_set_runs(options: dict) -> bool:
    """Ipopt runs with all of ``options`` together (one tiny solve, remembered per set): some
    pairs are refused only when a solve starts (``Invalid_Option``; e.g. mehrotra_algorithm
    with monotone μ), which a formulation solved by SQP first would meet only after an SQP
    failure, in the middle of a run."""
    key = repr(sorted(options.items()))
    if key not in _SETS:
        import casadi as ca

        x = ca.SX.sym("x")
        probe = ca.nlpsol("option_set_probe", "ipopt", {"x": x, "f": (x - 1) ** 2},
                          {"ipopt": {**options, "print_level": 0, "sb": "yes"},
                           "print_time": False, "error_on_fail": False})
        probe(x0=0.0)
        _SETS[key] = probe.stats().get("return_status") != "Invalid_Option"
    return _SETS[key]


def linear_solver_loads(name: str) -> bool:
    """Ipopt can run with linear solver ``name`` here (one tiny solve, once a process)."""
    return option_set_runs({"linear_solver": name})


def check_linear_solvers(formulation) -> None:
    """A :class:`~cxopt.errors.FormulationError` naming the table and key of an HSL linear
    solver in ``formulation`` whose library is not installed, before any solve: Ipopt would end
    every solve that uses it ``Invalid_Option`` (a retry's only when some first solve fails)."""
    from ..errors import FormulationError

    for table in _TABLES:
        name = getattr(formulation, table, {}).get("linear_solver")
        if name in HSL_SOLVERS and not linear_solver_loads(name):
            raise FormulationError(_source(formulation), f"{table}.linear_solver",
                                   f"{name!r} needs HSL's library (libhsl), which is not installed here "
                                   "(Ipopt ends every solve Invalid_Option): use mumps or spral")


def _source(formulation):
    """What a formulation's error names: its file, or its name when it has none."""
    return getattr(formulation, "path", None) or getattr(formulation, "name", None)
