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
from .convex import Decomposition, convex_pieces

# number of size entries of each primitive shape and the MuJoCo geom type name
PRIMITIVES = {"sphere": (1, "SPHERE"), "box": (3, "BOX"), "cylinder": (2, "CYLINDER"),
              "capsule": (2, "CAPSULE"), "ellipsoid": (3, "ELLIPSOID")}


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


def _sizes(obj: dict, n: int, key: str, source) -> list[float]:
    size = obj.get("size")
    if not isinstance(size, list) or len(size) != n or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) and v > 0 for v in size):
        raise ResultFileError(source, key, f"must be {n} positive numbers [m]")
    return [float(v) for v in size]


def _scale(obj: dict, key: str, source) -> np.ndarray:
    s = obj.get("scale", 1.0)
    s = [s] * 3 if isinstance(s, (int, float)) and not isinstance(s, bool) else s
    if not isinstance(s, list) or len(s) != 3 or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) and v > 0 for v in s):
        raise ResultFileError(source, key, "must be a positive number or 3 positive numbers")
    return np.array(s, dtype=float)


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
    mass = float(obj.get("mass", 0.0))
    if not np.isfinite(mass) or mass <= 0:
        raise ResultFileError(source, f"{where}mass", "must be a positive number [kg]")
    if shape in PRIMITIVES:
        n, kind = PRIMITIVES[shape]
        return PayloadGeometry([GeomSpec(kind, _sizes(obj, n, f"{where}size", source), mass=mass)])
    if shape == "polytope":
        V = np.asarray(obj.get("vertices", []), dtype=float)
        if V.ndim != 2 or V.shape[1] != 3 or len(V) < 4 or not np.all(np.isfinite(V)):
            raise ResultFileError(source, f"{where}vertices", "a polytope needs at least 4 vertices [[x, y, z], ...]")
        if np.linalg.matrix_rank(V - V.mean(axis=0), tol=1e-9) < 3:
            raise ResultFileError(source, f"{where}vertices", "the polytope's vertices are flat (no volume)")
        return PayloadGeometry([GeomSpec("MESH", vertices=V, mass=mass)])
    if shape == "mesh":
        path = obj.get("mesh")
        if not isinstance(path, str) or not Path(path).is_file():
            raise ResultFileError(source, f"{where}mesh", f"mesh file not found: {path}")
        try:
            dec = _decompose(str(Path(path).resolve()), tuple(_scale(obj, f"{where}scale", source)))
        except GeometryError as exc:     # e.g. not watertight: named as the grasp file's key
            raise ResultFileError(source, f"{where}mesh", f"{path}: {exc.problem}") from None
        if not dec.pieces:
            raise ResultFileError(source, f"{where}mesh", f"{path}: the mesh encloses no volume")
        total = sum(dec.volumes) or 1.0
        geoms = [GeomSpec("MESH", vertices=v, mass=mass * max(vol, 1e-12 * total) / total)
                 for v, vol in zip(dec.pieces, dec.volumes)]
        return PayloadGeometry(geoms, excess=dec.excess, deviation=dec.deviation)
    raise ResultFileError(source, f"{where}shape", f"unknown shape {shape!r}")
