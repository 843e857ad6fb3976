"""The grid baseline: decomposition = full product grid, counts, result file, CLI errors."""

from __future__ import annotations

import itertools
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cxopt.cli import main
from cxopt.cli.grid import format_summary
from cxopt.cxspace import CXSpace
from cxopt.grasp import read_grasps
from cxopt.grid.axes import GridAxes, parse_resolution
from cxopt.grid.combine import Table, join
from cxopt.grid.decompose import boundary
from cxopt.grid.result import grid_grasps
from cxopt.grid.search import run_grid
from cxopt.instance import load_instance
from cxopt.sets import FingerPairCollision, FingerSelfCollision, PayloadCollision

REPO = Path(__file__).resolve().parents[1]
COUNTS = REPO / "results" / "grid" / "paper_utah_mit_sphere" / "counts.json"


def test_boundary_is_collision_with_a_free_neighbour():
    m = np.zeros((5, 6), dtype=bool)
    m[1:4, 1:5] = True
    b = boundary(m)
    expect = m.copy()
    expect[2, 2:4] = False                                   # the interior cells
    assert (b == expect).all()
    # a full row touching a free edge is all boundary; with a periodic axis wrapping counts
    m = np.zeros((3, 4), dtype=bool)
    m[:, 0] = True
    assert boundary(m).sum() == 3
    assert boundary(np.ones((3, 3), bool)).sum() == 0
    ring = np.ones(6, bool)
    ring[3] = False
    assert boundary(ring, [True]).sum() == 2 and boundary(ring, [False]).sum() == 2


def test_join_matches_brute_force():
    rng = np.random.default_rng(0)
    counts = [3, 3, 3, 2]
    # table A over coords (0, 3), table B over (1, 3), table C over (2, 3): shared coordinate 3
    tabs = []
    for own in (0, 1, 2):
        cells = np.unique(rng.integers(0, 3, size=(6, 2)) % [counts[own], counts[3]], axis=0)
        tabs.append(Table(f"f{own}", [own, 3], cells, np.zeros(len(cells), int)))
    rows = join(tabs, counts)
    got = {tuple(r) for r in rows}
    brute = {(a, b, c) for a, b, c in itertools.product(*(range(len(t.cells)) for t in tabs))
             if tabs[0].cells[a, 1] == tabs[1].cells[b, 1] == tabs[2].cells[c, 1]}
    assert got == brute and len(rows) == len(got)


def _full_grid_reference(inst, N):
    """Ψ_pyld,i boundaries and Ψ_self on the FULL product grid, without any decomposition."""
    space = CXSpace(inst)
    axes = GridAxes(space, [N] * space.dim)
    shape = tuple(axes.counts)
    active = inst.active_fingers
    coll = {f: np.zeros(shape, bool) for f in active}
    sets = {f: PayloadCollision(inst, f, 0) for f in active}
    selfs = [FingerSelfCollision(inst, f) for f in active] + [FingerPairCollision(inst, *active)]
    cells = list(itertools.product(*(range(n) for n in shape)))
    cfgs = {}
    for cell in cells:
        cfg = space.point(axes.point(dict(enumerate(cell))))
        cfgs[cell] = cfg
        for f in active:
            coll[f][cell] = sets[f].contains(cfg)
    bnd = {f: boundary(coll[f], axes.periodic) for f in active}
    both = [c for c in cells if all(bnd[f][c] for f in active)]
    free = [c for c in both if not any(s.contains(cfgs[c]) for s in selfs)]
    return axes, both, free


def _candidate_cells(run, rows_idx):
    out = []
    for cand in rows_idx:
        x = run.x_of(int(cand))
        out.append(tuple(int(np.argmin(np.abs(run.axes.values[k] - x[k]))) for k in range(len(x))))
    return out


