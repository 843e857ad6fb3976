"""cxopt compare: both sides measured on the same instance; the scaling study's pieces."""

from __future__ import annotations

import json

import pytest

from cxopt.cli import main
from cxopt.compare.counting import count_set_tests
from cxopt.compare.sides import grid_side
from cxopt.compare.trials import grid_trial, run_trial
from cxopt.compare.variants import all_variants
from cxopt.instance import load_instance
from cxopt.sets.payload import PayloadCollision

INSTANCE = "paper_utah_mit_sphere"


def test_counting_counts_and_restores():
    original = PayloadCollision.__dict__["contains"]
    from cxopt.configuration import Configuration

    inst = load_instance(INSTANCE)
    cfg = Configuration.nominal(inst)
    s = PayloadCollision(inst, "thumb", 0)
    with count_set_tests() as counts:
        s.contains(cfg)
        s.contains(cfg)
    s.contains(cfg)
    assert counts == {"PayloadCollision": 2}
    assert PayloadCollision.__dict__["contains"] is original


def test_counting_sees_the_warm_starts_quality_tests():
    from cxopt.pipeline import WarmStarter

    inst = load_instance(INSTANCE)
    ws = WarmStarter(inst)
    with count_set_tests() as counts:
        starts = ws.starts(5, seed=0)
    assert 0 < counts["QualityAtLeast"]                  # exact Q of candidates (bounds not counted)
    assert len(starts) == 5


def test_grid_side_on_the_paper_instance():
    side = grid_side(load_instance(INSTANCE), "10", top=10)
    assert side.status == "ok" and len(side.reported) == 10
    assert side.best_reported_q == pytest.approx(0.4275, abs=1e-3)     # the grid's own ranking
    assert side.set_tests > 458                                          # ≥ the decomposed cells evaluated
    assert max(r.penetration for r in side.reported) > 1e-3              # grid nodes penetrate the ball


def test_variants_span_2_to_22_dimensions(tmp_path):
    dims = {}
    for v in all_variants():
        inst = load_instance(v.write(tmp_path))
        assert inst.cx_dim == v.dim
        dims.setdefault(v.hand, []).append(v.dim)
    assert all(min(d) == 2 and max(d) == 22 for d in dims.values())


def test_grid_trial_in_a_budgeted_process(tmp_path):
    v = next(v for v in all_variants() if v.hand == "utah_mit" and v.dim == 2)
    out = run_trial(grid_trial, {"path": str(v.write(tmp_path)), "budget": 20.0, "resolution": 10})
    assert out["status"] == "ok" and out["candidates"] >= 1 and out["search_time"] < 20.0


def test_compare_cli_writes_table_json_and_plot(tmp_path, capsys):
    out = tmp_path / "cmp"
    assert main(["compare", INSTANCE, "--starts", "3", "--out", str(out)]) == 0
    d = json.loads((out / f"{INSTANCE}.json").read_text())
    solver = d["solver"]
    assert solver["distinct"] >= 1 and solver["reported"]
    tol = load_instance(INSTANCE).thresholds
    for r in solver["reported"]:                                  # verified: within the tolerances
        assert r["verified"] and r["penetration"] <= tol.penetration_tolerance and r["gap"] <= tol.contact_tolerance
    assert (out / f"{INSTANCE}_best_k.png").stat().st_size > 1000
    text = (out / "compare.md").read_text()
    assert "Regenerate: `cxopt compare paper_utah_mit_sphere" in text and "| distinct verified grasps |" in text


def test_compare_cli_unknown_instance_exit_2(capsys):
    assert main(["compare", "nope"]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_resolution_study_rows_at_two_resolutions(tmp_path):
    from cxopt.compare.resolution import plot, study, table

    rows = study(INSTANCE, [6, 10], starts=0)                  # grid rows only: no NLP build
    assert [r["resolution"] for r in rows] == [6, 10] and all(r["method"] == "grid" for r in rows)
    for r in rows:
        assert r["grasps"] >= r["verified"] >= 0 and r["time"] > 0
        if r["best_q"] is not None:
            assert r["best_pen"] >= 0
        if r["best_verified_q"] is not None:
            assert r["best_verified_q"] <= r["best_q"] and r["best_verified_pen"] >= 0
    assert rows[1]["best_q"] == pytest.approx(0.4275, abs=1e-3)            # the paper's resolution
    assert rows[1]["best_pen"] > 1e-3 and rows[1]["verified"] == 0         # ...penetrates, none verified
    assert table(rows).count("\n| grid N=") == 2
    assert plot(rows, tmp_path / "r.png").stat().st_size > 0
