"""Ψ_{d_s ≤ d_s,min}: configurations too close to a singularity (paper sec. III-3).

d_s = ∏ σ_i(J) over the min(3, k) singular values of J, shape=(3, k): the translational
Jacobian of the finger's contact point with respect to the k free joints that move the contact
link (Pinocchio frame Jacobian, LOCAL_WORLD_ALIGNED, shifted to the point). For k ≥ 3 this is
sqrt(det(J Jᵀ)); for k < 3 it is sqrt(det(Jᵀ J)) (a contact on the proximal link of a 2-joint
finger is moved by one joint only, and is singular only if that joint cannot move it).
Units: m^min(3,k). The NLP's smooth form is the same quantity (``contact_jacobian_gram`` in
:mod:`cxopt.nlp.rows`, d_s² = det of that Gram matrix). A planar finger with two free parallel
joints is therefore regular except when stretched; one with three or more parallel free joints
(Utah-MIT with the roll frozen and proximal, medial, distal free) has rank(J) = 2 < 3 = k
everywhere, so d_s = 0 and every configuration of it is in this set. The contact point is the finger's deepest payload contact (signed distance
≤ the contact tolerance); without one, the fingertip link's origin.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .base import CXSet
from .contacts import ContactFinder
from .parts import joint_coords, part_joints


class NearSingularity(CXSet):
    """Ψ_{d_s ≤ d_s,min} of one finger; invariant in the X-space except through the contact point."""

    def __init__(self, instance, finger: str, d_min: float | None = None,
                 finder: ContactFinder | None = None):
        self.instance = instance
        self.finger = next(f for f in instance.hand.fingers if f.name == finger)
        self.name = f"singular[{finger}]"
        th = instance.thresholds
        self.d_min = th.singularity_min if d_min is None else float(d_min)
        self.tolerance = th.contact_tolerance
        self.finder = finder or ContactFinder(instance, list(self.finger.links))
        self.free = set(instance.free_joints)

    def depends_on(self, space) -> list[int]:
        joints = part_joints(self.instance.hand, self.finger.name)
        return sorted(set(joint_coords(space, joints)) | {k for p in self.instance.payloads
                                                          for k in space.indices(payload=p.name)})

    def contact_point(self, cfg) -> tuple[str, np.ndarray]:
        """(link, point [m] shape=(3,)) used for the Jacobian."""
        found = self.finder.contacts(cfg, self.tolerance, links=list(self.finger.links))
        if found:
            best = min(found, key=lambda d: d.distance)
            return best.link, best.hand_point
        tip = self.finger.tip
        return tip, np.array(cfg.data.oMf[self.instance.hand.model.getFrameId(tip, pin.BODY)].translation)

    def jacobian(self, cfg, link: str, point: np.ndarray) -> np.ndarray:
        """Translational Jacobian of ``point`` on ``link`` w.r.t. the free joints moving it, (3, k)."""
        hand = self.instance.hand
        cols = [hand.joint_index(j) for j in hand.movable_joints_to(link) if j in self.free]
        if not cols:
            return np.zeros((3, 0))
        fid = hand.model.getFrameId(link, pin.BODY)
        data = hand.model.createData()
        J = pin.computeFrameJacobian(hand.model, data, np.asarray(cfg.q), fid, pin.LOCAL_WORLD_ALIGNED)
        o = data.oMf[fid].translation
        r = np.asarray(point) - o
        Jp = J[:3] - pin.skew(r) @ J[3:]
        return Jp[:, cols]

    def measure(self, cfg, link: str | None = None, point: np.ndarray | None = None) -> float:
        """d_s at ``cfg`` [m^min(3,k)] of ``point`` on ``link`` (default: :meth:`contact_point`);
        +inf when no free joint moves the link."""
        if link is None or point is None:
            link, point = self.contact_point(cfg)
        J = self.jacobian(cfg, link, point)
        if J.shape[1] == 0:
            return float("inf")
        return float(np.prod(np.linalg.svd(J, compute_uv=False)))

    def contains(self, cfg) -> bool:
        return self.measure(cfg) <= self.d_min

    def smooth(self, sym):
        """d_s² − d_min² per (contact link of the finger, payload) at its smooth contact point."""
        from ..nlp.rows import singularity_rows
        contacts = [(lk, j) for j in range(len(self.instance.payloads)) for lk in self.finger.links
                    if lk in self.instance.hand.contact_links and lk in sym.spheres]
        return singularity_rows(sym, contacts, self.d_min).expr
