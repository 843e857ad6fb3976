"""Exact hand link shapes with smooth signed distances (the URDF's collision primitives).

Each link's collision objects become :mod:`cxopt.geometry` shapes (box, sphere, capsule —
a URDF cylinder with a sphere of its radius at each end, as the generated hands write them —,
cylinder; meshes and convex hulls as a :class:`~cxopt.geometry.ConvexPolytope` of their
vertices) placed in the link's body frame. The NLP uses them where one side of a distance can
stay exact: a link against a spherical payload, and one link of a self-collision pair.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..geometry import Box, Capsule, ConvexPolytope, Cylinder, Sphere
from ..hand.spheres import merge_capsules


@dataclass(frozen=True)
class Primitive:
    """A shape placed in a link's body frame: local point = Rᵀ (p_link − t)."""

    shape: object
    R: np.ndarray
    t: np.ndarray


def _shape_of(geometry):
    import coal

    if isinstance(geometry, coal.Sphere):
        return Sphere(geometry.radius)
    if isinstance(geometry, coal.Capsule):
        return Capsule(geometry.radius, geometry.halfLength)
    if isinstance(geometry, coal.Box):
        return Box(np.asarray(geometry.halfSide, float))
    if isinstance(geometry, coal.Cylinder):
        return Cylinder(geometry.radius, geometry.halfLength)
    if isinstance(geometry, coal.ConvexBase):     # a link mesh, as its hull (cxopt.hand.model)
        return ConvexPolytope(np.asarray(geometry.points(), float))
    if hasattr(geometry, "vertices"):
        return ConvexPolytope(np.asarray(geometry.vertices(), float))
    return None


@lru_cache(maxsize=16)
def link_primitives(hand) -> dict[str, list[Primitive]]:
    """Link -> its primitives in the link's body frame (links without a usable shape omitted)."""
    model = hand.model
    gm = merge_capsules(hand.collision_model)
    out: dict[str, list[Primitive]] = {}
    for g in gm.geometryObjects:
        frame = model.frames[g.parentFrame]
        shape = _shape_of(g.geometry)
        if shape is None:
            continue
        M = frame.placement.inverse() * g.placement   # geometry in the body frame
        out.setdefault(frame.name, []).append(Primitive(shape, np.array(M.rotation), np.array(M.translation)))
    return out