@pytest.mark.parametrize("free_pose", [False, True])
def test_decomposition_equals_full_product_grid(tmp_path, free_pose):
    if free_pose:   # the paper's instance with the ball's x free: fingers join on the pose axis
        text = (REPO / "instances" / "paper_utah_mit_sphere.toml").read_text()
        text = text.replace('position = [0.05, 0.0, 0.05]',
                            'position = [0.05, 0.0, 0.05]\nfree = ["x"]\n'
                            'position_lower = [0.04, 0.0, 0.05]\nposition_upper = [0.06, 0.0, 0.05]')
        path = tmp_path / "pose_free.toml"
        path.write_text(text)
        inst, N = load_instance(path), 4
    else:
        inst, N = load_instance("paper_utah_mit_sphere"), 5
    assert inst.active_fingers == ["thumb", "index"]
    axes, both, free = _full_grid_reference(inst, N)
    run = run_grid(inst, [N] * CXSpace(inst).dim, sets="paper")
    assert sorted(_candidate_cells(run, range(len(run.rows)))) == sorted(both)
    assert sorted(_candidate_cells(run, run.self_free)) == sorted(free)
    assert len(both) > 0 and len(free) < len(both)
    # the decomposed searches are lower-dimensional than the CX-space, as eqs. (7)-(11) say
    dims = {s.set: s.dim for s in run.subspaces}
    n_pose = int(free_pose)
    assert dims["payload[thumb]"] == 2 + n_pose and dims["self[thumb]"] == 2 and dims["self[thumb,index]"] == 4


def test_paper_pipeline_counts_are_deterministic_and_consistent():
    inst = load_instance("paper_utah_mit_sphere")
    a = run_grid(inst, [10] * 4, sets="paper")
    b = run_grid(inst, [10] * 4, sets="paper")
    assert a.stages == b.stages
    np.testing.assert_array_equal(a.quality, b.quality)
    c = dict(a.stages)
    assert c["grid cells (full product)"] == 10_000 and c["cells of thumb"] == c["cells of index"] == 100
    # pose frozen, palm and other fingers clear: every pair of boundary cells is a candidate
    assert c["every active finger on its boundary"] == c["boundary thumb"] * c["boundary index"]
    assert c["free of self-collision"] <= c["every active finger on its boundary"]
    assert c["with Q > 0"] + c["with Q = 0"] == c["free of self-collision"] == len(a.quality)
    if COUNTS.is_file():     # the counts published in results/paper_reproduction.md
        published = json.loads(COUNTS.read_text())["stages"]
        assert c == published


def test_grid_grasps_round_trip_and_record_penetration(tmp_path):
    inst = load_instance("paper_utah_mit_sphere")
    run = run_grid(inst, [6] * 4, sets="all")
    grasps = grid_grasps(run, top=3)
    assert grasps and [g.solver["rank"] for g in grasps] == [1, 2, 3]
    qs = [g.quality["value"] for g in grasps]
    assert qs == sorted(qs, reverse=True)
    from cxopt.grasp import write_grasps
    path = write_grasps(tmp_path / "g.json", grasps)
    back = read_grasps(path)
    assert len(back) == 3 and set(back[0].joints) == set(inst.hand.joint_names)
    for g in back:
        v = g.verification
        assert v["passed"] == (v["max_penetration"] <= inst.thresholds.penetration_tolerance and not v["reasons"])
        assert g.contacts and g.quality["measure"] == inst.quality_measure
        assert max(-c.signed_distance for c in g.contacts) == pytest.approx(v["max_penetration"])
    assert parse_resolution("thumb_proximal=3", 4, CXSpace(inst).names)[CXSpace(inst).names.index("thumb_proximal")] == 3


def test_grid_grasps_without_pregrasps_are_the_same_grasps():
    """``pregrasps=False`` (the resolution study) leaves out only the pregrasp poses."""
    inst = load_instance("paper_utah_mit_sphere")
    run = run_grid(inst, [15] * 4, sets="all")
    with_pre, without = grid_grasps(run, top=None), grid_grasps(run, top=None, pregrasps=False)
    assert any(g.verification["passed"] and g.pregrasp for g in with_pre)
    assert all(g.pregrasp == {} for g in without)
    for a, b in zip(with_pre, without, strict=True):
        assert (a.joints, a.quality, a.verification) == (b.joints, b.quality, b.verification)


