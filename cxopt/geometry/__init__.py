"""Payload and obstacle shapes with exact and smooth signed distances.

Every shape implements :class:`~cxopt.geometry.shape.Shape` in its local frame;
:func:`make_shape` builds one from instance-file parameters, :func:`shape_from_dict` from the
grasp-file fields of :meth:`Shape.to_dict`. The maths is in ``formulations/geometry.md``.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import GeometryError
from .box import Box
from .capsule import Capsule
from .cylinder import Cylinder
from .ellipsoid import Ellipsoid
from .mesh import TriangleMesh
from .plane import HalfSpace
from .polytope import ConvexPolytope
from .pose import (Pose, local_to_world, matrix_to_quat, quat_to_matrix, quat_to_matrix_ca,
                   rpy_to_quaternion, world_to_local)
from .shape import Shape
from .sphere import Sphere

__all__ = ["Shape", "Sphere", "Box", "Cylinder", "Capsule", "Ellipsoid", "ConvexPolytope",
           "TriangleMesh", "HalfSpace", "Pose", "quat_to_matrix", "quat_to_matrix_ca",
           "matrix_to_quat", "rpy_to_quaternion", "world_to_local", "local_to_world",
           "make_shape", "shape_from_dict", "SHAPE_PARAMS"]

# kind -> (required keys, optional keys); polytope needs vertices or both A and b
SHAPE_PARAMS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "sphere": (("radius",), ()),
    "box": (("half_extents",), ("rounding",)),
    "cylinder": (("radius", "half_length"), ("rounding",)),
    "capsule": (("radius", "half_length"), ()),
    "ellipsoid": (("semi_axes",), ()),
    "polytope": ((), ("vertices", "A", "b", "rounding")),
    "mesh": (("file",), ("scale", "resolution", "max_cells")),
    "plane": (("normal", "offset"), ()),
}


def make_shape(kind: str, params: dict, source: str = "<shape>") -> Shape:
    """The shape ``kind`` from instance-file ``params`` (see ``instances/README.md``).

    Keys: sphere {radius [m]}; box {half_extents [m] (3,)}; cylinder, capsule {radius [m],
    half_length [m]}; ellipsoid {semi_axes [m] (3,)}; polytope {vertices [m] (N, 3)} or {A (M, 3),
    b [m] (M,)}; mesh {file, scale=1 (a number or (3,))}; plane {normal (3,), offset [m]}; optional
    ``rounding`` [m] (box, cylinder, polytope) and ``resolution`` [m], ``max_cells`` (mesh). A
    relative mesh ``file`` is resolved against the directory of ``source`` when that names a file
    (has a suffix), else against the working directory. Errors are GeometryError(source, key, problem).
    """
    if kind not in SHAPE_PARAMS:
        raise GeometryError(source, "shape", f"unknown shape {kind!r} (one of {', '.join(SHAPE_PARAMS)})")
    required, optional = SHAPE_PARAMS[kind]
    for k in params:
        if k not in required and k not in optional:
            raise GeometryError(source, k, f"unknown parameter for a {kind} "
                                f"(allowed: {', '.join(required + optional)})")
    for k in required:
        if k not in params:
            raise GeometryError(source, k, f"missing (a {kind} needs {', '.join(required)})")
    p = dict(params)
    if kind == "sphere":
        return Sphere(p["radius"], source=source)
    if kind == "box":
        return Box(p["half_extents"], source=source, **_opt(p, "rounding"))
    if kind == "cylinder":
        return Cylinder(p["radius"], p["half_length"], source=source, **_opt(p, "rounding"))
    if kind == "capsule":
        return Capsule(p["radius"], p["half_length"], source=source)
    if kind == "ellipsoid":
        return Ellipsoid(p["semi_axes"], source=source)
    if kind == "polytope":
        if "vertices" in p:
            if "A" in p or "b" in p:
                raise GeometryError(source, "vertices", "give either vertices or A and b, not both")
            return ConvexPolytope(p["vertices"], source=source, **_opt(p, "rounding"))
        for k in ("A", "b"):
            if k not in p:
                raise GeometryError(source, k if "A" in p or "b" in p else "vertices",
                                    "missing (a polytope needs vertices, or A and b)")
        return ConvexPolytope(A=p["A"], b=p["b"], source=source, **_opt(p, "rounding"))
    if kind == "mesh":
        f = p["file"]
        if isinstance(f, (str, Path)) and str(f):
            f = Path(f)
            src = Path(source)
            if not f.is_absolute() and (src.is_file() or src.suffix):
                f = src.parent / f
        return TriangleMesh(f, p.get("scale", 1.0), source=source, **_opt(p, "resolution", "max_cells"))
    return HalfSpace(p["normal"], p["offset"], source=source)


def shape_from_dict(d: dict, source: str = "<grasp>") -> Shape:
    """The shape of grasp-file fields (:meth:`Shape.to_dict`): ``shape``, ``size`` and
    ``vertices`` / ``mesh`` + ``scale`` / ``normal`` + ``offset``."""
    kind = d.get("shape")
    size = d.get("size", [])

    def sized(n: int):
        if not isinstance(size, (list, tuple)) or len(size) != n:
            raise GeometryError(source, "size", f"a {kind} needs {n} numbers, got {size!r}")
        return list(size)

    if kind == "sphere":
        return Sphere(sized(1)[0], source=source)
    if kind == "box":
        return Box(sized(3), source=source)
    if kind in ("cylinder", "capsule"):
        r, h = sized(2)
        return (Cylinder if kind == "cylinder" else Capsule)(r, h, source=source)
    if kind == "ellipsoid":
        return Ellipsoid(sized(3), source=source)
    if kind == "polytope":
        return make_shape("polytope", {"vertices": d.get("vertices")}, source)
    if kind == "mesh":
        return make_shape("mesh", {"file": d.get("mesh"), "scale": d.get("scale", 1.0)}, source)
    if kind == "plane":
        return make_shape("plane", {"normal": d.get("normal"), "offset": d.get("offset")}, source)
    raise GeometryError(source, "shape", f"unknown shape {kind!r}")


def _opt(p: dict, *keys: str) -> dict:
    return {k: p[k] for k in keys if k in p}
