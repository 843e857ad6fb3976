"""A link's collision geometry from Pinocchio/coal, as primitives (:mod:`.primitives`).

Coal geometry placed at a 4x4 pose -> primitive; a ``GeometryModel`` -> primitives per link, in
the link's body frame (a cylinder with a sphere of its radius at each end merged into a capsule);
:func:`merge_capsules`, the same merge on a ``GeometryModel``.
"""

from __future__ import annotations

import numpy as np

from ...errors import GeometryError
from .primitives import _Box, _Capsule, _Cylinder, _Hull, _Prim, _Sphere


def _prim_of(geometry, M: np.ndarray) -> _Prim:
    """The primitive of a coal geometry placed at ``M`` (4x4, link frame)."""
    import coal

    R, t = M[:3, :3], M[:3, 3]
    if isinstance(geometry, coal.Sphere):
        return _Sphere(R, t, geometry.radius)
    if isinstance(geometry, coal.Capsule):
        return _Capsule(R, t, geometry.radius, geometry.halfLength)
    if isinstance(geometry, coal.Box):
        return _Box(R, t, geometry.halfSide)
    if isinstance(geometry, coal.Cylinder):
        return _Cylinder(R, t, geometry.radius, geometry.halfLength)
    if isinstance(geometry, coal.ConvexBase):
        return _Hull(R, t, np.asarray(geometry.points(), float))
    if hasattr(geometry, "vertices") and hasattr(geometry, "num_vertices"):
        # BVH meshes: Pinocchio has already applied meshScale to the vertices
        return _Hull(R, t, np.asarray(geometry.vertices(), float))
    raise TypeError(f"no sphere approximation for {type(geometry).__name__} geometry")


def _merge_capsule_triples(prims: list[_Prim]) -> list[_Prim]:
    """Replace each cylinder that has a sphere of its radius centred at each end by a capsule."""
    prims = list(prims)
    out, used = [], set()
    for i, c in enumerate(prims):
        if c.kind != "cylinder":
            continue
        axis = c.R[:, 2]
        ends = [c.t + s * c.half * axis for s in (-1, 1)]
        match = []
        for end in ends:
            for j, s in enumerate(prims):
                if (j not in used and j not in match and s.kind == "sphere" and abs(s.r - c.r) <= 1e-9 + 1e-6 * c.r
                        and np.linalg.norm(s.t - end) <= 1e-9 + 1e-6 * c.r):
                    match.append(j)
                    break
        if len(match) == 2:
            used.update([i, *match])
            out.append(_Capsule(c.R, c.t, c.r, c.half))
    return out + [p for k, p in enumerate(prims) if k not in used]


def _se3(M) -> np.ndarray:
    return np.asarray(M.homogeneous, float)


def _link_prims(model, geom_model) -> dict[str, tuple[int, np.ndarray, list[_Prim]]]:
    """Link name -> (frame id, frame placement 4x4 in its joint, primitives in the link frame)."""
    out: dict[str, tuple[int, np.ndarray, list[_Prim]]] = {}
    for g in geom_model.geometryObjects:
        fid = int(g.parentFrame)
        frame = model.frames[fid]
        Mjb = _se3(frame.placement)
        Mbg = np.linalg.solve(Mjb, _se3(g.placement))
        entry = out.setdefault(frame.name, (fid, Mjb, []))
        try:
            entry[2].append(_prim_of(g.geometry, Mbg))
        except TypeError as exc:
            raise GeometryError(frame.name, g.name, str(exc)) from None
    return {k: (fid, M, _merge_capsule_triples(p)) for k, (fid, M, p) in out.items()}


def merge_capsules(geom_model):
    """A copy of ``geom_model`` where each cylinder + two end spheres of its radius (on the same
    frame: how :mod:`cxopt.hand.generator` writes a capsule) is one ``coal.Capsule`` object
    (named like the cylinder). Exact same shape, one coal object instead of three."""
    import coal
    import pinocchio as pin

    objs = list(geom_model.geometryObjects)
    used, merged = set(), {}
    for i, g in enumerate(objs):
        if not isinstance(g.geometry, coal.Cylinder):
            continue
        M = _se3(g.placement)
        r, h = g.geometry.radius, g.geometry.halfLength
        match = []
        for s in (-1, 1):
            end = M[:3, 3] + s * h * M[:3, 2]
            for j, o in enumerate(objs):
                if (j not in used and j not in match and o.parentFrame == g.parentFrame
                        and isinstance(o.geometry, coal.Sphere) and abs(o.geometry.radius - r) <= 1e-9 + 1e-6 * r
                        and np.linalg.norm(_se3(o.placement)[:3, 3] - end) <= 1e-9 + 1e-6 * r):
                    match.append(j)
                    break
        if len(match) == 2:
            used.update([i, *match])
            merged[i] = coal.Capsule(r, 2 * h)
    out = pin.GeometryModel()
    for i, g in enumerate(objs):
        if i in used and i not in merged:
            continue
        if i in merged:
            g = pin.GeometryObject(g.name, g.parentJoint, g.parentFrame, g.placement, merged[i])
        else:
            g = g.copy()
        out.addGeometryObject(g)
    return out
