"""Ψ_pyld,i: a hand part in collision with a payload (paper sec. III-5, eq. 5).

One set per (part, payload): the part's collision objects (a finger's links, or the palm's)
against the payload's exact coal geometry at its pose. Ψ_pyld = ∪_i Ψ_pyld,i; the grasps of
eq. (2) lie on its boundary ∂Ψ_pyld. Depends on the part's joints and the payload's pose (eq. 10).
"""

from __future__ import annotations

from .base import CXSet
from .parts import PairSet, hand_parts, joint_coords, link_gids, part_joints


class PayloadCollision(CXSet):
    """Ψ_pyld,i,j: part ``part`` (a finger name or ``"palm"``) overlaps or touches payload ``j``."""

    def __init__(self, instance, part: str, payload: int):
        hand = instance.hand
        self.instance = instance
        self.part = part
        self.payload = int(payload)
        self.links = hand_parts(hand)[part]
        p = instance.payloads[self.payload]
        self.name = f"payload[{part}|{p.name}]"
        self.pairs = PairSet(hand, [(g, ("extra", 0)) for g in link_gids(hand, self.links)],
                             [p.shape.coal_geometry()])

    def depends_on(self, space) -> list[int]:
        hand = self.instance.hand
        pose = space.indices(payload=self.instance.payloads[self.payload].name)
        return sorted(set(joint_coords(space, part_joints(hand, self.part))) | set(pose))

    def contains(self, cfg) -> bool:
        return self.pairs.place(cfg.data, [cfg.payload_placement(self.payload)]).any_collision()

    def min_distance(self, cfg) -> float:
        """Smallest signed distance [m] of the part to the payload (negative: penetration)."""
        return self.pairs.place(cfg.data, [cfg.payload_placement(self.payload)]).min_distance()

    def rows(self, sym):
        """Smooth signed distance [m] of each of the part's links to the payload, labelled by link
        (:func:`cxopt.nlp.rows.payload_rows`)."""
        from ..nlp.rows import payload_rows
        return payload_rows(sym, self.links, self.payload)
