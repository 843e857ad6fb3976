"""The force-closure surrogate: a certified lower bound on Q1 (maths: ``formulations/optimal.md``).

For each payload j and each of its 2d test wrenches u_k (±unit vectors of the d = 6 scaled
wrench axes [f; τ/L], or d = 3 force axes for ``q1_forces``), contact forces f_l^k ∈ R³ (world
frame, applied by link l on the payload at its smooth contact point p_l) must satisfy

    Σ_l G_l f_l^k = w_j + s_j u_k             wrench[<payload>]        (d rows per k)
    Σ_l φ_l^k = 1,  φ_l^k = −n_l·f_l^k        force_sum[<payload>]     (1 row per k)
    √(|f_l^k|² + ε²) ≤ √(1 + μ̃²) φ_l^k        cone                     (1 row per l, k)

with G_l f = [f; (p_l − c_j) × f / L], n_l the payload's outward normal at p_l and
μ̃ = μ cos(π/m) (the largest circular cone inside the m-edge cone of exact Q1). Then every
force lies in Q1's linearised cone and carries total normal force 1, so each w_j + s_j u_k is
in the primitive wrench hull W; their convex hull, a cross-polytope centred at w_j, holds the
ball of radius s_j/√d about w_j, hence the ball of radius s_j/√d − |w_j| about the origin:

    Q1 ≥ σ_j = s_j/√d − |w_j|        (for these contact points and normals)

The centre w_j keeps the rows feasible for any grasp with a contact (σ_j < 0 then measures how
far from force closure it is), so the solver gets a gradient towards closure. Conversely
(w, s) = (0, Q1) is feasible for the μ̃-cone grasp, so max σ_j ≥ Q1(μ̃)/√d.

The relaxed cone used when the solver chooses contacts, √(|f_t|² + ε²) − ε ≤ μ̃ φ with
f_t = f + φ n, admits f = 0 (an unused candidate) and is exact for |f_t| ≫ ε.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .rows import Rows


def test_wrenches(d: int) -> np.ndarray:
    """The 2d unit test wrenches ±e_i, shape=(2d, d): +e_0, −e_0, +e_1, ..."""
    out = np.zeros((2 * d, d))
    for i in range(d):
        out[2 * i, i], out[2 * i + 1, i] = 1.0, -1.0
    return out


def certified_q1(s: float, w: np.ndarray, d: int) -> float:
    """The lower bound on Q1 certified by scale ``s`` and centre ``w``: max(s/√d − |w|, 0)."""
    return max(float(s) / math.sqrt(d) - float(np.linalg.norm(w)), 0.0)


def sigma_value(s: float, w: np.ndarray, d: int) -> float:
    """σ = s/√d − sqrt(|w|² + δ²), the smooth bound the NLP maximises (may be negative)."""
    return float(s) / math.sqrt(d) - math.sqrt(float(np.dot(w, w)) + CENTRE_SMOOTHING ** 2)


CENTRE_SMOOTHING = 2e-3  # δ of |w| ≈ sqrt(|w|² + δ²) (an over-estimate: the bound stays certified)


@dataclass
class Slot:
    """The forces of one contact: ``forces`` SX (3, 2d), one column per test wrench, applied at
    ``point`` with payload normal ``normal`` (outward) and distance ``distance`` (SX).

    A *bound* slot takes its geometry from the candidate selected by the one-hot parameter
    ``selection`` (SX (n_j, 1) over payload ``payload``'s candidates): one compiled programme
    serves every contact set of up to K contacts. A *candidate* slot is one candidate itself
    (``candidate`` its index), used when the solver chooses the contacts.
    """

    name: str
    payload: int
    forces: ca.SX
    point: ca.SX
    normal: ca.SX
    distance: ca.SX
    gram_det: ca.SX
    selection: ca.SX | None = None
    candidate: int | None = None

    @property
    def normal_forces(self):
        """φ^k = −n·f^k, shape=(1, 2d)."""
        return -ca.mtimes(self.normal.T, self.forces)


@dataclass
class WrenchSurrogate:
    """Variables and rows of the surrogate for one instance (see the module docstring).

    Attributes:
        d: wrench dimension (6, or 3 for forces only); ``u`` the test wrenches (2d, d).
        s: SX (J, 1), one wrench scale per payload; w: SX (d, J), the cross-polytopes' centres.
        candidates: every (contact link, payload index) that may carry a contact.
        slots: the force carriers (bound slots, or one per candidate).
        mu_cone: μ̃ = μ cos(π/m); torque_scales: L_j [m] per payload.
    """

    d: int
    u: np.ndarray
    s: ca.SX
    w: ca.SX
    candidates: list[tuple[str, int]]
    slots: list[Slot]
    mu_cone: float
    torque_scales: list[float]
    cone_epsilon: float
    centres: list = field(default_factory=list)
    dets: list = field(default_factory=list)     # each candidate's Gram determinant (SX)
    x: ca.SX | None = None                       # the configuration variables they depend on

    @classmethod
    def build(cls, sym, candidates: list[tuple[str, int]], slots_per_payload: int | None,
              cone_epsilon: float, gram_det) -> "WrenchSurrogate":
        """``slots_per_payload``: K bound slots per payload, or None for one slot per candidate.
        ``gram_det(link, j)``: SX det of the contact Jacobian's Gram matrix (1 where no free
        joint moves the link)."""
        inst = sym.instance
        d = 3 if inst.quality_measure == "q1_forces" else 6
        u = test_wrenches(d)
        s = ca.SX.sym("s", len(inst.payloads), 1)
        w = ca.SX.sym("w", d, len(inst.payloads))
        geo = [(sym.link_contact(lk, j), gram_det(lk, j)) for lk, j in candidates]
        slots = []
        names = [p.name for p in inst.payloads]
        if slots_per_payload is None:
            for i, ((lk, j), (c, det)) in enumerate(zip(candidates, geo)):
                F = ca.SX.sym(f"f_{i}", 3, 2 * d)
                slots.append(Slot(f"{lk}|{names[j]}", j, F, c.point, c.normal, c.distance, det, None, i))
        else:
            for j in range(len(inst.payloads)):
                mine = [i for i, c in enumerate(candidates) if c[1] == j]
                P = ca.horzcat(*[geo[i][0].point for i in mine])
                N = ca.horzcat(*[geo[i][0].normal for i in mine])
                D = ca.horzcat(*[geo[i][0].distance for i in mine])
                G = ca.horzcat(*[geo[i][1] for i in mine])
                for k in range(slots_per_payload):
                    a = ca.SX.sym(f"a_{j}_{k}", len(mine), 1)
                    F = ca.SX.sym(f"f_{j}_{k}", 3, 2 * d)
                    slots.append(Slot(f"{names[j]}#{k}", j, F, ca.mtimes(P, a), ca.mtimes(N, a),
                                      ca.mtimes(D, a), ca.mtimes(G, a), a, None))
        L = [inst.torque_length(p) for p in inst.payloads]
        mu = inst.friction * math.cos(math.pi / inst.friction_edges)
        return cls(d, u, s, w, list(candidates), slots, mu, L, float(cone_epsilon), _centres(inst, sym.poses),
                   [det for _, det in geo], sym.x)

    @property
    def bound(self) -> bool:
        """Slots are bound to candidates by parameters (fixed-contact programmes)."""
        return bool(self.slots) and self.slots[0].selection is not None

    # ------------------------------------------------------------------ variables
    @property
    def force_variables(self) -> ca.SX:
        """All forces, column: slot by slot, test wrench by test wrench, xyz."""
        return ca.vertcat(*[ca.vec(c.forces) for c in self.slots]) if self.slots else ca.SX(0, 1)

    @property
    def selection_parameters(self) -> ca.SX:
        sel = [c.selection for c in self.slots if c.selection is not None]
        return ca.vertcat(*sel) if sel else ca.SX(0, 1)

    def force_labels(self) -> list[str]:
        out = []
        for c in self.slots:
            for k in range(2 * self.d):
                out += [f"{c.name}|{k}|{a}" for a in "xyz"]
        return out

    def forces_of(self, slot: int) -> slice:
        """Slice of slot ``slot``'s forces in :attr:`force_variables`."""
        n = 3 * 2 * self.d
        return slice(slot * n, (slot + 1) * n)

    # ------------------------------------------------------------------ rows
    def wrench_rows(self, j: int) -> Rows:
        """Σ_l G_l f_l^k − w_j − s_j u_k = 0, d rows per test wrench k."""
        mine = [c for c in self.slots if c.payload == j]
        exprs, labels = [], []
        axes = ["fx", "fy", "fz", "tx", "ty", "tz"][: self.d]
        for k in range(2 * self.d):
            total = ca.SX.zeros(self.d, 1)
            for c in mine:
                f = c.forces[:, k]
                w = f if self.d == 3 else ca.vertcat(f, ca.cross(c.point - self.centres[j], f) / self.torque_scales[j])
                total = total + w
            exprs.append(total - self.w[:, j] - self.s[j] * ca.DM(self.u[k]))
            labels += [f"{k}.{a}" for a in axes]
        return Rows.of(exprs, labels)

    def force_sum_rows(self, j: int) -> Rows:
        """Σ_l φ_l^k − 1 = 0 per test wrench k (total normal force 1: Q1's L1 normalisation)."""
        mine = [c for c in self.slots if c.payload == j]
        exprs = []
        for k in range(2 * self.d):
            exprs.append(sum((c.normal_forces[k] for c in mine), ca.SX(0)) - 1.0)
        return Rows.of(exprs, [str(k) for k in range(2 * self.d)])

    def cone_rows(self, relaxed: bool = False) -> Rows:
        """Friction cone per slot and test wrench (≤ 0 inside): strict or relaxed form."""
        eps, mu = self.cone_epsilon, self.mu_cone
        exprs, labels = [], []
        for c in self.slots:
            phi = c.normal_forces
            for k in range(2 * self.d):
                f = c.forces[:, k]
                if relaxed:
                    ft = f + phi[k] * c.normal
                    exprs.append(ca.sqrt(ca.sumsqr(ft) + eps * eps) - eps - mu * phi[k])
                else:
                    exprs.append(ca.sqrt(ca.sumsqr(f) + eps * eps) - math.sqrt(1 + mu * mu) * phi[k])
                labels.append(f"{c.name}|{k}")
        return Rows.of(exprs, labels)

    def complementarity_rows(self) -> Rows:
        """d_l · φ̄_l per slot (≤ ε), φ̄_l the mean normal force over the test wrenches."""
        exprs = [c.distance * ca.sum2(c.normal_forces) / (2 * self.d) for c in self.slots]
        return Rows.of(exprs, [c.name for c in self.slots])

    def singularity_rows(self, d_min: float) -> Rows:
        """Ψ_ds≤ds,min per slot: d_s² − d_min² (≥ 0 outside the set), d_s² the Gram determinant;
        the Jacobian from one reverse sweep per candidate's determinant (a bound slot's row is
        its selection's combination of them; AD of the rows together takes ~3× the instructions)."""
        grads = [ca.jacobian(det, self.x) for det in self.dets]
        jac = []
        for c in self.slots:
            if c.selection is None:
                jac.append(grads[c.candidate])
            else:
                mine = [i for i, cand in enumerate(self.candidates) if cand[1] == c.payload]
                jac.append(ca.mtimes(c.selection.T, ca.vertcat(*[grads[i] for i in mine])))
        return Rows.of([c.gram_det - d_min * d_min for c in self.slots], [c.name for c in self.slots], None,
                       ca.vertcat(*jac) if jac else None)

    def force_norm2(self):
        """Σ |f|² over every candidate and test wrench."""
        v = self.force_variables
        return ca.sumsqr(v) if v.numel() else ca.SX(0)

    def value(self, j: int):
        """σ_j = s_j/√d − sqrt(|w_j|² + δ²): the smooth certified lower bound on Q1 of payload j."""
        return self.s[j] / math.sqrt(self.d) - ca.sqrt(ca.sumsqr(self.w[:, j]) + CENTRE_SMOOTHING ** 2)

    def quality_rows(self, q_min: float) -> Rows:
        """Ψ_Q≥Qmin in the sets' sign convention: Q_min − σ_j ≤ 0 inside, per payload."""
        n = self.s.numel()
        return Rows.of([q_min - self.value(j) for j in range(n)], [str(j) for j in range(n)])


def _centres(instance, poses) -> list:
    """Each payload's centre of mass in the root frame (SX (3, 1)), the torque reference: its
    position t, plus R·c when its shape's centre of mass c is off its origin (a mesh)."""
    out = []
    for p, (R, t) in zip(instance.payloads, poses):
        c = np.asarray(p.shape.center_of_mass, dtype=float)
        out.append(t + ca.mtimes(R, ca.DM(c)) if c.any() else t)
    return out
