"""Grasp quality (Ferrari–Canny Q1) and contact loads (QP). Maths: ``formulations/quality.md``."""

from .loads import (
    TEST_WRENCH_NAMES,
    LoadResult,
    gravity_wrench,
    grasp_matrix,
    resist_test_wrenches,
    solve_loads,
)
from .q1 import (
    QualitySpec,
    friction_cone_edges,
    friction_cone_facets,
    primitive_wrenches,
    q1,
    q1_batch,
    q1_of_wrenches,
    q1_upper_bound,
    tangent_basis,
    unit_directions,
)

__all__ = [
    "TEST_WRENCH_NAMES",
    "LoadResult",
    "QualitySpec",
    "friction_cone_edges",
    "friction_cone_facets",
    "grasp_matrix",
    "gravity_wrench",
    "primitive_wrenches",
    "q1",
    "q1_batch",
    "q1_of_wrenches",
    "q1_upper_bound",
    "resist_test_wrenches",
    "solve_loads",
    "tangent_basis",
    "unit_directions",
]
