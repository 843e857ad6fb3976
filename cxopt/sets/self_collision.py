"""Ψ_self: the hand in collision with itself, split as in the paper's eq. (4).

* :class:`FingerSelfCollision` Ψ_self,i — finger i's links against each other and against the
  palm (the palm is proximal to every finger, so this still depends on θ_i only).
* :class:`FingerPairCollision` Ψ_self,ij — any link of finger i against any link of finger j.

Excluded link pairs: adjacent links (one is the other's nearest ancestor with geometry) and pairs
already touching at the hand's neutral configuration (model artefacts). The test is coal's exact
collision test on the URDF collision objects, run by ``pin.computeCollisions`` on the set's
collision pairs (``margin`` = 0: overlap or touch); with a margin
> 0 it is ``min signed distance < margin`` instead.
"""

from __future__ import annotations

from .base import CXSet
from .parts import PALM, PairSet, adjacent, hand_parts, joint_coords, neutral_contacts, part_joints


class _SelfSet(CXSet):
    """Link pairs of the hand tested together; ``links`` names the links involved."""

    def __init__(self, instance, link_pairs: list[tuple[str, str]], margin: float = 0.0):
        hand = instance.hand
        self.instance = instance
        skip = neutral_contacts(hand)
        self.link_pairs = [(a, b) for a, b in link_pairs if not adjacent(hand, a, b) and (a, b) not in skip]
        geo = hand.link_geometries
        gpairs = [(ga, gb) for a, b in self.link_pairs for ga in geo[a] for gb in geo[b]]
        self.pairs = PairSet(hand, gpairs)
        self.margin = float(margin)

    def contains(self, cfg) -> bool:
        if self.margin > 0.0:
            return self.min_distance(cfg) < self.margin
        return self.pairs.place(cfg.data).any_collision()

    def contains_q(self, q) -> bool:
        """:meth:`contains` from joint values alone, q shape=(nq,) [rad] (margin 0; the grid's fast path)."""
        if self.margin > 0.0:
            raise ValueError("contains_q supports margin 0 only")
        return self.pairs.any_collision_at(q)

    def colliding_links(self, cfg) -> list[tuple[str, str]]:
        """The link pairs in collision (margin 0)."""
        hand = self.instance.hand
        hits = [self.pairs.pairs[k] for k in self.pairs.place(cfg.data).colliding()]
        return sorted({(hand.link_of_geometry(a), hand.link_of_geometry(b)) for a, b in hits})

    def min_distance(self, cfg) -> float:
        """Smallest signed distance [m] over the set's link pairs."""
        return self.pairs.place(cfg.data).min_distance()

    def rows(self, sym):
        """Smooth gap [m] per link pair, labelled ``a|b``, with the pairs' sphere-set error bounds
        (:func:`cxopt.nlp.rows.self_rows`; not included in the gap)."""
        from ..nlp.rows import self_rows
        return self_rows(sym, self.link_pairs)


class FingerSelfCollision(_SelfSet):
    """Ψ_self,i: finger i against itself and the palm; depends on θ_i only (eq. 8)."""

    def __init__(self, instance, finger: str, margin: float = 0.0):
        parts = hand_parts(instance.hand)
        own = parts[finger]
        pairs = [(a, b) for k, a in enumerate(own) for b in own[k + 1:]] + [(p, a) for p in parts[PALM] for a in own]
        super().__init__(instance, pairs, margin)
        self.finger = finger
        self.name = f"self[{finger}]"

    def depends_on(self, space) -> list[int]:
        return joint_coords(space, part_joints(self.instance.hand, self.finger))


class FingerPairCollision(_SelfSet):
    """Ψ_self,ij: fingers i and j against each other; depends on θ_i and θ_j only (eq. 7)."""

    def __init__(self, instance, finger_i: str, finger_j: str, margin: float = 0.0):
        parts = hand_parts(instance.hand)
        pairs = [(a, b) for a in parts[finger_i] for b in parts[finger_j]]
        super().__init__(instance, pairs, margin)
        self.fingers = (finger_i, finger_j)
        self.name = f"self[{finger_i},{finger_j}]"

    def depends_on(self, space) -> list[int]:
        hand = self.instance.hand
        return sorted(set(joint_coords(space, part_joints(hand, self.fingers[0])))
                      | set(joint_coords(space, part_joints(hand, self.fingers[1]))))
