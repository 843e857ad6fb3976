"""Ψ_obst: the hand (or a payload) in collision with a fixed obstacle (paper sec. III-6, eq. 6).

* :class:`ObstacleCollision` Ψ_obst,i — a hand part (finger or palm) against one obstacle. An
  obstacle fixed to the hand depends on the part's joints only (eq. 9); one fixed to a payload's
  frame (a table under the payload) also on that payload's pose.
* :class:`PayloadPayloadCollision` — two payloads overlapping (only with several payloads).
"""

from __future__ import annotations

import coal

from .base import CXSet
from .parts import PairSet, hand_parts, joint_coords, link_gids, part_joints


class ObstacleCollision(CXSet):
    """Ψ_obst,i: hand part ``part`` overlaps or touches obstacle ``k``."""

    def __init__(self, instance, part: str, obstacle: int):
        hand = instance.hand
        self.instance = instance
        self.part = part
        self.k = int(obstacle)
        self.obstacle = instance.obstacles[self.k]
        self.name = f"obstacle[{part}|{self.obstacle.name}]"
        self.pairs = PairSet(hand, [(g, ("extra", 0)) for g in link_gids(hand, hand_parts(hand)[part])],
                             [self.obstacle.shape.coal_geometry()])

    def depends_on(self, space) -> list[int]:
        out = set(joint_coords(space, part_joints(self.instance.hand, self.part)))
        if self.obstacle.frame != "hand":
            out |= set(space.indices(payload=self.obstacle.frame))
        return sorted(out)

    def contains(self, cfg) -> bool:
        M = cfg.obstacle_placement(self.k)
        return self.pairs.place(cfg.data, [M]).any_collision()

    def rows(self, sym):
        """Smooth signed distance [m] of each of the part's links to the obstacle, labelled by link,
        with the links' sphere-set error bounds (:func:`cxopt.nlp.rows.obstacle_rows`)."""
        from ..nlp.rows import obstacle_rows
        return obstacle_rows(sym, hand_parts(self.instance.hand)[self.part], self.k)


class PayloadPayloadCollision(CXSet):
    """Payloads ``a`` and ``b`` overlap or touch; depends on both poses."""

    def __init__(self, instance, a: int, b: int):
        self.instance = instance
        self.a, self.b = int(a), int(b)
        pa, pb = instance.payloads[self.a], instance.payloads[self.b]
        self.name = f"payloads[{pa.name}|{pb.name}]"
        # the functor keeps raw pointers to its geometries: hold them as long as it lives (else
        # their memory is reused and the test reads whatever is there; see tests/test_sets.py)
        self._geometries = (pa.shape.coal_geometry(), pb.shape.coal_geometry())
        self._f = coal.ComputeCollision(*self._geometries)

    def depends_on(self, space) -> list[int]:
        ps = self.instance.payloads
        return sorted(set(space.indices(payload=ps[self.a].name)) | set(space.indices(payload=ps[self.b].name)))

    def contains(self, cfg) -> bool:
        res = coal.CollisionResult()
        return bool(self._f(cfg.payload_placement(self.a), cfg.payload_placement(self.b),
                            coal.CollisionRequest(), res))

    def rows(self, sym):
        """Smooth signed distance [m] between the two payloads (:func:`cxopt.nlp.rows.payload_pair_rows`)."""
        from ..nlp.rows import payload_pair_rows
        return payload_pair_rows(sym, self.a, self.b)


__all__ = ["ObstacleCollision", "PayloadPayloadCollision"]
