"""Contacts of a CX point from coal distance results: one per (link, payload).

For every link with collision geometry and every payload, coal's signed distance between the
link's collision objects and the posed payload shape (GJK when apart, EPA depth when
penetrating) is taken; the link's object with the smallest signed distance gives the contact.
A contact exists when that distance is ≤ ``tolerance``. Its point is coal's witness point on the
payload's surface, its normal the payload's outward normal there (opposite coal's link→payload
normal), both in the hand root frame; ``signed_distance`` < 0 is a penetration depth. Where
coal's depth is not the depth into the payload's solid (a non-convex mesh), the payload measures
it itself, with its own contact point and normal (:mod:`cxopt.geometry.penetration`).
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np

from ..geometry.shape import Shape
from ..grasp import Contact
from .parts import PairSet

# [m] a link is left out of a query ``upto`` a distance when a lower bound on its distance
# exceeds that distance by more than this (coal's own distances are far more accurate)
CULL_MARGIN = 1e-4


@dataclass(frozen=True)
class LinkDistance:
    """Signed distance [m] of one link to one payload with its witness points and normal."""

    link: str
    payload: int
    distance: float
    point: np.ndarray          # on the payload surface, shape=(3,) [m]
    hand_point: np.ndarray     # on the link surface, shape=(3,) [m]
    normal: np.ndarray         # payload outward unit normal, shape=(3,)

    def contact(self, payload_name: str) -> Contact:
        """This distance as a grasp record's :class:`~cxopt.grasp.Contact` with payload ``payload_name``."""
        return Contact(link=self.link, object=payload_name, point=[float(v) for v in self.point],
                       normal=[float(v) for v in self.normal], signed_distance=float(self.distance))


class ContactFinder:
    """Distances and contacts between the hand's links and the instance's payloads.

    ``exact_depth``: penetrations measured into the payload's solid where coal's depth is not
    (a non-convex mesh; ~3 ms a penetrating link, so the warm starter's and the grid's many
    samples keep coal's depth, and the verifier measures the points they lead to).
    """

    def __init__(self, instance, links: list[str] | None = None, *, exact_depth: bool = True):
        self.instance = instance
        self.exact_depth = bool(exact_depth)
        hand = instance.hand
        self._geo = hand.link_geometries
        self.links = [lk for lk in (links or hand.links) if lk in self._geo]
        self._groups: dict[tuple[tuple[str, ...], int], PairSet] = {}
        self._bounded: dict[int, bool] = {}
        self._ball_cache: dict[tuple[str, ...], tuple] = {}

    def _group(self, links: tuple[str, ...], j: int) -> PairSet:
        """One pair set for every collision object of ``links`` against payload ``j`` (cached)."""
        key = (links, j)
        if key not in self._groups:
            hand = self.instance.hand
            self._groups[key] = PairSet(hand, [(g, ("extra", 0)) for lk in links for g in self._geo[lk]],
                                        [self.instance.payloads[j].shape.coal_geometry()])
        return self._groups[key]

    def distances_at(self, data, placement, links: list[str], j: int, upto: float = np.inf) -> list[LinkDistance]:
        """The smallest signed distance of each of ``links`` (each with collision geometry) to
        payload ``j`` placed at ``placement`` (``pin.SE3``, hand root frame), the hand's joint
        placements taken from ``data`` (a ``pin.Data`` after forward kinematics): one coal call.
        Links farther than ``upto`` [m] are left out."""
        links = tuple(links)
        if np.isfinite(upto):
            links = self._maybe_within(data, placement, links, j, upto)
            if not links:
                return []
        group = self._group(links, j).place(data, [placement])
        results = group.distances()
        shape = self.instance.payloads[j].shape
        # coal's distance is the answer unless the payload measures penetrations itself: then
        # only the nearest pair of a link is made a LinkDistance
        plain = not self.exact_depth or type(shape).penetration is Shape.penetration
        out, k = [], 0
        for lk in links:
            n = len(self._geo[lk])
            if plain:
                i = min(range(k, k + n), key=lambda i: results[i].min_distance)
                if results[i].min_distance <= upto:
                    out.append(_link_distance(lk, j, results[i], placement))
            else:
                deep = [self._deeper(shape, group, k + i, results[k + i], placement, lk, j) for i in range(n)]
                best = min(deep, key=lambda d: d.distance)
                if best.distance <= upto:
                    out.append(best)
            k += n
        return out

    def _deeper(self, shape, group: PairSet, pair: int, res, placement, link: str, j: int) -> LinkDistance:
        """Pair ``pair``'s coal result as a :class:`LinkDistance`, unless the payload measures a
        penetration itself (:meth:`~cxopt.geometry.shape.Shape.penetration`: a non-convex mesh,
        where coal's depth is the depth into one triangle, not into the solid)."""
        d = _link_distance(link, j, res, placement)
        if not self.exact_depth or (d.distance >= 0.0 and not self._inside(shape, d, placement)):
            return d
        gid = group.pairs[pair][0]
        M = placement.actInv(group.data.oMg[gid])
        R = placement.rotation
        deep = shape.penetration(group.model.geometryObjects[gid].geometry, coal.Transform3s(M.rotation, M.translation),
                                 placement.actInv(d.hand_point), R.T @ d.normal)
        if deep is None:
            return d
        depth, on_payload, on_link, normal = deep
        return LinkDistance(link, j, -depth, placement.act(on_payload), placement.act(on_link), R @ normal)

    @staticmethod
    def _inside(shape, d: LinkDistance, placement) -> bool:
        """Whether coal's witness point on the link lies inside a payload that measures its own
        penetrations (a link wholly inside a mesh crosses no triangle: coal finds a gap)."""
        if type(shape).penetration is Shape.penetration:
            return False
        return bool(shape.sd(placement.actInv(d.hand_point)[None])[0] < 0.0)

    def _maybe_within(self, data, placement, links: tuple[str, ...], j: int, upto: float) -> tuple[str, ...]:
        """The ``links`` that may lie within ``upto`` [m] of payload ``j``: a broad phase for
        payloads whose shape bounds its distance more cheaply than coal's exact query
        (:meth:`~cxopt.geometry.shape.Shape.sd_lower_bound`, e.g. meshes): a link whose covering
        balls (:func:`covering_balls`) all lie farther than ``upto`` + :data:`CULL_MARGIN` is
        left out, which coal's distance would have done too."""
        shape = self.instance.payloads[j].shape
        if j not in self._bounded:
            self._bounded[j] = shape.sd_lower_bound(np.zeros((1, 3))) is not None
        if not self._bounded[j]:
            return links
        joints, which, centres, radii, owner = self._balls(links)
        R = np.array([data.oMi[i].rotation for i in joints])
        t = np.array([data.oMi[i].translation for i in joints])
        world = np.einsum("kab,kb->ka", R[which], centres) + t[which]
        local = (world - placement.translation) @ placement.rotation
        near = shape.sd_lower_bound(local) - radii <= upto + CULL_MARGIN
        keep = set(owner[near].tolist())
        return tuple(lk for i, lk in enumerate(links) if i in keep)

    def _balls(self, links: tuple[str, ...]):
        """Covering balls of ``links``' collision objects (cached): the joints they move with,
        per ball its joint's index in those, centre in the joint frame shape=(k, 3) [m], radius
        shape=(k,) [m] and link's index in ``links``."""
        if links not in self._ball_cache:
            objects = self.instance.hand.collision_model.geometryObjects
            rows = [(objects[g].parentJoint, c, r, i) for i, lk in enumerate(links) for g in self._geo[lk]
                    for c, r in zip(*covering_balls(objects[g]))]
            joints = sorted({row[0] for row in rows})
            self._ball_cache[links] = (joints, np.array([joints.index(row[0]) for row in rows]),
                                       np.array([row[1] for row in rows]), np.array([row[2] for row in rows]),
                                       np.array([row[3] for row in rows]))
        return self._ball_cache[links]

    def link_distance(self, cfg, link: str, j: int) -> LinkDistance:
        """The smallest signed distance of ``link`` to payload ``j`` at ``cfg``."""
        return self.distances_at(cfg.data, cfg.payload_placement(j), [link], j)[0]

    def distances(self, cfg, links: list[str] | None = None, payloads: list[int] | None = None
                  ) -> list[LinkDistance]:
        """Every (link, payload) distance, links in hand order."""
        known = set(self.links)
        links = self.links if links is None else [lk for lk in links if lk in known]
        payloads = range(len(self.instance.payloads)) if payloads is None else payloads
        if not links:
            return []
        return [d for j in payloads for d in self.distances_at(cfg.data, cfg.payload_placement(j), links, j)]

    def contacts(self, cfg, tolerance: float, links: list[str] | None = None,
                 payloads: list[int] | None = None) -> list[LinkDistance]:
        """The (link, payload) distances ≤ ``tolerance`` [m]: the contacts, one per pair."""
        return [d for d in self.distances(cfg, links, payloads) if d.distance <= tolerance]


