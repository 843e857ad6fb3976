"""Smooth forms of the CX-space sets (what ``CXSet.rows`` returns), one function per set kind.

Every function returns :class:`Rows`: a column g with the sets' sign convention (g ≤ 0 in every row
inside an intersection set, in some row inside a union set: :mod:`cxopt.sets.base`) and one label per row. Distances are soft minima over
sphere pairs (:func:`cxopt.nlp.smoothmath.softmin`), never above the true sphere-set distance,
so ``g ≥ margin`` is conservative.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from . import sphere_box, twists
from .smoothmath import safe_norm, softmin


@dataclass
class Rows:
    """A column ``expr`` (SX, shape=(m, 1)) with one label per row."""

    expr: ca.SX
    labels: list[str] = field(default_factory=list)
    extra: list[float] = field(default_factory=list)   # per-row error bound [m] to add to a margin
    jacobian: ca.SX | None = None   # ∂expr/∂sym.x, shape=(m, n), where the set writes it out (else AD)

    @classmethod
    def of(cls, exprs: list, labels: list[str], extra: list[float] | None = None,
           jacobian: ca.SX | None = None) -> "Rows":
        return cls(ca.vertcat(*exprs) if exprs else ca.SX(0, 1), list(labels),
                   list(extra) if extra is not None else [0.0] * len(labels), jacobian)

    def __len__(self) -> int:
        return len(self.labels)


def joint_limit_rows(sym) -> Rows:
    """Ψ_q,lim: [lower − θ; θ − upper] [rad] per free joint (the NLP uses variable bounds)."""
    exprs, labels = [], []
    for k, v in enumerate(sym.variables):
        if v.kind == "joint":
            exprs += [v.lower - sym.x[k], sym.x[k] - v.upper]
            labels += [f"{v.name}.lower", f"{v.name}.upper"]
    return Rows.of(exprs, labels)


def payload_rows(sym, links: list[str], j: int) -> Rows:
    """Ψ_pyld: soft-min signed distance [m] of each link's spheres to payload ``j``."""
    links = [lk for lk in links if lk in sym.spheres]
    return Rows.of([sym.payload_distance(lk, j) for lk in links], links)


def self_rows(sym, link_pairs: list[tuple[str, str]]) -> Rows:
    """Ψ_self: per link pair, a soft-min gap [m]. If one link (b) has a C^∞ exact shape: over
    the other's (a's) spheres, sd_b(centre) − radius; otherwise over sphere pairs,
    |c_i − c_k| − r_i − r_k. Only spheres (pairs) that come near in sampled configurations
    enter (:mod:`cxopt.nlp.pruning`); link pairs that never come near are left out. ``extra``:
    the sphere sets' error bound per row, added to the margin by the builder. ``jacobian``: the
    rows' gradients by the joints' twists (:mod:`cxopt.nlp.twists`), when no continuous joint
    moves the links."""
    exprs, labels, extra, grads = [], [], [], []
    for a, b in link_pairs:
        if a not in sym.spheres or b not in sym.spheres:
            continue
        if sym.has_shape(a) and (not sym.has_shape(b) or len(sym.radii(a)) > len(sym.radii(b))):
            a, b = b, a
        if sym.has_shape(b):
            keep = sym.close_spheres(a, b)
            if not len(keep):
                continue
            if sphere_box.is_box(sym, b):                 # one call of a shared function
                value, N, M_a = sphere_box.sphere_box_row(sym, a, b, keep)
            else:
                C = sym.centres(a)
                fd = sym.link_sd_in_frame(b, ca.horzcat(*[C[:, int(i)] for i in keep]), cheap=True)
                value, w = softmin((fd.sd - ca.DM(sym.radii(a)[keep]).T).T, sym.tau)
                N, M = twists.wrench(fd.points, fd.gradient, w)       # in b's primitive's frame
                N = ca.mtimes(fd.R, N)
                M_a = ca.mtimes(fd.R, M) + ca.cross(fd.t, N)
            M_b = M_a                                     # the same points on both links
            err = sym.sphere_errors[a]
        else:
            pairs = sym.close_sphere_pairs(a, b)
            if not pairs:
                continue
            Ca, Cb = sym.centres(a), sym.centres(b)
            ra, rb = sym.radii(a), sym.radii(b)
            Pa, Pb = ca.horzcat(*[Ca[:, i] for i, _ in pairs]), ca.horzcat(*[Cb[:, k] for _, k in pairs])
            norms = ca.horzcat(*[safe_norm(Pa[:, c] - Pb[:, c]) for c in range(len(pairs))])
            value, w = softmin((norms - ca.DM([ra[i] + rb[k] for i, k in pairs]).T).T, sym.tau)
            n = (Pa - Pb) / ca.repmat(norms, 3, 1)
            N, M_a = twists.wrench(Pa, n, w)
            M_b = twists.wrench(Pb, n, w)[1]
            err = sym.sphere_errors[a] + sym.sphere_errors[b]
        exprs.append(value)
        labels.append(f"{a}|{b}")
        extra.append(err)
        grads.append(twists.pair_gradient(sym, a, b, N, M_a, M_b))
    jacobian = ca.vertcat(*grads) if grads and all(g is not None for g in grads) else None
    return Rows.of(exprs, labels, extra, jacobian)


