"""cxopt's dense SQP (``solver.method = "dense_sqp"``, :mod:`cxopt.nlp.dense_sqp`) and a
formulation's ``solver.fallback`` (``adequate_geometry``: the geometry first, ``adequate`` where
the grasp falls short), on the paper instance."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cxopt.errors import FormulationError
from cxopt.nlp.contacts import contact_set
from cxopt.nlp.dense_sqp import option_problem
from cxopt.nlp.formulation import load_formulation
from cxopt.pipeline.run import Pipeline, run

PAPER = "paper_utah_mit_sphere"


@pytest.fixture(scope="module")
def pipe():
    return Pipeline(PAPER, "adequate_geometry", 16, 0)


def _start(pipe, i):
    w = pipe.starts[i]
    return pipe.space.point(w.x), w.contacts


def test_dense_sqp_reaches_ipopts_points_on_the_same_programme(pipe):
    """From the same starts, the dense SQP converges (its own status and iterations) to the
    point Ipopt finds on the same programme within 2 mrad, its rows met to 10⁻⁴; the variables
    the programme does not use (the forces: no quality set) stay where they start."""
    nlp = pipe.nlp
    forces = nlp.layout.groups["f"].cols
    for i in range(4):
        x, contacts = _start(pipe, i)
        b = nlp.solve(x, contacts=contacts)
        a = nlp.solve(x, {"max_iter": 100}, contacts=contacts)          # options: Ipopt runs
        assert [ph["solver"] for ph in b.phases] == ["dense_sqp"] and [ph["solver"] for ph in a.phases] == ["ipopt"]
        assert a.success and b.success and b.status == "Solve_Succeeded" and b.iterations > 0
        assert np.abs(a.x - b.x).max() < 2e-3
        assert b.max_residual <= 1e-4
        start = nlp._full_start(nlp.start_vector(x), nlp._setting(contact_set(nlp.instance, contacts), False))
        assert np.array_equal(b.z[forces.start:forces.stop], start[forces.start:forces.stop])


def test_a_failed_dense_sqp_solve_is_solved_again_by_ipopt(pipe):
    """At its iteration limit the dense SQP hands the start to Ipopt with the formulation's
    options: both runs in ``phases``, the status Ipopt's, the iterations summed."""
    short = dataclasses.replace(pipe.nlp.formulation, sqp={**pipe.nlp.formulation.sqp, "max_iter": 1})
    nlp = type(pipe.nlp)(pipe.nlp.compiled, formulation=short)
    x, contacts = _start(pipe, 0)
    res = nlp.solve(x, contacts=contacts)
    assert [(ph["solver"], ph["phase"]) for ph in res.phases] == [("dense_sqp", "fixed (sqp)"), ("ipopt", "fixed")]
    assert res.phases[0]["status"] == "Maximum_Iterations_Exceeded" and res.phases[0]["iterations"] == 1
    assert res.success and res.status == res.phases[1]["status"]
    assert res.iterations == res.phases[0]["iterations"] + res.phases[1]["iterations"]


def test_the_pipeline_marks_the_dense_sqp_and_checks_the_floor(pipe):
    """Every paper start verifies under ``adequate_geometry`` with its exact Q ≥ max(Q_min,
    quality_floor), solved by the dense SQP alone (seed 0: 16 of 16, 12 distinct)."""
    rep = run(PAPER, "adequate_geometry", 16, 0)
    assert all(a.passed for a in rep.attempts) and len(rep.grasps) >= 10
    assert all(a.solver_status == "Solve_Succeeded (dense SQP)" for a in rep.attempts)
    assert all(a.grasp.solver["solvers"] == ["dense_sqp"] for a in rep.attempts)
    assert min(g.quality["value"] for g in rep.grasps) >= 0.01
    assert max(g.quality["value"] for g in rep.grasps) > 0.2


