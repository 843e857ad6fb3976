"""When two grasps are the same grasp.

Two grasps of one instance are the same when their payload poses agree (1 mm, ~1°) and either
their joints agree (1°) or their contacts do: the same (link, payload) pairs, each contact
point within 1 mm. The contact test catches grasps that differ only in joints that touch
nothing (a link touching the payload at its joint, a free distal joint beyond it): the same
contacts, the same quality, another value of a joint no contact depends on.

    a, b = grasp_point(g1), grasp_point(g2)     # from cxopt.grasp.Grasp records
    same_grasp(a, b)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

JOINT_TOL = float(np.radians(1.0))   # [rad]
POSITION_TOL = 1e-3                  # [m], payload positions
ROTATION_TOL = float(np.radians(1.0))   # [rad], payload orientations
CONTACT_TOL = 1e-3                   # [m], contact points
QUALITY_TIE = 1e-6                   # quality differences up to this are ties (copies agree to ~1e-12)

__all__ = ["GraspPoint", "grasp_point", "representatives", "same_grasp"]


@dataclass(frozen=True)
class GraspPoint:
    """What :func:`same_grasp` compares. ``q``: joints sorted by name [rad], shape=(nq,);
    ``poses``: per payload (position [m] shape=(3,), quaternion [w, x, y, z]); ``contacts``:
    (link, payload) -> contact point [m] shape=(3,), in the hand root frame."""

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
    poses = tuple((np.asarray(o["position"], float), np.asarray(o["quaternion"], float)) for o in objects)
    points = {}
    for c in contacts or []:
        get = c.get if isinstance(c, dict) else lambda key, c=c: getattr(c, key)
        points[(get("link"), get("object"))] = np.asarray(get("point"), float)
    return GraspPoint(q, poses, points)


def same_grasp(a: GraspPoint, b: GraspPoint) -> bool:
    """Same payload poses, and the same joints or the same contacts (see the module doc)."""
    for (ta, qa), (tb, qb) in zip(a.poses, b.poses):
        if np.linalg.norm(ta - tb) > POSITION_TOL:
            return False
        if 2.0 * np.arccos(min(1.0, abs(float(np.dot(qa, qb))) / (np.linalg.norm(qa) * np.linalg.norm(qb)))) \
                > ROTATION_TOL:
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
