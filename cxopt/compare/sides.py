"""One side of a comparison: the grid baseline or the solver on one instance, measured.

Both sides end in grasp records checked by the same :class:`~cxopt.sets.verify.Verifier`, and
both are timed from a loaded instance and counted with
:func:`~cxopt.compare.counting.count_set_tests`.

* grid: :func:`cxopt.grid.search.run_grid` at ``resolution`` values per coordinate, then its
  survivors verified best-Q first (at most ``verify_max``); it *reports* its best ``top`` by Q,
  verified or not, as the paper's method does.
* solver: :func:`cxopt.pipeline.run` from ``starts`` warm starts; it reports its verified,
  distinct grasps, best first. Times include warm starts and the NLP build.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from .counting import count_set_tests
from .metrics import Row, distinct, row_of


@dataclass
class Side:
    """What one method found and what it cost.

    ``reported``: the best ``top`` grasps the method returns, as :class:`Row` (best first);
    ``best_verified_q``: best Q among its verified grasps (None if none); ``distinct``: distinct
    verified grasps; ``checked``/``verified``: grasps verified on exact geometry / passed;
    ``wall_time`` [s] with ``times`` per stage; ``set_tests`` exact set-membership tests (and
    per set); ``nlp_iterations`` (solver; None for the grid); ``status``: ``"ok"`` or why it
    stopped (a budget).
    """

    method: str
    settings: dict
    reported: list[Row] = field(default_factory=list)
    best_verified_q: float | None = None
    distinct: int = 0
    checked: int = 0
    verified: int = 0
    wall_time: float = 0.0
    times: dict = field(default_factory=dict)
    set_tests: int = 0
    set_tests_by_set: dict = field(default_factory=dict)
    nlp_iterations: int | None = None
    status: str = "ok"

    @property
    def best_reported_q(self) -> float | None:
        """Best Q among the ``reported`` grasps, verified or not (None if none)."""
        return max((r.q for r in self.reported), default=None)


def grid_side(instance, resolution: str = "10", top: int = 10, verify_max: int = 1000,
              max_cells: int = 20_000_000, max_combos: int = 5_000_000) -> Side:
    """Run and measure the grid baseline (see the module doc)."""
    from ..cxspace import CXSpace
    from ..grid.axes import parse_resolution
    from ..grid.result import grid_grasps
    from ..grid.search import GridTooLarge, run_grid

    space = CXSpace(instance)
    counts = parse_resolution(resolution, space.dim, space.names)
    side = Side("grid", {"resolution": resolution, "top": top, "verify_max": verify_max,
                         "max_cells": max_cells, "max_combos": max_combos})
    t0 = time.perf_counter()
    with count_set_tests() as tests:
        try:
            run = run_grid(instance, counts, sets="all", max_cells=max_cells, max_combos=max_combos)
        except GridTooLarge as exc:
            run, side.status = None, f"stopped: {exc}"
        t1 = time.perf_counter()
        grasps = grid_grasps(run, verify_max, total_time=t1 - t0) if run is not None else []
    t2 = time.perf_counter()
    side.times = {"search": t1 - t0, "verify": t2 - t1}
    side.wall_time = t2 - t0
    side.reported = [row_of(instance, g) for g in grasps[:top]]
    ok = [g for g in grasps if g.verified]
    side.checked, side.verified, side.distinct = len(grasps), len(ok), len(distinct(ok))
    side.best_verified_q = max((g.quality["value"] for g in ok), default=None)
    side.set_tests, side.set_tests_by_set = sum(tests.values()), dict(tests)
    return side


def solver_side(instance, starts: int = 16, formulation: str = "optimal", seed: int = 0, top: int = 10) -> Side:
    """Run and measure the solver (see the module doc)."""
    from ..pipeline import run as run_pipeline

    side = Side("solver", {"starts": starts, "formulation": formulation, "seed": seed, "top": top})
    t0 = time.perf_counter()
    with count_set_tests() as tests:
        report = run_pipeline(instance, formulation, starts, seed)
    side.wall_time = time.perf_counter() - t0
    side.times = {k: float(v) for k, v in report.timings.items()}
    side.reported = [row_of(instance, g) for g in report.grasps[:top]]
    side.checked = len(report.attempts)
    side.verified = sum(a.passed for a in report.attempts)
    side.distinct = len(report.grasps)
    side.best_verified_q = max((g.quality["value"] for g in report.grasps), default=None)
    side.set_tests, side.set_tests_by_set = sum(tests.values()), dict(tests)
    side.nlp_iterations = int(sum(a.iterations for a in report.attempts))
    return side