def obstacle_rows(sym, links: list[str], k: int) -> Rows:
    """Ψ_obst: soft-min signed distance [m] of each link's spheres to obstacle ``k``; ``extra``:
    the link's sphere-set error bound, added to the bound by the builder."""
    exprs, labels, extra = [], [], []
    for lk in links:
        if lk not in sym.spheres:
            continue
        sd, _ = sym.obstacle_sd(k, sym.centres(lk), gradient=False)
        r = ca.DM(sym.radii(lk)).T
        exprs.append(softmin((sd - r).T, sym.tau)[0])
        labels.append(lk)
        extra.append(sym.sphere_errors[lk])
    return Rows.of(exprs, labels, extra)


def payload_pair_rows(sym, a: int, b: int) -> Rows:
    """Two payloads overlapping: signed distance [m] of one to the other.

    A sphere against anything is exact: sd_other(centre) − radius. Otherwise both ways, the
    soft minimum of one shape's sd at surface samples of the other (see
    :func:`surface_samples`), which may miss a penetration between samples.
    """
    ps = sym.instance.payloads
    exprs, labels = [], []
    for one, other in ((a, b), (b, a)):
        shape = ps[other].shape
        R, t = sym.poses[other]
        if shape.kind == "sphere":
            sd, _ = sym.payload_sd(one, t, gradient=False)
            exprs.append(sd[0] - float(shape.radius))
            labels.append(f"{ps[other].name}->{ps[one].name}")
            break
        pts = ca.DM(surface_samples(shape).T)
        world = ca.mtimes(R, pts) + ca.repmat(t, 1, pts.shape[1])
        sd, _ = sym.payload_sd(one, world, gradient=False)
        exprs.append(softmin(sd.T, sym.tau)[0])
        labels.append(f"{ps[other].name}->{ps[one].name}")
    return Rows.of(exprs, labels)


def surface_samples(shape, n: int = 200) -> np.ndarray:
    """~n points on a shape's surface (local frame), shape=(n, 3) [m]: a Fibonacci sphere of
    radius ``bounding_radius`` projected onto the surface along the exact nearest normals."""
    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    phi = i * np.pi * (3 - np.sqrt(5))
    r = np.sqrt(1 - z * z)
    P = np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1) * shape.bounding_radius
    for _ in range(3):
        sd, nrm = shape.sd_normal(P)
        P = P - sd[:, None] * nrm
    return P


def singularity_rows(sym, contacts: list[tuple[str, int]], d_min: float) -> Rows:
    """Ψ_ds≤ds,min: d_s² − d_min² per (link, payload) contact [m^(2r)], d_s = ∏ of the r
    generic singular values of the translational Jacobian J shape=(3, k) of the link's contact
    point w.r.t. the k free joints moving the link (:mod:`cxopt.sets.singularity`; contacts
    whose link no free joint moves are left out)."""
    exprs, labels = [], []
    for link, j in contacts:
        d2 = contact_jacobian_measure(sym, link, j)
        if d2 is None:
            continue
        exprs.append(d2 - d_min * d_min)
        labels.append(f"{link}|{sym.instance.payloads[j].name}")
    return Rows.of(exprs, labels)


def contact_jacobian_gram(sym, link: str, j: int):
    """J Jᵀ (k ≥ 3) or Jᵀ J (k < 3) of the contact point's Jacobian, or None if k = 0."""
    inst = sym.instance
    hand = inst.hand
    free = set(inst.free_joints)
    cols = [hand.joint_index(jn) for jn in hand.movable_joints_to(link) if jn in free]
    if not cols:
        return None
    R, p = sym.link_placement(link)
    local = ca.mtimes(R.T, sym.link_contact(link, j).point - p)
    J = sym.kin.point_jacobian(sym.q, link, local)[:, cols]
    return ca.mtimes(J, J.T) if len(cols) >= 3 else ca.mtimes(J.T, J)


def contact_jacobian_measure(sym, link: str, j: int):
    """d_s² [m^(2r)] of ``link``'s contact point: e_r of the Gram matrix G of
    :func:`contact_jacobian_gram` (the sum of its r×r principal minors; det G when r is its
    size), r the Jacobian's generic rank; None if no free joint moves the link."""
    from itertools import combinations

    from ..sets.singularity import generic_rank

    G = contact_jacobian_gram(sym, link, j)
    if G is None:
        return None
    r, n = generic_rank(sym.instance, link), G.shape[0]
    if r >= n:
        return ca.det(G)
    return sum((ca.det(G[list(c), list(c)]) for c in combinations(range(n), r)), ca.SX(0))
