"""Benchmarks: the solver issue's targets on the benchmark instances (slow: about 2 minutes on
2 cores with a warm cxopt cache, 1 min 56 s to 2 min 16 s here; the first run also compiles the
programmes).

    python -m pytest -m benchmark -s

The default test run leaves them out (``pyproject.toml``). What they assert does not depend on
the machine — verified fractions, qualities against the grid baseline, holds in the physics
test, compiled against interpreted results — and what does, the times, they print side by side
(medians and ratios), never assert. The committed tables: ``results/solver_bench.md``,
``results/grid_resolution.md``, ``results/physics/README.md``.
"""

from __future__ import annotations

import statistics

import numpy as np
import pytest

pytestmark = pytest.mark.benchmark

STARTS, SEED = 16, 0


def test_allegro_ball_starts_verify_under_both_formulations():
    """≥ 80 % of the 16 starts verified on Allegro + ball, `optimal`, `adequate` and
    `adequate_geometry` (the issue's fraction), the last's best Q within 10⁻³ of `adequate`'s
    (the same grasps when measured); their median local solves printed with the ratios."""
    from cxopt.pipeline.bench import bench, to_markdown

    rows = bench(["allegro_sphere"], STARTS, SEED, formulations=("optimal", "adequate", "adequate_geometry"))
    print("\n" + to_markdown(rows, f"bench(['allegro_sphere'], {STARTS}, {SEED}, optimal, adequate, "
                                   "adequate_geometry)"))
    opt, adq, geo = rows
    print(f"median local solve: optimal {opt['median_ms']:.1f} ms, adequate {adq['median_ms']:.1f} ms, "
          f"adequate_geometry {geo['median_ms']:.1f} ms (goals 30 and 5 ms); ratios adequate/optimal "
          f"{adq['median_ms'] / opt['median_ms']:.2f}, adequate_geometry/adequate {geo['median_ms'] / adq['median_ms']:.2f}")
    assert abs(geo["best_q"] - adq["best_q"]) <= 1e-3, (geo, adq)
    for r in rows:
        assert r["starts"] == STARTS
        assert r["verified"] >= 0.8 * STARTS, r
        assert r["distinct"] >= 1 and r["best_q"] > 0


def test_paper_instance_adequate_starts_converge_and_verify():
    """On the paper's instance (its ball's pose fixed) `adequate`'s starts are the best of 2048
    draws (``adequate.md``, "Warm starts at a fixed payload pose"): every start converges, ≥ 10
    of the 16 are verified (12 when measured; the others duplicates of grasps already returned);
    ``adequate_sqp`` gives the same grasps, every start solved by its SQP; the median local
    solves printed against the issue's 5 ms, with the SQP's ratio to Ipopt's."""
    from cxopt.pipeline.bench import bench, to_markdown

    rows = bench(["paper_utah_mit_sphere"], STARTS, SEED, formulations=("optimal", "adequate", "adequate_sqp"))
    print("\n" + to_markdown(rows, f"bench(['paper_utah_mit_sphere'], {STARTS}, {SEED}, optimal, adequate, "
                                   "adequate_sqp)"))
    opt, adq, sqp = rows
    print(f"median local solve: adequate_sqp {sqp['median_ms']:.2f} ms, adequate {adq['median_ms']:.2f} ms "
          f"(goal 5 ms), ratio {sqp['median_ms'] / adq['median_ms']:.2f}; optimal {opt['median_ms']:.1f} ms")
    assert adq["statuses"] == ["Solve_Succeeded"], adq
    assert adq["verified"] >= 10 and adq["best_q"] > 0.2, adq
    assert opt["best_q"] >= adq["best_q"]             # the optimum against the nearest adequate grasps
    # adequate's programme solved by SQP (adequate_sqp.md): the same grasps, each start the SQP's own
    assert sqp["statuses"] == ["Solve_Succeeded (SQP)"], sqp
    assert abs(sqp["verified"] - adq["verified"]) <= 1 and abs(sqp["best_q"] - adq["best_q"]) < 1e-3, (sqp, adq)


