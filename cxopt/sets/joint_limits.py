"""Ψ_q,lim: configurations within the hand's joint limits (paper sec. III-2)."""

from __future__ import annotations

import numpy as np

from .base import CXSet


class JointLimits(CXSet):
    """Ψ_q,lim, a box in the C-space: lower_k - tol ≤ q_k ≤ upper_k + tol for every joint [rad]."""

    name = "q_lim"

    def __init__(self, instance, tol: float = 1e-9):
        self.instance = instance
        self.tol = float(tol)

    def depends_on(self, space) -> list[int]:
        return [k for k, c in enumerate(space.coordinates) if c.kind == "joint"]

    def violations(self, cfg) -> list[str]:
        """Names of the joints outside their limits."""
        hand = self.instance.hand
        q = np.asarray(cfg.q)
        bad = (q < hand.lower - self.tol) | (q > hand.upper + self.tol)
        return [hand.joint_names[i] for i in np.flatnonzero(bad)]

    def contains(self, cfg) -> bool:
        return not self.violations(cfg)

    def contains_batch(self, Q: np.ndarray) -> np.ndarray:
        """Membership of many configurations, Q shape=(B, nq) [rad] -> shape=(B,) bool."""
        hand = self.instance.hand
        Q = np.asarray(Q, dtype=float)
        return np.all((Q >= hand.lower - self.tol) & (Q <= hand.upper + self.tol), axis=1)

    def rows(self, sym):
        """[lower − θ; θ − upper] [rad] per free joint (the NLP uses variable bounds)."""
        from ..nlp.rows import joint_limit_rows
        return joint_limit_rows(sym)
