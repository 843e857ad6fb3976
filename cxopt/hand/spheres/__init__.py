"""Sphere-set approximation of a hand's collision geometry (the NLP's collision proxies).

Regenerate the report with::

    python -m cxopt.hand.spheres --report            # writes results/sphere_sets.md

Every link's collision geometry (the union of its geometry objects) is replaced by a union of
spheres, centres in the link's body frame (``model.frames[parentFrame]``). Its error is two-sided
and measured by sampling both surfaces: ``outside`` = how far the sphere union sticks out of the
shape (max over union-surface points of the shape's signed distance, ≥ 0), ``uncovered`` = how far
the shape sticks out of the union (max over shape-surface points of the union's signed distance).

Construction, for an error target e (both sides, unless ``max_outside`` is given):

* a sphere stays a sphere (error 0);
* a capsule (also a URDF cylinder with a sphere of its radius at each end, as
  :mod:`cxopt.hand.generator` writes them) is a line of n equal spheres on its segment: radius
  R = r + o (o <= e_out), end spheres inset by up to o + e_unc (the cap apex is then within
  e_unc), spacing s with dip sqrt(r² + s²/4) - R <= e_unc; n is the fewest that fit, then o and
  the inset are balanced to make the worse error as small as possible;
* anything else (boxes, cylinders, meshes as their convex hull, and unions of them) is covered
  greedily: candidate centres c are taken on inward normals from surface points, each with the
  largest radius that keeps it within e_out of the shape (depth(c) + e_out), and chosen one by one
  (hardest uncovered surface point first — box corners, then edges, then faces — taking the
  candidate that covers most still-uncovered points), then redundant spheres are dropped and the
  result is checked on a denser sampling and patched where needed. Box corners and edges thus
  get small spheres, face interiors few big ones.

The package, one concept a module: :mod:`.primitives` (the convex primitives: signed distance,
projection, surface samples), :mod:`.links` (a Pinocchio ``GeometryModel`` as primitives per
link, :func:`merge_capsules`), :mod:`.sampling` (union distances and surfaces, the two-sided
error), :mod:`.cover` (the construction above), :mod:`.sets` (:class:`SphereSet`,
:func:`sphere_sets` and its disk cache, :func:`sphere_set_error`) and :mod:`.cli` (the report).
"""

from __future__ import annotations

from .cli import main, report
from .links import merge_capsules
from .sets import SphereSet, sphere_set_error, sphere_sets

__all__ = ["SphereSet", "main", "merge_capsules", "report", "sphere_set_error", "sphere_sets"]
