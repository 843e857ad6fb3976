"""Ψ_{d_s ≤ d_s,min}: configurations too close to a singularity (paper sec. III-3).

d_s = ∏ σ_i(J) over the r largest singular values of J, shape=(3, k): the translational
Jacobian of the finger's contact point with respect to the k free joints that move the contact
link (Pinocchio frame Jacobian, LOCAL_WORLD_ALIGNED, shifted to the point), r = the generic
rank of J (its rank at a random configuration, :func:`generic_rank`): min(3, k) for a spatial
finger, 2 for a planar finger with three parallel free joints (Utah-MIT with the roll frozen),
whose J never has rank 3 — a singularity is where J loses rank *it generically has*, as when a
planar finger stretches. Units: m^r. For r = min(3, k) this is sqrt(det(J Jᵀ)) (k ≥ 3) or
sqrt(det(Jᵀ J)) (k < 3). The NLP's smooth form (``contact_jacobian_measure`` in
:mod:`cxopt.nlp.rows`) is d_s² = e_r(G), the r-th elementary symmetric function of the
eigenvalues of the Gram matrix G (its determinant when r is its size): equal to ∏ σ_i² wherever
rank(J) ≤ r, which holds everywhere by the choice of r. The contact point is the finger's
deepest payload contact (signed distance ≤ the contact tolerance); without one, the fingertip
link's origin.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pinocchio as pin

from .base import CXSet
from .contacts import ContactFinder
from .parts import joint_coords, part_joints


RANK_TOLERANCE = 1e-8  # singular values below this fraction of the largest count as zero


def generic_rank(instance, link: str) -> int:
    """Rank of the contact-point Jacobian of ``link`` w.r.t. the instance's free joints moving
    it, at a seeded random configuration and point (0 when no free joint moves the link)."""
    return _generic_rank(instance.hand, link, tuple(sorted(instance.free_joints)),
                         tuple(np.round(instance.q_nominal, 12)))


@lru_cache(maxsize=4096)
def _generic_rank(hand, link: str, free: tuple, q_nominal: tuple) -> int:
    cols = [hand.joint_index(j) for j in hand.movable_joints_to(link) if j in set(free)]
    if not cols:
        return 0
    rng = np.random.default_rng(0)
    q = np.array(q_nominal)
    q[cols] = rng.uniform(hand.lower[cols], hand.upper[cols])
    fid = hand.model.getFrameId(link, pin.BODY)
    data = hand.model.createData()
    J = pin.computeFrameJacobian(hand.model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
    r = rng.uniform(-0.01, 0.01, 3)
    sv = np.linalg.svd((J[:3] - pin.skew(r) @ J[3:])[:, cols], compute_uv=False)
    return int(np.sum(sv > RANK_TOLERANCE * max(sv.max(), 1e-300)))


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
        return hand.point_jacobian(cfg.q, link, point)[:, cols]

    def measure(self, cfg, link: str | None = None, point: np.ndarray | None = None) -> float:
        """d_s at ``cfg`` [m^r] of ``point`` on ``link`` (default: :meth:`contact_point`);
        +inf when no free joint moves the link."""
        if link is None or point is None:
            link, point = self.contact_point(cfg)
        J = self.jacobian(cfg, link, point)
        if J.shape[1] == 0:
            return float("inf")
        sv = np.linalg.svd(J, compute_uv=False)
        return float(np.prod(sv[:generic_rank(self.instance, link)]))

    def contains(self, cfg) -> bool:
        return self.measure(cfg) <= self.d_min

    def rows(self, sym):
        """d_s² − d_min² per (contact link of the finger, payload) at its smooth contact point."""
        from ..nlp.rows import singularity_rows
        contacts = [(lk, j) for j in range(len(self.instance.payloads)) for lk in self.finger.links
                    if lk in self.instance.hand.contact_links and lk in sym.spheres]
        return singularity_rows(sym, contacts, self.d_min)
