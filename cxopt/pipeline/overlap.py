"""Payloads that overlap the part of the hand no free joint moves (for ``cxopt check``).

A link that no free joint moves (the palm, and any finger whose joints are all frozen) stays
where it is at the instance's nominal configuration. A payload whose pose is frozen and that
lies deeper than the penetration tolerance inside such a link can never be part of a verified
grasp: that is an instance error. For a payload whose position is free the same overlap at the
nominal position, and at every corner of its position bounds, is reported as a warning (the
solver may still move the payload out; with a free rotation or a palm of several convex
pieces the corners do not bound the depth everywhere in the bounds).
"""

from __future__ import annotations

import itertools

import numpy as np
import pinocchio as pin

from ..configuration import placement
from ..errors import InstanceError
from ..sets import ContactFinder
from ..sets.contacts import LinkDistance


def fixed_links(instance) -> list[str]:
    """Links with collision geometry that no free joint of ``instance`` moves."""
    hand, free = instance.hand, set(instance.free_joints)
    return [lk for lk in hand.links if lk in hand.link_geometries and not free & set(hand.movable_joints_to(lk))]


def _deepest(instance, finder, data, links, j: int, position) -> LinkDistance | None:
    p = instance.payloads[j]
    tol = instance.thresholds.penetration_tolerance
    found = finder.distances_at(data, placement(position, p.quaternion), links, j, upto=-tol)
    return min(found, key=lambda d: d.distance, default=None)


def overlaps(instance) -> tuple[list[InstanceError], list[str]]:
    """(errors, warnings) for payloads overlapping links no free joint moves, at the nominal
    configuration: an :class:`InstanceError` per frozen payload deeper than the penetration
    tolerance inside such a link, a warning line per free payload that is that deep at its
    nominal position and at every corner of its position bounds."""
    links = fixed_links(instance)
    errors: list[InstanceError] = []
    warnings: list[str] = []
    if not links:
        return errors, warnings
    finder = ContactFinder(instance, links, exact_depth=True)
    data = instance.hand.model.createData()
    pin.forwardKinematics(instance.hand.model, data, instance.q_nominal)
    tol_mm = instance.thresholds.penetration_tolerance * 1e3
    for j, p in enumerate(instance.payloads):
        d = _deepest(instance, finder, data, links, j, p.position)
        if d is None:
            continue
        where = f"{-d.distance * 1e3:.1f} mm inside link {d.link}, which no free joint moves"
        key = f"payloads[{j}].position"
        if p.pose_dim == 0:
            errors.append(InstanceError(instance.path, key, f"payload {p.name} lies {where}: no grasp can pass "
                                        f"verification (penetration tolerance {tol_mm:g} mm)"))
            continue
        free = np.flatnonzero(p.free_position)
        corners = []
        for pick in itertools.product((0, 1), repeat=len(free)):
            c = p.position.copy()
            for i, side in zip(free, pick):
                c[i] = (p.position_lower, p.position_upper)[side][i]
            corners.append(c)
        if all(_deepest(instance, finder, data, links, j, c) is not None for c in corners):
            bounds = " and at every corner of its position bounds" if len(free) else ""
            warnings.append(f"{instance.path}: {key}: payload {p.name} lies {where}, at its nominal "
                            f"position{bounds} (is the position in the hand's root frame?)")
    return errors, warnings
