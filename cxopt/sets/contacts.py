"""Contacts of a CX point from coal distance results: one per (link, payload).

For every link with collision geometry and every payload, coal's signed distance between the
link's collision objects and the posed payload shape (GJK when apart, EPA depth when
penetrating) is taken; the link's object with the smallest signed distance gives the contact.
A contact exists when that distance is ≤ ``tolerance``. Its point is coal's witness point on the
payload's surface, its normal the payload's outward normal there (opposite coal's link→payload
normal), both in the hand root frame; ``signed_distance`` < 0 is a penetration depth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..grasp import Contact
from .parts import PairSet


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
        return Contact(link=self.link, object=payload_name, point=[float(v) for v in self.point],
                       normal=[float(v) for v in self.normal], signed_distance=float(self.distance))


class ContactFinder:
    """Distances and contacts between the hand's links and the instance's payloads."""

    def __init__(self, instance, links: list[str] | None = None):
        self.instance = instance
        hand = instance.hand
        self._geo = hand.link_geometries
        self.links = [lk for lk in (links or hand.links) if lk in self._geo]
        self._groups: dict[tuple[tuple[str, ...], int], PairSet] = {}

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
        results = self._group(links, j).place(data, [placement]).distances()
        out, k = [], 0
        for lk in links:
            n = len(self._geo[lk])
            res = min(results[k:k + n], key=lambda r: r.min_distance)
            k += n
            if res.min_distance <= upto:
                out.append(_link_distance(lk, j, res, placement))
        return out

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
