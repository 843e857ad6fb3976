"""Payloads out of the hand's reach (for ``cxopt check``).

A payload whose every point stays farther from the hand's root than any collision geometry of
the hand can get (:attr:`~cxopt.hand.model.HandModel.reach_bound`, over every configuration
within the joint limits) can touch no link: no grasp of it exists. Its nearest possible point
is bounded with its position set (the nominal position, each free component anywhere within
its bounds) and its bounding radius about its own origin, which holds for any orientation.
A warning, as a wrong frame or a wrong unit is the usual cause: such an instance is still
solved as written (and ``cxopt solve`` then finds no grasp).
"""

from __future__ import annotations

import numpy as np


def nearest_distance(payload) -> float:
    """A lower bound [m] on the distance from the hand's root origin of any point of ``payload``
    at any pose it may take (its position bounds, any orientation; 0 if it may cover the origin)."""
    closest = np.where(payload.free_position, np.clip(0.0, payload.position_lower, payload.position_upper),
                       payload.position)
    return max(0.0, float(np.linalg.norm(closest)) - float(payload.shape.bounding_radius))


def out_of_reach(instance) -> list[str]:
    """One warning line per payload that no link of the hand can touch (the module doc), naming
    the instance file and the payload's position key."""
    hand = instance.hand
    reach = hand.reach_bound
    out = []
    for j, p in enumerate(instance.payloads):
        d = nearest_distance(p)
        if d > reach + instance.thresholds.contact_tolerance:
            where = "within its position bounds " if any(p.free_position) else ""
            out.append(f"{instance.path}: payloads[{j}].position: payload {p.name} stays at least {d:.4g} m from "
                       f"the hand's root {where}and no link of hand {hand.name} reaches beyond {reach:.4g} m: "
                       "no contact is possible (is the position in the hand's root frame, in metres?)")
    return out
