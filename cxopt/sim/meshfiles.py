"""Collision meshes MuJoCo cannot decode, rewritten as OBJ files it can.

MuJoCo decodes STL, OBJ and MSH; cxopt's hand model reads a link mesh with coal's loader
(assimp: DAE, PLY, glTF, ...). A mesh of another format is read with that same loader and
written as an OBJ (its vertices [mesh units] and triangles, unscaled: the URDF's ``scale`` stays
on the ``<mesh>``), so MuJoCo collides the shape the solver and the verifier used (both as its
convex hull).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import HandError

MUJOCO_MESH_SUFFIXES = (".stl", ".obj", ".msh")


def mujoco_decodes(path: Path) -> bool:
    """Whether MuJoCo reads the mesh file ``path`` itself (by its name's ending)."""
    return path.suffix.lower() in MUJOCO_MESH_SUFFIXES


def mesh_as_obj(path: Path, folder: Path, urdf: Path, link: str) -> Path:
    """Write the mesh file ``path`` as an OBJ in ``folder`` and return the OBJ's path. A mesh
    coal cannot read is a :class:`HandError` naming ``urdf`` and ``link``."""
    import coal

    from ..hand.model import assimp_reason

    try:
        bvh = coal.MeshLoader().load(str(path), np.ones(3))
    except ValueError as exc:
        reason = assimp_reason(str(exc)) or "; ".join(ln.strip() for ln in str(exc).splitlines() if ln.strip())
        raise HandError(urdf, f"link {link}", f"mesh file {str(path)!r} is not a mesh assimp can read ({reason})") from None
    vertices = np.asarray(bvh.vertices(), dtype=float)
    triangles = np.array([[t[0], t[1], t[2]] for t in map(bvh.tri_indices, range(bvh.num_tris))], dtype=int)
    if len(vertices) < 4:
        raise HandError(urdf, f"link {link}", f"mesh file {str(path)!r} has {len(vertices)} vertices (MuJoCo needs 4)")
    out = folder / f"{len(list(folder.iterdir())):03d}_{path.stem}.obj"
    lines = [f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in triangles]
    out.write_text("\n".join(lines) + "\n")
    return out
