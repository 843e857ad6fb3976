"""Exact verification of one CX point against every set of its instance (paper eq. 2).

The checks (issue #4's verification, on exact geometry): joints within limits; no self-collision;
no obstacle or payload–payload collision; every penetration ≤ ``penetration_tolerance``; every
contact on a contact-capable link; no contacting
finger near a singularity; Q > 0 and Q ≥ Q_min. ``reasons`` says which failed and by how much.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..configuration import Configuration
from ..errors import InputError
from .collection import instance_sets
from .contacts import ContactFinder, LinkDistance
from .joint_limits import JointLimits
from .obstacles import ObstacleCollision, PayloadPayloadCollision
from .quality import QualityAtLeast
from .self_collision import FingerPairCollision, FingerSelfCollision
from .singularity import NearSingularity


@dataclass
class Verification:
    """Outcome of :func:`verify`: ``passed``, the largest penetration [m] (≥ 0), Q, the contacts
    (signed distance ≤ contact tolerance) and the reasons for failing; ``kinds`` names each
    reason's check (one of :data:`KINDS`), ``penetrating`` the links deeper than the
    penetration tolerance, ``touching`` the links that may not touch among the contacts."""

    passed: bool
    max_penetration: float
    quality: float
    contacts: list[LinkDistance]
    reasons: list[str] = field(default_factory=list)
    kinds: list[str] = field(default_factory=list)
    penetrating: list[LinkDistance] = field(default_factory=list)
    touching: list[LinkDistance] = field(default_factory=list)

    def to_dict(self) -> dict:
        """``passed``, ``max_penetration`` [m] and ``reasons`` (a grasp record's ``verification`` starts from them)."""
        return {"passed": self.passed, "max_penetration": self.max_penetration, "reasons": list(self.reasons)}


KINDS = ("joint_limits", "self_collision", "collision", "singularity", "penetration", "contact_link", "quality")


def _frame(instance) -> tuple:
    """What a Configuration's numbers refer to: the hand's joints and the payloads' names."""
    return instance.hand.name, tuple(instance.hand.joint_names), tuple(p.name for p in instance.payloads)


class Verifier:
    """Holds the instance's sets (built once) and checks CX points with :meth:`verify`."""

    def __init__(self, instance):
        self.instance = instance
        self.finder = ContactFinder(instance)
        self.sets = instance_sets(instance)
        self.quality = next(s for s in self.sets if isinstance(s, QualityAtLeast))
        self.quality.finder = self.finder

    def verify(self, cfg) -> Verification:
        """Every exact set test at ``cfg`` (a :class:`~cxopt.configuration.Configuration` of
        this verifier's instance, or of one with the same hand joints and payload names); anything
        else is an :class:`~cxopt.errors.InputError`."""
        inst = self.instance
        if not isinstance(cfg, Configuration):
            raise InputError(None, "cfg", f"must be a Configuration of instance {inst.name} "
                                          f"(Configuration(instance, q, poses) or Configuration.of_grasp), "
                                          f"got {type(cfg).__name__}")
        if cfg.instance is not inst and _frame(cfg.instance) != _frame(inst):
            raise InputError(None, "cfg", f"is a Configuration of instance {cfg.instance.name} (hand "
                                          f"{cfg.instance.hand.name}), not of this verifier's {inst.name} "
                                          f"(hand {inst.hand.name}): its joints and poses mean nothing here")
        th = inst.thresholds
        reasons: list[str] = []
        kinds: list[str] = []

        def fail(kind: str, reason: str) -> None:
            kinds.append(kind)
            reasons.append(reason)

        dists = self.finder.distances(cfg)
        found = [d for d in dists if d.distance <= th.contact_tolerance]
        pen = max([0.0] + [-d.distance for d in dists])
        for s in self.sets:
            if isinstance(s, JointLimits) and not s.contains(cfg):
                fail("joint_limits", f"joints outside limits: {', '.join(s.violations(cfg))}")
            elif isinstance(s, (FingerSelfCollision, FingerPairCollision)) and s.contains(cfg):
                pairs = ", ".join(f"{a}/{b}" for a, b in s.colliding_links(cfg))
                fail("self_collision", f"self-collision {s.name}: {pairs}")
            elif isinstance(s, (ObstacleCollision, PayloadPayloadCollision)) and s.contains(cfg):
                fail("collision", f"collision {s.name}")
            elif isinstance(s, NearSingularity):
                mine = [d for d in found if d.link in s.finger.links]
                if mine:
                    best = min(mine, key=lambda d: d.distance)
                    d_s = s.measure(cfg, best.link, best.hand_point)
                    if d_s <= s.d_min:
                        fail("singularity", f"{s.name}: d_s = {d_s:.3g} <= {s.d_min:g}")
        if pen > th.penetration_tolerance:
            worst = min(dists, key=lambda d: d.distance)
            fail("penetration", f"penetration {pen * 1e3:.2f} mm > {th.penetration_tolerance * 1e3:g} mm "
                                f"({worst.link} in {inst.payloads[worst.payload].name})")
        allowed = set(inst.hand.contact_links)
        touching = [d for d in found if d.link not in allowed]
        if touching:
            bad = sorted({d.link for d in touching})
            fail("contact_link", f"contact on links not allowed to touch: {', '.join(bad)}")
        centers = [cfg.payload_center(j) for j in range(len(inst.payloads))]
        q = self.quality.of_contacts(found, centers)
        if not q > 0.0:
            fail("quality", f"no force closure ({inst.quality_measure} = 0)")
        elif q < self.quality.q_min:
            fail("quality", f"{inst.quality_measure} = {q:.4g} < Q_min {self.quality.q_min:g}")
        deep = [d for d in dists if -d.distance > th.penetration_tolerance]
        return Verification(not reasons, float(pen), float(q), found, reasons, kinds, deep, touching)


def verify(instance, cfg) -> Verification:
    """One-off :meth:`Verifier.verify` (build a :class:`Verifier` to check many points)."""
    return Verifier(instance).verify(cfg)
