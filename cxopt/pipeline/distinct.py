"""When two grasps are the same grasp.

Two grasps of one instance are the same when their payload poses agree (1 mm, ~1°) and either
their joints agree (1°) or their contacts do: the same (link, payload) pairs, each contact
point within 1 mm. Payload orientations are compared up to the shape's symmetries: two poses
that put the payload in the same place are the same pose (a sphere's orientation is not
compared, a cylinder's or capsule's only by its axis, up to sign; a box's or ellipsoid's up to
the turns that map it onto itself: half turns about its axes, and quarter turns or axis swaps
where sizes are equal; polytopes and meshes have none). The contact test catches grasps that differ only in joints that touch
nothing (a link touching the payload at its joint, a free distal joint beyond it): the same
contacts, the same quality, another value of a joint no contact depends on.

    a, b = grasp_point(g1), grasp_point(g2)     # from cxopt.grasp.Grasp records
    same_grasp(a, b)
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import permutations, product

import numpy as np

from ..configuration import placement

JOINT_TOL = float(np.radians(1.0))   # [rad]
POSITION_TOL = 1e-3                  # [m], payload positions
ROTATION_TOL = float(np.radians(1.0))   # [rad], payload orientations
SIZE_TIE = 1e-9                      # [m], sizes equal for a symmetry of a box or ellipsoid
CONTACT_TOL = 1e-3                   # [m], contact points
QUALITY_TIE = 1e-6                   # quality differences up to this are ties (copies agree to ~1e-12)

__all__ = ["GraspPoint", "grasp_point", "representatives", "same_grasp", "same_pose", "symmetry"]


@dataclass(frozen=True)
class GraspPoint:
    """What :func:`same_grasp` compares. ``q``: joints sorted by name [rad], shape=(nq,);
    ``poses``: per payload (position [m] shape=(3,), quaternion [w, x, y, z], its shape's
    symmetry: ``"all"``, ``"axis"`` (about local z, and half turns across it) or the rotation
    matrices that map it onto itself, shape=(k, 3, 3)); ``contacts``: (link, payload) -> contact
    point [m] shape=(3,), in the hand root frame."""

    q: np.ndarray
    poses: tuple
    contacts: dict


def grasp_point(grasp=None, *, joints: dict | None = None, objects: list | None = None,
                contacts: list | None = None) -> GraspPoint:
    """The :class:`GraspPoint` of a :class:`~cxopt.grasp.Grasp` or of a grasp record's
    ``joints`` (name -> [rad]), ``objects`` (dicts with ``position``, ``quaternion``) and
    ``contacts`` (:class:`~cxopt.grasp.Contact` or dicts with ``link``, ``object``, ``point``)."""
    if grasp is not None:
        joints, objects, contacts = grasp.joints, grasp.objects, grasp.contacts
    q = np.array([joints[k] for k in sorted(joints)], float)
    poses = tuple((np.asarray(o["position"], float), np.asarray(o["quaternion"], float),
                   symmetry(o.get("shape", ""), o.get("size", []))) for o in objects)
    points = {}
    for c in contacts or []:
        get = c.get if isinstance(c, dict) else lambda key, c=c: getattr(c, key)
        points[(get("link"), get("object"))] = np.asarray(get("point"), float)
    return GraspPoint(q, poses, points)


def symmetry(shape: str, size) -> "str | np.ndarray":
    """The rotations that map a payload of ``shape`` and ``size`` (grasp-file fields) onto
    itself: ``"all"`` (sphere), ``"axis"`` (cylinder, capsule: any turn about local z, and half
    turns across it), else the proper signed permutations that keep the box's half extents or
    the ellipsoid's semi-axes, shape=(k, 3, 3) (the identity alone for other shapes)."""
    if shape == "sphere":
        return "all"
    if shape in ("cylinder", "capsule"):
        return "axis"
    mats = [np.eye(3)]
    if shape in ("box", "ellipsoid") and len(size) >= 3:
        h = np.asarray(size[:3], float)
        mats = []
        for perm in permutations(range(3)):
            for signs in product((1.0, -1.0), repeat=3):
                S = np.zeros((3, 3))
                S[range(3), perm] = signs
                if np.linalg.det(S) > 0 and np.all(np.abs(h[list(perm)] - h) <= SIZE_TIE):
                    mats.append(S)
    return np.array(mats)


def _turn(R: np.ndarray) -> float:
    """The angle [rad] of rotation matrix ``R``."""
    return float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)))


def same_pose(a: tuple, b: tuple) -> bool:
    """Payload poses ``(position, quaternion, symmetry)`` of :class:`GraspPoint` that put the
    payload in the same place: positions within ``POSITION_TOL``, orientations within
    ``ROTATION_TOL`` up to the shape's symmetry."""
    (ta, qa, sym), (tb, qb, _) = a, b
    if np.linalg.norm(ta - tb) > POSITION_TOL:
        return False
    if isinstance(sym, str) and sym == "all":
        return True
    Ra, Rb = placement(ta, qa).rotation, placement(tb, qb).rotation
    if isinstance(sym, str):                       # "axis": compare the axes, up to sign
        return float(np.arccos(min(1.0, abs(float(Ra[:, 2] @ Rb[:, 2]))))) <= ROTATION_TOL
    return min(_turn(Ra.T @ Rb @ S) for S in sym) <= ROTATION_TOL


def same_grasp(a: GraspPoint, b: GraspPoint) -> bool:
    """Same payload poses, and the same joints or the same contacts (see the module doc)."""
    if not all(same_pose(pa, pb) for pa, pb in zip(a.poses, b.poses)):
        return False
    if a.q.shape == b.q.shape and np.max(np.abs(a.q - b.q), initial=0.0) <= JOINT_TOL:
        return True
    return bool(a.contacts) and a.contacts.keys() == b.contacts.keys() and all(
        np.linalg.norm(a.contacts[k] - b.contacts[k]) <= CONTACT_TOL for k in a.contacts)


def representatives(points: list[GraspPoint], quality: list[float]) -> list[int]:
    """For each grasp, the index of the grasp that stands for it, shape=(len(points),): itself
    when it is kept. In order, a grasp is kept unless it is :func:`same_grasp` as one kept
    before; the better of the two (higher ``quality``, the earlier on a tie) then stands for
    both, and for those the other stood for (higher by more than ``QUALITY_TIE``)."""
    rep = list(range(len(points)))
    kept: list[int] = []
    for i, p in enumerate(points):
        j = next((k for k in kept if same_grasp(p, points[k])), None)
        if j is None:
            kept.append(i)
        elif quality[i] > quality[j] + QUALITY_TIE:
            kept[kept.index(j)] = i
            rep = [i if r == j else r for r in rep]
        else:
            rep[i] = j
    return rep