def test_paper_instance_solver_reaches_the_grids_best_verified_quality():
    """On the paper's instance the solver's best verified Q1 is at least the grid baseline's best
    verified one at every resolution up to 90 values a coordinate (5108 survivors there); the
    grid's top-ranked candidates penetrate at the coarse resolutions and are not grasps."""
    from cxopt.compare.resolution import study, table

    rows = study("paper_utah_mit_sphere", (10, 30, 90), STARTS, SEED)
    print("\n" + table(rows))
    grid = [r for r in rows if r["method"] == "grid"]
    solver = rows[-1]
    best_grid = max(r["best_verified_q"] for r in grid if r["best_verified_q"] is not None)
    assert solver["best_verified_q"] is not None
    assert solver["best_verified_q"] >= best_grid, (solver, grid)
    assert solver["best_pen"] <= 1e-3                    # the verifier's tolerance [m]
    print(f"wall time: grid N=90 {grid[-1]['time']:.2f} s, solver {solver['time']:.2f} s")


def test_allegro_ball_grasps_hold_in_the_physics_test():
    """≥ 95 % of Allegro + ball's verified `optimal` grasps hold in the MuJoCo hold test
    (DexGraspBench's protocol, `cxopt validate`'s defaults)."""
    pytest.importorskip("mujoco")
    import cxopt
    from cxopt.sim.batch import summarize, validate_grasps

    grasps = cxopt.solve("allegro_sphere", "optimal", starts=STARTS, seed=SEED)
    assert grasps
    records = validate_grasps(grasps)
    total = summarize(records)["total"]
    print(f"\nheld {total['passed']} of {total['grasps']}; mean hold test {total['mean_wall_time']:.2f} s a grasp")
    assert total["passed"] >= 0.95 * total["grasps"], records


def test_mesh_payload_starts_verify_and_hold():
    """The peanut mesh (`allegro_mesh`, its pose free): ≥ 80 % of 8 starts verified, and ≥ 95 % of
    the grasps holding in the hold test (the mesh as convex pieces there)."""
    pytest.importorskip("mujoco")
    from cxopt.pipeline.run import run
    from cxopt.sim.batch import summarize, validate_grasps

    report = run("allegro_mesh", "optimal", 8, SEED)
    times = [a.time for a in report.attempts]
    verified = sum(a.passed for a in report.attempts)           # duplicates verified too
    print(f"\nallegro_mesh: {verified}/8 verified, median local solve {statistics.median(times):.2f} s, "
          f"{sum(a.iterations for a in report.attempts)} iterations over the starts")
    assert verified >= 0.8 * 8, [a.status for a in report.attempts]
    total = summarize(validate_grasps(report.grasps))["total"]
    print(f"held {total['passed']} of {total['grasps']}")
    assert total["passed"] >= 0.95 * total["grasps"]


def test_compiled_and_interpreted_programmes_solve_alike():
    """The paper instance's programme compiled to C and interpreted: the same iterations and
    objectives from each of the 16 pipeline starts; the median solve of each, in alternation,
    and their ratio printed."""
    from cxopt.nlp.build import build_nlp
    from cxopt.pipeline.run import Pipeline

    p = Pipeline("paper_utah_mit_sphere", "optimal", STARTS, SEED)
    starts = [(p.space.point(w.x), w.contacts) for w in p.starts]
    compiled = build_nlp("paper_utah_mit_sphere", "optimal", jit=True)
    interpreted = build_nlp("paper_utah_mit_sphere", "optimal", jit=False)
    assert compiled.compiled.jit and not interpreted.compiled.jit
    times = {"compiled": [], "interpreted": []}
    for x, contacts in starts:
        a = compiled.solve(x, contacts=contacts)
        b = interpreted.solve(x, contacts=contacts)
        assert a.status == b.status and a.iterations == b.iterations
        assert a.objective == pytest.approx(b.objective, rel=1e-7, abs=1e-10)
        np.testing.assert_allclose(a.x, b.x, atol=1e-7)
        times["compiled"].append(a.wall_time)
        times["interpreted"].append(b.wall_time)
    med = {k: 1e3 * statistics.median(v) for k, v in times.items()}
    print(f"\nmedian solve: compiled {med['compiled']:.1f} ms, interpreted {med['interpreted']:.1f} ms, "
          f"ratio {med['interpreted'] / med['compiled']:.2f}")