def covering_balls(obj) -> tuple[np.ndarray, np.ndarray]:
    """Balls whose union contains a collision object (``pin.GeometryObject``): centres in its
    joint's frame shape=(k, 3) [m], radii shape=(k,) [m]. A sphere is its own ball; any other
    shape's local bounding box is cut along its longest side into k ≈ longest / second-longest
    equal parts, each in the ball through its corners (a 20×20×54 mm phalanx: 3 balls of radius
    16.8 mm instead of one of 30.5 mm)."""
    import coal

    geom, M = obj.geometry, obj.placement
    if isinstance(geom, coal.Sphere):
        return np.array([M.translation]), np.array([geom.radius])
    geom.computeLocalAABB()
    lo, hi = np.array(geom.aabb_local.min_), np.array(geom.aabb_local.max_)
    size = hi - lo
    order = np.argsort(size)[::-1]
    k = int(np.clip(np.ceil(size[order[0]] / max(size[order[1]], 1e-9)), 1, 16))
    part = size.copy()
    part[order[0]] /= k
    steps = (np.arange(k) + 0.5)[:, None] * part[order[0]] * np.eye(3)[order[0]]
    centres = lo + 0.5 * part * (np.arange(3) != order[0]) + steps
    in_joint = centres @ np.asarray(M.rotation).T + np.asarray(M.translation)
    return in_joint, np.full(k, 0.5 * float(np.linalg.norm(part)))


def _link_distance(link: str, j: int, res, placement) -> LinkDistance:
    """A :class:`LinkDistance` from coal's distance result ``res`` (link object → payload)."""
    p_hand = np.array(res.getNearestPoint1(), dtype=float)
    p_obj = np.array(res.getNearestPoint2(), dtype=float)
    n = -np.array(res.normal, dtype=float)
    norm = np.linalg.norm(n)
    if not np.isfinite(norm) or norm < 1e-9:
        n = p_obj - np.asarray(placement.translation)      # fall back to the radial direction
        norm = np.linalg.norm(n)
        n = n / norm if norm > 1e-12 else np.array([1.0, 0.0, 0.0])
    else:
        n = n / norm
    return LinkDistance(link, j, float(res.min_distance), p_obj, p_hand, n)


def as_contacts(instance, found: list[LinkDistance]) -> list[Contact]:
    """Grasp-file contacts of :meth:`ContactFinder.contacts` results."""
    return [d.contact(instance.payloads[d.payload].name) for d in found]