def test_cli_grid_json(tmp_path, capsys):
    out = tmp_path / "g.jsonl"
    assert main(["grid", "paper_utah_mit_sphere", "--resolution", "5", "--out", str(out),
                 "--no-figures", "--json", "--top", "0"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["stages"]["cells of thumb"] == 25 and d["largest_subspace"] == 4
    assert len(read_grasps(out)) == d["stages"]["within joint limits"]


BAD = [
    ["grid", "no_such_instance"],
    ["grid", "paper_utah_mit_sphere", "--resolution", "ten"],
    ["grid", "paper_utah_mit_sphere", "--resolution", "3,3"],
    ["grid", "paper_utah_mit_sphere", "--resolution", "0"],
    ["grid", "paper_utah_mit_sphere", "--resolution", "nope=3"],
    ["grid", "paper_utah_mit_sphere", "--sets", "some"],
    ["grid", "paper_utah_mit_sphere", "--out", "grasps.txt"],
    ["grid", "paper_utah_mit_sphere", "--top", "-1"],
    ["grid", "paper_utah_mit_sphere", "--resolution", "thumb_proximal=4,thumb_proximal=5"],   # was: last wins
]


@pytest.mark.parametrize("argv", BAD)
def test_cli_grid_bad_input_one_line_exit_2(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith("cxopt grid: error:")


def test_cli_grid_bad_input_subprocess():
    p = subprocess.run([sys.executable, "-m", "cxopt", *BAD[1]], capture_output=True, text=True)
    assert p.returncode == 2
    assert len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr


def test_cell_budget_is_checked_before_the_pose_cells_are_placed(monkeypatch):
    """A 6-D payload pose at resolution 10 is 10⁶ placements (~45 s on the 22-D scaling
    variants): the cell budget of every part is checked before any is computed."""
    import cxopt.grid.search as search

    def placed(*args):
        raise AssertionError("pose cells placed before the budget check")

    monkeypatch.setattr(search, "pose_placements", placed)
    with pytest.raises(search.GridTooLarge, match="cells"):
        run_grid(load_instance("paper_utah_mit_sphere"), [10] * 4, max_cells=50)


def test_budget_stops_the_grid_with_a_one_line_error(capsys):
    from cxopt.grid.search import GridTooLarge
    inst = load_instance("paper_utah_mit_sphere")
    with pytest.raises(GridTooLarge) as e:
        run_grid(inst, [10] * 4, max_combos=10)
    assert dict(e.value.stages)["boundary thumb"] > 0       # what was done before stopping
    assert main(["grid", "paper_utah_mit_sphere", "--max-cells", "50", "--no-figures"]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_cli_grid_says_how_many_written_grasps_pass_verification(tmp_path, capsys):
    """The summary counts the written grasps that pass verification and gives the best verified
    Q, consistent with the grasp file (at 15 values per joint a few of the 175 pass)."""
    out = tmp_path / "g.json"
    assert main(["grid", "paper_utah_mit_sphere", "--resolution", "15", "--sets", "paper", "--out", str(out),
                 "--no-figures", "--json", "--top", "0", "--quiet"]) == 0
    d = json.loads(capsys.readouterr().out)
    grasps = read_grasps(out)
    passed = [g for g in grasps if g.verification["passed"]]
    assert d["written"] == len(grasps) and d["verified"] == len(passed) > 0
    assert d["best_verified_q"] == max(g.quality["value"] for g in passed) < d["best_q"]
    pens = [1e3 * g.verification["max_penetration"] for g in grasps]
    assert d["penetration_mm"] == pytest.approx([min(pens), max(pens)])
    assert d["best_fails"] == grasps[0].verification["reasons"][0]      # the best node penetrates
    text = format_summary(d)
    assert f"verified on exact geometry: {len(passed)} of {len(grasps)}" in text
    assert f"best verified q1_forces: {d['best_verified_q']:.4f} (the grid's value)" in text


def test_cli_grid_with_no_verified_grasp_says_so(tmp_path, capsys):
    assert main(["grid", "paper_utah_mit_sphere", "--resolution", "10", "--sets", "paper",
                 "--out", str(tmp_path / "g.json"), "--no-figures", "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "best q1_forces: 0.4275 (grid node)" in text          # results/paper_reproduction.md
    assert "verified on exact geometry: 0 of 10" in text and "none passes" in text
    assert "the best grid grasp is not verified: penetration" in text


def test_grasp_figures_say_when_the_shown_grasp_is_not_verified(tmp_path, monkeypatch):
    import cxopt.grid.figures as figures

    inst = load_instance("paper_utah_mit_sphere")
    run = run_grid(inst, [15] * 4, sets="paper")
    grasps = grid_grasps(run, top=None)
    ok = next(i for i, g in enumerate(grasps) if g.verification["passed"])
    # verified here when not given: the same as the written grasps' verification
    keys = ("passed", "max_penetration", "reasons")
    assert [{k: v[k] for k in keys} for v in figures.verifications_of(run, ok + 1)] == \
        [{k: g.verification[k] for k in keys} for g in grasps[:ok + 1]]
    titles = []
    monkeypatch.setattr(figures, "grasp_3d", lambda *a, title="", **k: titles.append(title))
    monkeypatch.setattr(figures, "top_grasps", lambda *a, **k: tmp_path / "top.png")
    figures.write_figures(run, tmp_path, verifications=[g.verification for g in grasps[:1]])
    reason = grasps[0].verification["reasons"][0]
    assert titles == [f"paper_utah_mit_sphere: best grid grasp, Q = {run.quality[run.order[0]]:.4f}"
                      f"\nnot verified: {reason}"]
    assert figures._unverified(grasps[ok].verification) == ""


def test_a_long_quality_stage_is_announced_once_and_changes_nothing(monkeypatch):
    """With the threshold lowered to 0 s every quality stage is "long": one line, early, with the
    number of candidates it scores and how to make them fewer; the run is the same as without."""
    from cxopt.grid import forecast

    inst = load_instance("paper_utah_mit_sphere")
    plain = run_grid(inst, [6] * 4, sets="all")
    monkeypatch.setattr(forecast, "NOTICE_SECONDS", 0.0)
    lines = []
    told = run_grid(inst, [6] * 4, sets="all", notice=lines.append)
    n = len(told.survivors)
    assert n > 10 and len(lines) == 1
    assert lines[0].startswith(f"scoring Q of {n} candidate combinations will take about ")
    assert f"the first {max(1, n // 100)}:" in lines[0] and "--resolution" in lines[0] and "--max-combos" in lines[0]
    assert told.stages == plain.stages
    np.testing.assert_array_equal(told.survivors, plain.survivors)
    np.testing.assert_array_equal(told.quality, plain.quality)
    np.testing.assert_array_equal(told.order, plain.order)
    # measured after the first FIRST_SECONDS when they end before the first share: here at once
    monkeypatch.setattr(forecast, "FIRST_SHARE", 1.0)
    monkeypatch.setattr(forecast, "FIRST_SECONDS", 0.0)
    lines.clear()
    run_grid(inst, [6] * 4, sets="all", notice=lines.append)
    assert len(lines) == 1 and "the first 1:" in lines[0]
    monkeypatch.setattr(forecast, "NOTICE_SECONDS", float("inf"))   # an estimate below the threshold
    lines.clear()
    run_grid(inst, [6] * 4, sets="all", notice=lines.append)
    assert lines == []


def test_cli_grid_warns_of_a_long_quality_stage_even_when_quiet(tmp_path, monkeypatch, capsys):
    from cxopt.grid import forecast

    monkeypatch.setattr(forecast, "NOTICE_SECONDS", 0.0)
    assert main(["grid", "paper_utah_mit_sphere", "--resolution", "6", "--out", str(tmp_path / "g.json"),
                 "--no-figures", "--quiet"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("cxopt grid: warning: scoring Q of ")


def test_forecast_durations_read_naturally():
    from cxopt.grid.forecast import duration

    assert [duration(s) for s in (42.4, 660, 11_520)] == ["42 s", "11 min", "3.2 h"]


def test_a_grid_over_the_cell_budget_names_the_resolution_and_the_budget(capsys):
    assert main(["grid", "paper_utah_mit_sphere", "--resolution", "100000", "--no-figures", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "at --resolution 100000" in err[0] and "raise --max-cells" in err[0]
