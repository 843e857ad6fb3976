"""What a grasp picture shows: the hand's collision shapes at the grasp's joints, the payloads,
the contacts, and a viewpoint that shows them.

Everything is in the hand root frame [m]. The hand's shapes come from Pinocchio's collision
model of the URDF (the geometry that is simulated and verified, not the visual meshes).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import ResultFileError
from ..grasp import SIZE_COUNTS, Grasp, solid_fields
from . import meshes

HAND_RGBA = (0.62, 0.66, 0.74, 1.0)
PAYLOAD_RGBA = (0.95, 0.55, 0.2, 0.45)
OBSTACLE_RGBA = (0.45, 0.6, 0.45, 0.3)


@dataclass
class Part:
    """One drawn solid: ``kind`` "hand", "payload" or "obstacle", ``name`` its link's or its own name,
    ``vertices`` shape=(n, 3) [m] and ``faces`` shape=(m, 3) in the hand root frame."""

    kind: str
    name: str
    vertices: np.ndarray
    faces: np.ndarray
    rgba: tuple[float, float, float, float]


@dataclass
class Scene:
    """Parts, contacts (``points`` shape=(k, 3) [m], payload outward ``normals`` shape=(k, 3)),
    and the payloads' centres shape=(p, 3) [m]."""

    parts: list[Part]
    points: np.ndarray
    normals: np.ndarray
    links: list[str] = field(default_factory=list)
    payload_centres: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    planes: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    """Plane obstacles: (a point [m], the unit normal toward the free side)."""

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        allv = np.vstack([p.vertices for p in self.parts] + [self.points.reshape(-1, 3)])
        return allv.min(axis=0), allv.max(axis=0)


def load_grasp_hand(grasp: Grasp, source=None):
    """The :class:`~cxopt.hand.HandModel` of a grasp: the shipped hand of that name if it uses the
    same URDF, else the URDF of the file."""
    from ..hand.library import SHIPPED, load_hand

    if grasp.hand in SHIPPED:
        hand = load_hand(grasp.hand)
        if Path(hand.urdf_path).resolve() == Path(grasp.hand_urdf).resolve():
            return hand
    if not Path(grasp.hand_urdf).is_file():
        raise ResultFileError(source, "hand_urdf", f"URDF not found: {grasp.hand_urdf}")
    return load_hand(Path(grasp.hand_urdf), source=source)


def grasp_q(hand, grasp: Grasp, source=None) -> np.ndarray:
    """The grasp's joint values in ``hand.joint_names`` order [rad], shape=(nq,)."""
    missing = [j for j in hand.joint_names if j not in grasp.joints]
    if missing:
        raise ResultFileError(source, f"joints.{missing[0]}", "missing (every movable URDF joint is needed)")
    return np.array([grasp.joints[j] for j in hand.joint_names], dtype=float)


