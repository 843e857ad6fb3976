"""Ψ_{Q ≥ Q_min}: configurations whose grasp quality reaches Q_min (paper sec. III-7).

Q is Ferrari–Canny Q1 (:func:`cxopt.quality.q1`) of the configuration's contacts
(:mod:`cxopt.sets.contacts`: one point contact per (link, payload) with signed distance ≤ the
contact tolerance, penetrating ones included, as on the paper's grid) with the instance's
friction, cone edges and measure (``"q1"``: 6-D wrenches, torques divided by the torque scale L =
the instance's ``torque_scale`` or else the payload's radius about its centre of mass [m];
``"q1_forces"``: the paper's forces-only variant). Forces point into the payload (minus the
outward normal); torques are about the payload's centre of mass
(:meth:`~cxopt.configuration.Configuration.payload_center`). With several payloads Q is the
smallest of their qualities.
"""

from __future__ import annotations

import numpy as np

from ..configuration import payload_center, placement
from ..quality.q1 import primitive_wrenches, q1_of_wrenches, q1_upper_bound, unit_directions
from .base import CXSet
from .contacts import ContactFinder, LinkDistance


class QualityAtLeast(CXSet):
    """Ψ_{Q ≥ Q_min}: Q ≥ Q_min and Q > 0 (force closure); depends on every CX coordinate."""

    name = "quality"

    def __init__(self, instance, q_min: float | None = None, finder: ContactFinder | None = None):
        self.instance = instance
        self.q_min = instance.thresholds.q_min if q_min is None else float(q_min)
        self.tolerance = instance.thresholds.contact_tolerance
        self.finder = finder or ContactFinder(instance)
        self._directions = None

    @property
    def measure(self) -> str:
        """The instance's quality measure: ``"q1"`` (6-D wrenches) or ``"q1_forces"`` (forces only)."""
        return self.instance.quality_measure

    def depends_on(self, space) -> list[int]:
        return list(range(space.dim))

    def wrenches(self, found: list[LinkDistance], centers: list[np.ndarray] | None = None) -> list[np.ndarray]:
        """Primitive wrenches per payload (:func:`~cxopt.quality.q1.primitive_wrenches` of its
        contacts, shape=(N·m, d); shape=(0, d) without contacts); ``centers``: per payload its centre
        of mass shape=(3,) [m] in the hand root frame, the torque reference (at the nominal pose if None)."""
        inst = self.instance
        d = 3 if self.measure == "q1_forces" else 6
        out = []
        for j, p in enumerate(inst.payloads):
            mine = [c for c in found if c.payload == j]
            if not mine:
                out.append(np.zeros((0, d)))
                continue
            center = payload_center(p.shape, placement(p.position, p.quaternion)) if centers is None else centers[j]
            L = inst.torque_length(p)
            out.append(primitive_wrenches(np.array([c.point for c in mine]), -np.array([c.normal for c in mine]),
                                          inst.friction, np.asarray(center, float), n_edges=inst.friction_edges,
                                          torque_scale=L, forces_only=self.measure == "q1_forces"))
        return out

    def of_wrenches(self, wrenches: list[np.ndarray]) -> float:
        """Q of :meth:`wrenches` output: the smallest payload's Q1."""
        return float(min(q1_of_wrenches(W) for W in wrenches))

    def bound_of_wrenches(self, wrenches: list[np.ndarray]) -> float:
        """An upper bound on :meth:`of_wrenches` (:func:`~cxopt.quality.q1.q1_upper_bound`, ~10 µs
        instead of a convex hull); 0 means Q = 0."""
        if self._directions is None:
            self._directions = unit_directions(wrenches[0].shape[1])
        return float(min(q1_upper_bound(W, self._directions) for W in wrenches))

    def of_contacts(self, found: list[LinkDistance], centers: list[np.ndarray] | None = None) -> float:
        """Q of given contacts; ``centers``: per payload its centre of mass shape=(3,) [m] (nominal if None)."""
        return self.of_wrenches(self.wrenches(found, centers))

    def value(self, cfg) -> float:
        """Q at ``cfg``."""
        found = self.finder.contacts(cfg, self.tolerance)
        centers = [cfg.payload_center(j) for j in range(len(self.instance.payloads))]
        return self.of_contacts(found, centers)

    def contains(self, cfg) -> bool:
        q = self.value(cfg)
        return q > 0.0 and q >= self.q_min

    def rows(self, sym):
        """Q_min − σ_j per payload, σ_j the NLP surrogate's certified Q1 bound (needs ``sym.quality``,
        set by cxopt.nlp.build)."""
        if sym.quality is None:
            raise ValueError("the quality set's smooth form needs the NLP's surrogate (sym.quality)")
        return sym.quality.quality_rows(self.q_min)
