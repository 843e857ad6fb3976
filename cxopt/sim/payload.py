"""Payload geometry of a grasp-file object as MuJoCo geom specifications.

Every shape of the grasp format maps to one or more MuJoCo geoms in the payload's body frame:
sphere, box, cylinder, capsule and ellipsoid natively (same size conventions: radii, half
extents and half lengths along local z), a polytope as the convex mesh of its vertices, a mesh as
the convex pieces of :func:`cxopt.sim.convex.convex_pieces` (MuJoCo collides meshes as hulls),
with the payload's mass shared by their hull volumes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..errors import GeometryError, ResultFileError
from ..grasp import solid_fields
from .convex import Decomposition, convex_pieces

# the MuJoCo geom type name of each primitive shape (its size entries: cxopt.grasp.SIZE_COUNTS)
PRIMITIVES = {"sphere": "SPHERE", "box": "BOX", "cylinder": "CYLINDER", "capsule": "CAPSULE", "ellipsoid": "ELLIPSOID"}


@dataclass
class GeomSpec:
    """One payload geom: ``kind`` a MuJoCo geom type name (``"SPHERE"``, ..., ``"MESH"``),
    ``size`` its MuJoCo size, ``vertices`` shape=(k, 3) [m] for a convex mesh, ``mass`` [kg]."""

    kind: str
    size: list[float] = field(default_factory=list)
    vertices: np.ndarray | None = None
    mass: float = 0.0


@dataclass
class PayloadGeometry:
    """The geoms of one payload and, for meshes, the decomposition's hull excess and deviation
    [m] (:class:`~cxopt.sim.convex.Decomposition`; 0 if exact)."""

    geoms: list[GeomSpec]
    excess: float = 0.0
    deviation: float = 0.0


@lru_cache(maxsize=16)
def _decompose(path: str, scale: tuple[float, float, float]) -> Decomposition:
    """The mesh's convex pieces; its exact signed distance (a closed, consistently oriented
    mesh: :class:`~cxopt.geometry.mesh.TriangleMesh`) measures how far they reach outside."""
    from ..geometry.mesh import TriangleMesh

    mesh = TriangleMesh(path, list(scale))          # read once: its triangles and its distance
    return convex_pieces(mesh.vertices, mesh.faces, mesh.sd)


def load_mesh(path: str | Path, scale: np.ndarray | float = 1.0, source=None, key: str = "mesh"
              ) -> tuple[np.ndarray, np.ndarray]:
    """Vertices [m] shape=(n, 3) (scaled) and faces shape=(m, 3) of an OBJ/STL file."""
    import trimesh

    try:
        mesh = trimesh.load(str(path), force="mesh", process=True)
    except Exception as exc:  # trimesh raises many kinds of errors on bad files
        raise ResultFileError(source or path, key, f"cannot read mesh {path} ({exc})") from None
    if not len(getattr(mesh, "faces", [])):
        raise ResultFileError(source or path, key, f"mesh {path} has no triangles")
    return np.asarray(mesh.vertices, dtype=float) * np.asarray(scale, dtype=float), np.asarray(mesh.faces, dtype=int)


def payload_geometry(obj: dict, source=None, where: str = "") -> PayloadGeometry:
    """MuJoCo geoms of one grasp-file object (dict with ``shape``, ``size``, ``mass``, ...)."""
    shape = obj.get("shape")
    if shape not in PRIMITIVES and shape not in ("polytope", "mesh"):
        raise ResultFileError(source, f"{where}shape", f"unknown shape {shape!r}")
    fields = solid_fields(obj, source, where)         # the grasp reader's check of size, vertices, mass
    mass = float(obj["mass"])
    if shape in PRIMITIVES:
        return PayloadGeometry([GeomSpec(PRIMITIVES[shape], fields["size"], mass=mass)])
    if shape == "polytope":
        return PayloadGeometry([GeomSpec("MESH", vertices=fields["vertices"], mass=mass)])
    path = obj["mesh"]
    if not Path(path).is_file():
        raise ResultFileError(source, f"{where}mesh", f"mesh file not found: {path}")
    try:
        dec = _decompose(str(Path(path).resolve()), tuple(fields["scale"]))
    except GeometryError as exc:     # e.g. not watertight: named as the grasp file's key
        raise ResultFileError(source, f"{where}mesh", f"{path}: {exc.problem}") from None
    if not dec.pieces:
        raise ResultFileError(source, f"{where}mesh", f"{path}: the mesh encloses no volume")
    total = sum(dec.volumes) or 1.0
    geoms = [GeomSpec("MESH", vertices=v, mass=mass * max(vol, 1e-12 * total) / total)
             for v, vol in zip(dec.pieces, dec.volumes)]
    return PayloadGeometry(geoms, excess=dec.excess, deviation=dec.deviation)