def rotation(quaternion) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion [w, x, y, z]."""
    w, x, y, z = np.asarray(quaternion, float)
    return pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()


def payload_mesh(obj: dict, source=None, where: str = "") -> meshes.Mesh:
    """The mesh of one grasp-file object in its own frame."""
    shape = obj.get("shape")
    if shape not in SIZE_COUNTS and shape not in ("polytope", "mesh"):
        raise ResultFileError(source, f"{where}shape", f"unknown shape {shape!r}")
    fields = solid_fields(obj, source, where, with_mass=False)   # the grasp reader's check
    size = fields["size"]
    if shape == "sphere":
        return meshes.sphere(size[0])
    if shape == "box":
        return meshes.box(size)
    if shape == "cylinder":
        return meshes.cylinder(size[0], size[1])
    if shape == "capsule":
        return meshes.capsule(size[0], size[1])
    if shape == "ellipsoid":
        return meshes.ellipsoid(size)
    if shape == "polytope":
        return meshes.convex_hull(fields["vertices"])
    from ..sim.payload import load_mesh

    path = obj["mesh"]
    if not Path(path).is_file():
        raise ResultFileError(source, f"{where}mesh", f"mesh file not found: {path}")
    return load_mesh(path, fields["scale"], source, f"{where}mesh")


def grasp_scene(grasp: Grasp, source=None) -> Scene:
    """The scene of one grasp."""
    hand = load_grasp_hand(grasp, source)
    q = grasp_q(hand, grasp, source)
    data = hand.model.createData()
    pin.framesForwardKinematics(hand.model, data, q)
    gdata = hand.collision_model.createData()
    pin.updateGeometryPlacements(hand.model, data, hand.collision_model, gdata)
    parts = []
    for gid, go in enumerate(hand.collision_model.geometryObjects):
        mesh = meshes.coal_mesh(go.geometry)
        if mesh is None:
            continue
        M = gdata.oMg[gid]
        V, F = meshes.transform(mesh, M.rotation, M.translation)
        parts.append(Part("hand", hand.link_of_geometry(gid), V, F, HAND_RGBA))
    centres = []
    for i, obj in enumerate(grasp.objects):
        V, F = meshes.transform(payload_mesh(obj, source, f"objects[{i}]."), rotation(obj["quaternion"]),
                                obj["position"])
        parts.append(Part("payload", obj["name"], V, F, PAYLOAD_RGBA))
        centres.append(obj["position"])
    planes = []
    hand_size = max(np.ptp(np.vstack([p.vertices for p in parts if p.kind == "hand"] or [np.zeros((1, 3))]), axis=0).max(), 0.05)
    for i, obj in enumerate(grasp.obstacles):
        R, t = rotation(obj["quaternion"]), np.asarray(obj["position"], float)
        if obj["shape"] == "plane":       # a patch of it around the payloads, the size of the hand
            n = R @ np.asarray(obj["normal"], float)
            n /= np.linalg.norm(n)
            c = np.mean(centres, axis=0) if centres else t
            c = c - (n @ (c - t) - obj["offset"] / np.linalg.norm(obj["normal"])) * n
            V, F = meshes.square(c, n, 0.5 * hand_size)
            planes.append((c, n))
        else:
            V, F = meshes.transform(payload_mesh(obj, source, f"obstacles[{i}]."), R, t)
        parts.append(Part("obstacle", obj["name"], V, F, OBSTACLE_RGBA))
    pts = np.array([c.point for c in grasp.contacts], float).reshape(-1, 3)
    nrm = np.array([c.normal for c in grasp.contacts], float).reshape(-1, 3)
    return Scene(parts, pts, nrm, [c.link for c in grasp.contacts], np.array(centres, float).reshape(-1, 3), planes)


def view_direction(scene: Scene) -> np.ndarray:
    """A unit vector from the payload toward a camera that shows the grasp well.

    Candidates on a sphere are scored by how many contacts face the camera (normal · d > −0.2),
    and how spread out they appear (smallest projected distance between two of them), among the
    directions 37° to 63° off the line from the hand root frame's origin to the payload (an oblique view of the
    open side of the hand). A camera on the solid side of a plane obstacle would look through
    it: such directions are left out (and the oblique band too when no direction in it is left).
    """
    hand = np.vstack([p.vertices for p in scene.parts if p.kind == "hand"] or [np.zeros((1, 3))])
    centre = scene.payload_centres.mean(axis=0) if len(scene.payload_centres) else hand.mean(axis=0)
    away = centre if np.linalg.norm(centre) > 1e-6 else centre - hand.mean(axis=0)   # from the root frame's origin
    away = away / (np.linalg.norm(away) or 1.0)
    k = np.arange(400) + 0.5
    z = 1 - 2 * k / 400
    r = np.sqrt(1 - z * z)
    a = np.pi * (3 - np.sqrt(5)) * k
    cands = np.stack([r * np.cos(a), r * np.sin(a), z], axis=1)
    cands = cands[np.abs(cands[:, 2]) < 0.9]          # not straight down the vertical axis
    pts, nrm = scene.points, scene.normals
    scale = max(np.ptp(hand, axis=0).max(), 1e-3)
    lo, hi = scene.bounds()
    camera = centre + 2.0 * float(np.max(hi - lo)) * cands        # about where the renderers put it
    for p0, n in scene.planes:
        cands, camera = cands[(camera - p0) @ n > 0], camera[(camera - p0) @ n > 0]
    oblique = (cands @ away > 0.45) & (cands @ away < 0.8)   # 37° to 63° off the palm-to-payload line
    if oblique.any():
        cands = cands[oblique]
    best, best_score = away, -np.inf
    for d in cands:
        score = 0.0
        if len(pts):
            score += float(np.mean(nrm @ d > -0.2))
            if len(pts) > 1:
                P = pts - np.outer(pts @ d, d)
                gaps = np.linalg.norm(P[:, None] - P[None], axis=-1)[np.triu_indices(len(P), 1)]
                score += 0.5 * min(1.0, gaps.min() / (0.1 * scale))
        if score > best_score:
            best, best_score = d, score
    return best
