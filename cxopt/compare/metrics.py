"""Exact-geometry metrics of reported grasps: penetration, contact gap, distinctness.

A grasp's *claimed contacts* are where its method says it touches the payload: for the grid,
every active finger (each sits on the boundary ∂Ψ_pyld of its decomposed search); for the
solver, the NLP's active contacts (``solver.active_contacts``). The *contact gap* of a grasp is
the largest signed distance [m] of a claimed contact's link to the payload surface (0 when every
claimed contact touches or penetrates); its *penetration* is the verifier's largest depth [m].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..configuration import Configuration
from ..grasp import Grasp
from ..sets.contacts import ContactFinder


@dataclass(frozen=True)
class Row:
    """One reported grasp: its method's ``q`` (quality value), ``verified``, ``penetration`` and
    ``gap`` [m]."""

    q: float
    verified: bool
    penetration: float
    gap: float


def claimed_links(instance, grasp: Grasp, near: dict[str, float]) -> list[str]:
    """The links a grasp claims to touch with (see the module doc); ``near``: each link's
    smallest signed distance to a payload [m]."""
    if grasp.solver.get("method") == "nlp":
        return [lk for lk in grasp.solver.get("active_contacts", []) if lk in near]
    out = []
    for f in instance.active_fingers:
        links = [lk for lk in next(x for x in instance.hand.fingers if x.name == f).links if lk in near]
        if links:
            out.append(min(links, key=near.get))
    return out


def row_of(instance, grasp: Grasp, finder: ContactFinder | None = None) -> Row:
    """The :class:`Row` of a grasp, distances on exact geometry."""
    finder = finder or ContactFinder(instance)
    near: dict[str, float] = {}
    for d in finder.distances(Configuration.of_grasp(instance, grasp)):
        near[d.link] = min(near.get(d.link, np.inf), d.distance)
    gap = max([0.0] + [near[lk] for lk in claimed_links(instance, grasp, near)])
    pen = grasp.verification.get("max_penetration")
    return Row(float(grasp.quality.get("value", 0.0)), grasp.verified, float(pen or 0.0), float(gap))


def distinct(grasps: list[Grasp]) -> list[Grasp]:
    """The distinct grasps, in order: of two that are ``same_grasp`` the better stays
    (:func:`~cxopt.pipeline.distinct.representatives`)."""
    from ..pipeline.distinct import grasp_point, representatives

    rep = representatives([grasp_point(g) for g in grasps], [float(g.quality.get("value", 0.0)) for g in grasps])
    return [g for i, g in enumerate(grasps) if rep[i] == i]
