"""The study commands behind results/ pages, each run at its smallest size: they run, write their
tables, and the numbers they share with the committed pages agree (the paper instance's grid at
N = 10 and its solver grasps; the surrogate's certificate)."""

from __future__ import annotations

import re

import pytest


def _rows(text: str) -> list[list[str]]:
    """The cells of every Markdown table row of ``text``."""
    return [[c.strip() for c in line.strip().strip("|").split("|")] for line in text.splitlines()
            if line.startswith("|") and not re.match(r"^\|[\s:|-]+\|$", line.strip())]


def test_grid_scaling_study_runs_the_paper_case(tmp_path):
    """``python -m cxopt.grid.scaling --only 0``: the paper's case at N = 10, its 90 survivors and
    best grid Q 0.427 (results/grid_resolution.md's N = 10 row)."""
    from cxopt.grid.scaling import main

    out = tmp_path / "scaling.md"
    assert main(["--only", "0", "--out", str(out)]) == 0
    row = next(r for r in _rows(out.read_text()) if r[0] == "2f×2j (paper)")
    assert row[1:4] == ["10", "4", "4"] and row[9] == "90" and row[-1] == "0.427"


def test_compare_scaling_study_runs_its_smallest_case(tmp_path):
    """``python -m cxopt.compare.scaling --dims 2``: grid and solver rows on the 2-D Utah/MIT case
    (the paper's instance), the solver's best verified Q that of ``cxopt solve``'s best grasp."""
    from cxopt.compare.scaling import main

    out = tmp_path / "compare_scaling.md"
    assert main(["--budget", "10", "--starts", "2", "--dims", "2", "--hands", "utah_mit", "--out", str(out)]) == 0
    rows = [r for r in _rows(out.read_text()) if r[0] == "utah_mit" and r[1] == "2"]
    grid = next(r for r in rows if r[3].startswith("grid"))
    solver = next(r for r in rows if r[3] == "solver")
    assert grid[7] == "0.4275" and solver[6] == "0.2676" and solver[-1] == "ok"
    assert (tmp_path / "compare_scaling.json").is_file()


def test_surrogate_study_certifies_every_grasp(tmp_path):
    """``python -m cxopt.nlp.surrogate_study`` on 20 grasps of the paper instance: σ* ≤ Q1 on every
    grasp (the certificate) and a rank correlation as high as results/surrogate_ranking.md's."""
    from cxopt.nlp.surrogate_study import main

    out = tmp_path / "ranking.md"
    assert main(["--instances", "paper_utah_mit_sphere", "--grasps", "20", "--out", str(out)]) == 0
    row = next(r for r in _rows(out.read_text()) if r[0] == "paper_utah_mit_sphere")
    # the σ* solve at a fixed configuration ends at Ipopt's 100 iterations on a grasp or two of
    # these 20, which ones with the rounding of the feasible solves before it (a Jacobian exact
    # to 3·10⁻¹⁷ either way moved two of them past it): such a grasp is left out of the table
    assert int(row[2]) >= 18 and float(row[4]) > 0.9 and row[10] == "1.000"


def test_timing_study_prints_its_rows(capsys):
    """``python -m cxopt.nlp.timing``: one row per variant, every start solved."""
    from cxopt.nlp.timing import main

    assert main(["--starts", "2", "--variants", "exact", "nojit", "--", "paper_utah_mit_sphere"]) == 0
    rows = [r for r in _rows(capsys.readouterr().out) if r[0] == "paper_utah_mit_sphere"]
    assert [r[1] for r in rows] == ["exact (sampler)", "nojit (sampler)"]
    assert all(r[4] == r[5] == "2" for r in rows)


def test_geometry_measure_finds_every_deviation_within_its_tolerance(tmp_path, capsys):
    """``python -m cxopt.geometry.measure`` (YCB meshes left out): every shape's largest sampled
    deviation of the smooth from the exact distance is within its ``smooth_tolerance``."""
    from cxopt.geometry.measure import main

    assert main(["--n", "200", "--ycb", str(tmp_path)]) == 0
    rows = [r for r in _rows(capsys.readouterr().out) if r[0] != "shape"]
    assert len(rows) >= 8
    for label, tol, dev, *_ in rows:
        assert float(dev) <= float(tol) + 1e-12, label      # a plane: 0 and rounding


@pytest.mark.parametrize("module", ["cxopt.grid.reproduce", "cxopt.compare.study", "cxopt.batch.bench"])
def test_the_longer_studies_parse_their_options(module, capsys):
    """The studies too long for the suite at least start: ``--help`` exits 0 with a usage line."""
    import importlib

    with pytest.raises(SystemExit) as exc:
        importlib.import_module(module).main(["--help"])
    assert exc.value.code == 0 and "usage:" in capsys.readouterr().out