def test_a_grasp_under_the_floor_is_solved_again_by_the_fallback(tmp_path):
    """A floor no grasp reaches: the start's grasp fails on it and is solved again by
    ``adequate`` (under its own rules: its σ row at its own floor), the first try kept in
    ``fallback_from``, the times and iterations summed, the fallback's build listed once."""
    text = load_formulation("adequate_geometry").path.read_text().replace("quality_floor = 0.01", "quality_floor = 0.9")
    f = tmp_path / "floor.toml"
    f.write_text(text)
    p = Pipeline(PAPER, f, 2, 0)
    a = p.attempt(0)
    first = a.grasp.solver["fallback_from"]
    assert first["formulation"] == "adequate_geometry" and first["solvers"] == ["dense_sqp"]
    assert any("under max(Q_min, quality_floor) = 0.9000" in r for r in first["reasons"])
    assert a.grasp.solver["formulation"] == "adequate" and a.grasp.solver["solvers"][0] == "ipopt"
    assert a.time > first["time"] and a.iterations > first["iterations"]
    assert a.solver_status.endswith(", fallback adequate")
    assert "build" in p.timings and not p.fallback.timings.get("build")


def test_no_floor_without_a_fallback(tmp_path):
    """The floor is a fallback formulation's rule: without ``fallback`` the verifier's Q > 0 holds."""
    text = (load_formulation("adequate_geometry").path.read_text()
            .replace("quality_floor = 0.01", "quality_floor = 0.9").replace('fallback = "adequate"', ""))
    f = tmp_path / "nofloor.toml"
    f.write_text(text)
    p = Pipeline(PAPER, f, 2, 0)
    assert p.quality_floor is None and p.fallback is None
    assert p.attempt(0).verified


@pytest.mark.parametrize("key, value, words", [
    ("max_iter", 0, "whole number ≥ 1"), ("max_iter", 2.5, "whole number ≥ 1"), ("max_iter", True, "whole number"),
    ("tol_pr", 0.0, "number > 0"), ("tol_du", "1e-3", "number > 0"), ("qpsol", "proxqp", "not an option"),
])
def test_dense_sqp_options_are_checked(tmp_path, key, value, words):
    assert words in option_problem(key, value)
    text = load_formulation("adequate_geometry").path.read_text()
    head, rest = text.split("[sqp]\n")
    toml = {True: "true", "1e-3": '"1e-3"', "proxqp": '"proxqp"'}.get(value, repr(value))
    text = head + f"[sqp]\n{key} = {toml}\n\n[ipopt]" + rest.split("[ipopt]", 1)[1]
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(FormulationError, match=f"sqp.{key}"):
        load_formulation(f)


@pytest.mark.parametrize("fallback, words", [
    ("no_such_formulation", "does not load"), ("adequate_geometry", "fallback of its own"),
])
def test_a_bad_fallback_is_the_files_error(tmp_path, fallback, words):
    text = load_formulation("adequate_geometry").path.read_text().replace('fallback = "adequate"', f'fallback = "{fallback}"')
    f = tmp_path / "fb.toml"
    f.write_text(text)
    with pytest.raises(FormulationError, match="solver.fallback") as e:
        load_formulation(f)
    assert words in str(e.value)


def test_the_fallback_is_part_of_the_settings_not_of_the_programme(tmp_path):
    """Another fallback changes the settings key (other grasps), not the programme's key."""
    base = load_formulation("adequate_geometry")
    f = tmp_path / "other.toml"
    f.write_text(base.path.read_text().replace('fallback = "adequate"', 'fallback = "optimal"'))
    other = load_formulation(f)
    assert other.key == base.key and other.settings_key != base.settings_key
    assert base.fallback == "adequate"


@pytest.mark.parametrize("text, where", [
    ('[solver]\nmethod = "dense_sqp"\n[sqp]\nmax_iter = 0\n', "sqp.max_iter"),
    ('[solver]\nfallback = "no_such_formulation"\n', "solver.fallback"),
])
def test_cli_refuses_a_bad_solver_table_in_one_line(tmp_path, capsys, text, where):
    """``cxopt solve`` with a bad dense SQP option or fallback: one line naming the file and the
    key, exit 2, before any work."""
    from cxopt.cli import main

    form = tmp_path / "f.toml"
    form.write_text(text)
    assert main(["solve", "--starts", "1", "--formulation", str(form)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{form}: {where}:" in err[0], err
