"""The SQP solver (``solver.method = "sqp"``, :mod:`cxopt.nlp.sqp`): the same grasps as Ipopt
on the paper instance, Ipopt after a failed SQP solve, its options checked where it is made."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cxopt.errors import FormulationError
from cxopt.nlp.formulation import load_formulation
from cxopt.nlp.sqp import option_problem
from cxopt.pipeline.run import Pipeline, run


@pytest.fixture(scope="module")
def pipes():
    """The paper instance under ``adequate`` and ``adequate_sqp``: one compiled programme, the same starts."""
    ipopt = Pipeline("paper_utah_mit_sphere", "adequate", 16, 0)
    sqp = Pipeline("paper_utah_mit_sphere", "adequate_sqp", 16, 0)
    return ipopt, sqp


def _start(pipe, i):
    w = pipe.starts[i]
    return pipe.space.point(w.x), w.contacts


def test_sqp_solves_the_paper_starts_to_ipopts_points(pipes):
    """From the same starts, SQP converges (its own status, iterations in ``phases``) to Ipopt's
    points within 2 mrad, its rows met as tightly."""
    ipopt, sqp = pipes
    assert sqp.nlp.formulation.key == ipopt.nlp.formulation.key     # one programme: only the solver differs
    for i in range(4):
        x, contacts = _start(sqp, i)
        a, b = ipopt.nlp.solve(x, contacts=contacts), sqp.nlp.solve(x, contacts=contacts)
        assert a.success and b.success and b.status == "Solve_Succeeded"
        assert [ph["solver"] for ph in a.phases] == ["ipopt"] and [ph["solver"] for ph in b.phases] == ["sqp"]
        assert b.iterations == b.phases[0]["iterations"] > 0
        assert np.abs(a.x - b.x).max() < 2e-3
        assert b.max_residual <= 1e-4 and a.max_residual <= 1e-4
        assert abs(a.objective - b.objective) <= 1e-3 * max(1.0, abs(a.objective))


def test_a_failed_sqp_solve_is_solved_again_by_ipopt(pipes):
    """An SQP stopped at its iteration limit: the start is solved by Ipopt with the formulation's
    options, both runs in ``phases``, the status and success Ipopt's, the iterations summed."""
    ipopt, sqp = pipes
    short = dataclasses.replace(sqp.nlp.formulation, sqp={**sqp.nlp.formulation.sqp, "max_iter": 1})
    nlp = type(sqp.nlp)(sqp.nlp.compiled, formulation=short)
    x, contacts = _start(sqp, 0)
    res = nlp.solve(x, contacts=contacts)
    assert [(ph["solver"], ph["phase"]) for ph in res.phases] == [("sqp", "fixed (sqp)"), ("ipopt", "fixed")]
    assert res.phases[0]["status"] == "Maximum_Iterations_Exceeded"
    assert res.success and res.status == res.phases[1]["status"] == "Solve_Succeeded"
    assert res.iterations == res.phases[0]["iterations"] + res.phases[1]["iterations"]
    alone = ipopt.nlp.solve(x, contacts=contacts)
    assert np.abs(res.x - alone.x).max() < 1e-9            # Ipopt's solve from the same start


def test_ipopt_options_of_one_call_go_to_ipopt(pipes):
    """``options`` given to a solve (the pipeline's refinement) are Ipopt's: that call runs Ipopt."""
    _, sqp = pipes
    x, contacts = _start(sqp, 0)
    res = sqp.nlp.solve(x, {"max_iter": 50}, contacts=contacts)
    assert [ph["solver"] for ph in res.phases] == ["ipopt"]


def test_the_pipeline_under_sqp_verifies_as_under_ipopt():
    """``adequate_sqp`` on the paper instance: every start converges, ≥ 12 of 16 by the SQP
    itself (16 measured; with CasADi's tighter default tolerances one stopped at
    Search_Direction_Becomes_Too_Small and Ipopt solved it), ≥ 10 verified (12 under
    ``adequate``, seed 0); the grasp records name the solvers."""
    rep = run("paper_utah_mit_sphere", "adequate_sqp", 16, 0)
    assert sum(a.verified for a in rep.attempts) >= 10
    assert all(a.status == "Solve_Succeeded" for a in rep.attempts)
    runs = [a.grasp.solver["solvers"] for a in rep.attempts]
    assert all(r in (["sqp"], ["sqp", "ipopt"]) for r in runs) and runs.count(["sqp"]) >= 12
    assert max(g.quality["value"] for g in rep.grasps) > 0.2


