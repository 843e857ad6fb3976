"""What the collision sets are made of: hand parts, link pairs, and coal pair tests.

A *part* is a finger (its own links) or ``"palm"`` (every link with collision geometry that
belongs to no finger). Only links with collision geometry appear. A set reads a CX point through
``cfg.data`` (Pinocchio data after forward kinematics at ``cfg.q``) and
``cfg.payload_placement(j)`` (``pin.SE3``, hand root frame), so any object with those members (a
:class:`~cxopt.configuration.Configuration`, or the grid's reusable point) can be tested.
"""

from __future__ import annotations

import warnings
from functools import lru_cache
from typing import TYPE_CHECKING

import coal
import pinocchio as pin

if TYPE_CHECKING:  # pragma: no cover
    from ..hand.model import HandModel
    from ..instance import Instance

PALM = "palm"


def hand_parts(hand: "HandModel") -> dict[str, list[str]]:
    """Part name -> its links with collision geometry (fingers in hand order, then ``"palm"``)."""
    geo = hand.link_geometries
    out = {f.name: [lk for lk in f.links if lk in geo] for f in hand.fingers}
    in_fingers = {lk for f in hand.fingers for lk in f.links}
    out[PALM] = [lk for lk in hand.links if lk in geo and lk not in in_fingers]
    return out


def part_joints(hand: "HandModel", part: str) -> list[str]:
    """Movable joints that move any link of ``part`` (for the palm: the palm joints, if any)."""
    names = {j for lk in hand_parts(hand)[part] for j in hand.movable_joints_to(lk)}
    return [j for j in hand.joint_names if j in names]


def geometric_parent(hand: "HandModel", link: str) -> str | None:
    """Nearest ancestor of ``link`` that has collision geometry (None at the root)."""
    chain = hand.chain(link)[:-1]
    return next((lk for lk in reversed(chain) if lk in hand.link_geometries), None)


def adjacent(hand: "HandModel", a: str, b: str) -> bool:
    """Links a and b are adjacent: one is the other's nearest geometric ancestor."""
    return geometric_parent(hand, a) == b or geometric_parent(hand, b) == a


@lru_cache(maxsize=16)
def neutral_contacts(hand: "HandModel") -> frozenset[tuple[str, str]]:
    """Link pairs already in collision at the hand's neutral configuration (model artefacts,
    like an SRDF's ``disable_collisions reason="Default"``); never counted as self-collision."""
    data = hand.model.createData()
    pin.framesForwardKinematics(hand.model, data, hand.neutral())
    links = [lk for lk in hand.links if lk in hand.link_geometries]
    geo = hand.link_geometries
    pairs = [(ga, gb) for i, a in enumerate(links) for b in links[i + 1:] for ga in geo[a] for gb in geo[b]]
    ps = PairSet(hand, pairs)
    ps.place(data)
    out = set()
    for k in ps.colliding():
        a, b = (hand.link_of_geometry(g) for g in ps.pairs[k])
        out |= {(a, b), (b, a)}
    return frozenset(out)


class PairSet:
    """Collision pairs tested in Pinocchio's C++ loop (``pin.computeCollisions`` /
    ``pin.computeDistances``, i.e. coal on each pair) on a private copy of the hand's geometry
    model, plus ``extras``: coal geometries (payloads, obstacles) placed by the caller.

    ``pairs`` are (a, b) with a a hand object id and b a hand object id or ``("extra", e)``.
    Use: :meth:`place` (hand placements from ``data``, extras from ``extra_placements``), then
    :meth:`any_collision`, :meth:`colliding`, :meth:`distances` or :meth:`min_distance`.
    """

    def __init__(self, hand: "HandModel", pairs: list[tuple], extras: list[coal.CollisionGeometry] = ()):
        self.hand = hand
        self.model = hand.collision_model.copy()
        self.extra_ids = [self.model.addGeometryObject(
            pin.GeometryObject(f"extra{e}", 0, 0, pin.SE3.Identity(), geom)) for e, geom in enumerate(extras)]
        self.pairs = [(a, b) for a, b in pairs]
        for a, b in self.pairs:
            self.model.addCollisionPair(pin.CollisionPair(int(a), self._gid(b)))
        self.data = self.model.createData()
        _fresh_gjk(self.data)
        self.n = len(self.pairs)

    def _gid(self, b) -> int:
        return self.extra_ids[b[1]] if isinstance(b, tuple) else int(b)

    def place(self, data, extra_placements=()) -> "PairSet":
        """Hand objects from ``data`` (a ``pin.Data`` after forward kinematics), extras at
        ``extra_placements`` (``pin.SE3``, hand root frame)."""
        pin.updateGeometryPlacements(self.hand.model, data, self.model, self.data)
        for gid, M in zip(self.extra_ids, extra_placements):
            self.data.oMg[gid] = M
        return self

    def any_collision_at(self, q) -> bool:
        """Forward kinematics at ``q`` and the hand–hand pairs' test in one Pinocchio call
        (extras keep their last placement)."""
        if not self.n:
            return False
        if not hasattr(self, "_kin"):
            self._kin = self.hand.model.createData()
        return bool(pin.computeCollisions(self.hand.model, self._kin, self.model, self.data, q, True))

    def any_collision(self) -> bool:
        """True if any pair overlaps or touches (stops at the first)."""
        return bool(self.n) and bool(pin.computeCollisions(self.model, self.data, True))

    def colliding(self) -> list[int]:
        """Indices of the pairs in collision."""
        if not self.n:
            return []
        pin.computeCollisions(self.model, self.data, False)
        return [k for k in range(self.n) if self.data.collisionResults[k].isCollision()]

    def distances(self) -> list:
        """coal distance result of every pair (signed: EPA depth when penetrating)."""
        if not self.n:
            return []
        pin.computeDistances(self.model, self.data)
        return [self.data.distanceResults[k] for k in range(self.n)]

    def min_distance(self) -> float:
        """Smallest signed distance [m] over the pairs; +inf if there are none."""
        if not self.n:
            return float("inf")
        k = pin.computeDistances(self.model, self.data)
        return float(self.data.distanceResults[k].min_distance)


def link_gids(hand: "HandModel", links: list[str]) -> list[int]:
    return [g for lk in links for g in hand.link_geometries.get(lk, [])]


def payload_coords(space, instance: "Instance", payload_indices=None) -> list[int]:
    """CX coordinates of the payloads' poses (all payloads by default)."""
    idx = range(len(instance.payloads)) if payload_indices is None else payload_indices
    return sorted({k for j in idx for k in space.indices(payload=instance.payloads[j].name)})


def joint_coords(space, joints: list[str]) -> list[int]:
    """CX coordinates of the given joints (free ones only)."""
    js = set(joints)
    return [k for k, c in enumerate(space.coordinates) if c.kind == "joint" and c.name in js]


def _fresh_gjk(data) -> None:
    """Every query of ``data`` (a ``pin.GeometryData``) starts GJK from coal's default guess.
    Pinocchio enables coal's cached guess (each pair's last result), with which witness points
    on flat or line contacts, and with them exact Q, depended on what was checked before (Q1 up
    to 1e-3 apart for one grasp checked in another order)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)   # coal 3: superseded by gjk_initial_guess
        for req in list(data.distanceRequests) + list(data.collisionRequests):
            req.enable_cached_gjk_guess = False