def test_bad_solver_settings_given_in_code_fail_where_the_solver_is_made(pipes):
    """A Formulation made in code skips the file's checks: a bad method or SQP option is a
    FormulationError naming the key when the SQP is made, not a CasADi traceback."""
    _, sqp = pipes
    x, contacts = _start(sqp, 0)
    for change, key in (({"solver": "snopt"}, "solver.method"), ({"sqp": {"qpsol": "gurobi"}}, "sqp.qpsol")):
        form = dataclasses.replace(sqp.nlp.formulation, **change)
        with pytest.raises(FormulationError) as err:
            type(sqp.nlp)(sqp.nlp.compiled, formulation=form).solve(x, contacts=contacts)
        assert err.value.key == key


def test_every_shipped_sqp_option_passes_the_check():
    from cxopt.nlp.formulation import formulation_names
    from cxopt.nlp.sqp import SQP_DEFAULTS

    for opts in [load_formulation(n).sqp for n in formulation_names()] + [SQP_DEFAULTS]:
        assert all(option_problem(k, v) is None for k, v in opts.items())
    assert "whole number" in option_problem("max_iter", 2.5)
    assert "set by cxopt" in option_problem("print_status", True)


def _paper_form(tmp_path, base: str, extra: str):
    path = tmp_path / f"{base}_sqp.toml"
    from cxopt.paths import formulations_dir

    path.write_text((formulations_dir() / f"{base}.toml").read_text() + extra)
    return load_formulation(path)


def test_the_solver_choosing_contacts_falls_back_to_ipopt_too(tmp_path):
    """``complementarity``: a failed SQP solve is solved again by Ipopt; ``both``: the first
    phase is Ipopt's (its options are), the polish SQP first."""
    from cxopt.instance import load_instance
    from cxopt.nlp import build_nlp

    inst = load_instance("paper_utah_mit_sphere")
    pipe = Pipeline(inst, "adequate", 16, 0)
    x, contacts = _start(pipe, 0)
    sqp = '\n[solver]\nmethod = "sqp"\n[sqp]\nmax_iter = 1\n'
    form = _paper_form(tmp_path, "free_contacts", sqp)
    comp = dataclasses.replace(form, contacts="complementarity")
    res = build_nlp(inst, comp, jit=False).solve(x)
    assert [(ph["solver"], ph["phase"]) for ph in res.phases] == [("sqp", "complementarity (sqp)"),
                                                                  ("ipopt", "complementarity")]
    both = build_nlp(inst, form, jit=False).solve(x)
    assert [ph["solver"] for ph in both.phases][:2] == ["ipopt", "sqp"]
    assert both.phases[1]["phase"] == "fixed (sqp)" and both.phases[2]["solver"] == "ipopt"


def test_ipopt_options_refused_together_fail_before_any_sqp_solve(tmp_path):
    """Under SQP, Ipopt runs only after an SQP failure: a pair of Ipopt options it refuses
    together (Invalid_Option only when a solve starts) is the file's error when the NLP is built."""
    from cxopt.nlp import build_nlp

    form = _paper_form(tmp_path, "adequate_sqp", "")
    bad = dataclasses.replace(form, ipopt={**form.ipopt, "mu_strategy": "monotone", "mehrotra_algorithm": "yes"})
    with pytest.raises(FormulationError) as err:
        build_nlp("paper_utah_mit_sphere", bad, jit=False, cache=False)
    assert err.value.key == "ipopt" and "Invalid_Option" in err.value.problem
    retry = dataclasses.replace(form, ipopt_retry={"mu_strategy": "monotone", "mehrotra_algorithm": "yes"})
    with pytest.raises(FormulationError) as err:
        build_nlp("paper_utah_mit_sphere", retry, jit=False, cache=False)
    assert err.value.key == "ipopt_retry"
    # also when the bad formulation shares a programme (and its SQP) already built for a good one
    from cxopt.instance import load_instance

    inst = load_instance("paper_utah_mit_sphere")
    build_nlp(inst, form, jit=False)
    with pytest.raises(FormulationError) as err:
        build_nlp(inst, bad, jit=False)
    assert err.value.key == "ipopt"


def test_no_shift_is_cxopts_none(pipes):
    """``convexify_strategy = "none"`` leaves CasADi's option out (it takes no such value): the
    unshifted SQP, which solves the paper instance's first start too."""
    _, sqp = pipes
    form = dataclasses.replace(sqp.nlp.formulation, sqp={**sqp.nlp.formulation.sqp, "convexify_strategy": "none"})
    x, contacts = _start(sqp, 0)
    res = type(sqp.nlp)(sqp.nlp.compiled, formulation=form).solve(x, contacts=contacts)
    assert res.success and [ph["solver"] for ph in res.phases] == ["sqp"]
