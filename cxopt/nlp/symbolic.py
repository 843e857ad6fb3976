"""A symbolic CX point: the NLP's configuration variables and the geometry built on them.

Variables ``x`` (SX column), in order: the instance's free joints θ [rad]; then per payload its
free position components [m] and, when its rotation is free, a quaternion [w, x, y, z] (unit
norm is a constraint row of the NLP, ``quaternion[<payload>]``). Frozen joints and frozen pose
components enter as constants, so every expression depends only on what is free.

This is the ``sym`` that :meth:`cxopt.sets.base.CXSet.rows` receives. All geometry is in the
hand root frame, lengths in metres.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import casadi as ca
import numpy as np

from ..hand.kinematics import CasadiKinematics
from ..hand.spheres import SphereSet
from . import pruning
from .linkshapes import link_primitives
from .spheres import link_errors, nlp_sphere_sets
from ..geometry.pose import quat_to_matrix, quat_to_matrix_ca
from .smoothmath import box_distance_gradient, safe_norm, softmin
from .taps import N_DATA, Taps


@dataclass(frozen=True)
class CXVariable:
    """One NLP configuration variable: ``name`` (joint name, ``ball.x``, ``box.qw``), ``kind``
    ("joint" | "position" | "quaternion"), its owner (payload name, or None for joints),
    ``index`` (q index for joints, component 0..3 otherwise) and bounds."""

    name: str
    kind: str
    owner: str | None
    index: int
    lower: float
    upper: float


@dataclass(frozen=True)
class LinkContact:
    """Smooth contact geometry of one link against one payload (all SX).

    distance: soft minimum over the link's spheres of sd_payload(centre) − radius [m];
    normal: the payload's outward unit normal at the soft-min-weighted centre c̄ = Σ w_k c_k
    (normalised sd gradient there), shape=(3, 1);
    point: c̄ − r̄·n with r̄ = Σ w_k r_k, the spheres' weighted nearest point, shape=(3, 1) [m].
    (A ball against a link's exact shape: see :meth:`SymbolicPoint.link_contact`.)
    """

    link: str
    payload: int
    distance: ca.SX
    point: ca.SX
    normal: ca.SX


class FrameDistance(NamedTuple):
    """A link's smooth signed distance at k points, in one frame (R, t) placed in the root frame:
    sd shape=(1, k) [m], gradient and points shape=(3, k) in that frame (world = R·local + t)."""

    sd: ca.SX
    gradient: ca.SX
    points: ca.SX
    R: object
    t: object


class SymbolicPoint:
    """Symbolic CX point of an instance; see the module docstring.

    Attributes:
        instance: the instance.
        x: SX column of the configuration variables, shape=(n, 1); ``variables`` describes them.
        q: joint vector expression, shape=(nq, 1) [rad] (frozen joints are constants).
        spheres: link -> :class:`~cxopt.hand.spheres.SphereSet` (the smooth hand geometry).
        primitives: link -> exact shapes (:mod:`cxopt.nlp.linkshapes`).
        tau: soft-min temperature [m].
        quality: set by the NLP builder to its surrogate (read by ``QualityAtLeast.rows``).
        taps: :class:`~cxopt.nlp.taps.Taps`, the mesh spline reads: expressions that read a mesh
            hold their data symbols, so functions of them are made by ``taps.close``.
    """

    def __init__(self, instance, tau: float = 2e-4, sphere_error: float = 0.002, sphere_fine: float = 0.0005,
                 spheres: dict[str, SphereSet] | None = None, kinematics: CasadiKinematics | None = None,
                 prune_distance: float = 0.01, prune_samples: int = 3000, tau_point: float = 0.0):
        self.instance = instance
        self.tau = float(tau)
        self.tau_point = float(tau_point)   # of a sphere-set contact's point on a non-sphere payload (0: tau)
        self.prune_threshold = instance.thresholds.self_margin + float(prune_distance)
        self.prune_samples = int(prune_samples)
        self._pairs: pruning.PairCache | None = None
        hand = instance.hand
        self.kin = kinematics or CasadiKinematics(hand.model)
        self.spheres = spheres if spheres is not None else nlp_sphere_sets(hand, sphere_error, sphere_fine)
        self.sphere_errors = link_errors(hand, sphere_error, sphere_fine)
        self.primitives = link_primitives(hand)
        self.variables: list[CXVariable] = _variables(instance)
        self.x = ca.SX.sym("x", len(self.variables), 1)
        index = {v.name: k for k, v in enumerate(self.variables)}
        q = [ca.SX(float(v)) for v in instance.q_nominal]
        for j in instance.free_joints:
            q[hand.joint_index(j)] = self.x[index[j]]
        self.q = ca.vertcat(*q)
        self.poses: list[tuple[ca.SX, ca.SX]] = []
        for p in instance.payloads:
            t = [ca.SX(float(v)) for v in p.position]
            for k, c in enumerate("xyz"):
                if p.free_position[k]:
                    t[k] = self.x[index[f"{p.name}.{c}"]]
            if p.free_rotation:
                quat = ca.vertcat(*[self.x[index[f"{p.name}.q{c}"]] for c in "wxyz"])
                R = quat_to_matrix_ca(quat)
            else:
                R = ca.SX(quat_to_matrix(p.quaternion))
            self.poses.append((R, ca.vertcat(*t)))
        self.quality = None
        self._placements: dict = {}       # link, or (link, primitive index) -> (R, t)
        self._twists: dict[str, dict | None] = {}
        self._centres: dict[str, ca.SX] = {}
        self._contacts: dict[tuple[str, int], LinkContact] = {}
        self._sd_functions: dict[int, ca.Function] = {}
        self.taps = Taps()   # spline reads of mesh shapes (cxopt.nlp.taps)

    # ------------------------------------------------------------------ variables
    @property
    def n(self) -> int:
        """Number of configuration variables, the length of ``x``."""
        return len(self.variables)

    @cached_property
    def names(self) -> list[str]:
        """The variables' names in ``x`` order (joint names, ``ball.x``, ``box.qw``...)."""
        return [v.name for v in self.variables]

    def quaternion_indices(self, payload: str) -> list[int]:
        """Indices in ``x`` of a payload's quaternion (empty if its rotation is frozen)."""
        return [k for k, v in enumerate(self.variables) if v.kind == "quaternion" and v.owner == payload]

    @cached_property
    def q_jacobian(self) -> ca.DM:
        """∂q/∂x, shape=(nq, n): how the joint vector depends on the variables (a constant
        selection: each free joint is one variable)."""
        return ca.evalf(ca.jacobian(self.q, self.x))

    def depends(self, expr) -> bool:
        """True if ``expr`` depends on any configuration variable."""
        return bool(ca.depends_on(ca.SX(expr), self.x))

    # ------------------------------------------------------------------ hand geometry
    def link_placement(self, link: str):
        """(R (3, 3), p (3, 1)) of a link's body frame in the root frame."""
        if link not in self._placements:
            self._placements[link] = self.kin.placement(self.q, link)
        return self._placements[link]

    def primitive_placement(self, link: str, i: int):
        """(R (3, 3), t (3, 1)) of the link's i-th primitive in the root frame (cached: one
        expression for every row that reads it)."""
        key = (link, i)
        if key not in self._placements:
            R, t = self.link_placement(link)
            prim = self.primitives[link][i]
            self._placements[key] = ca.mtimes(R, ca.DM(prim.R)), ca.mtimes(R, ca.DM(prim.t)) + t
        return self._placements[key]

    def joint_twists(self, link: str):
        """:meth:`~cxopt.hand.kinematics.CasadiKinematics.joint_twists` of ``link`` at ``q``
        (cached: one expression per joint for every row that reads it)."""
        if link not in self._twists:
            self._twists[link] = self.kin.joint_twists(self.q, link)
        return self._twists[link]

    def centres(self, link: str):
        """World centres of the link's spheres, shape=(3, k) [m]."""
        if link not in self._centres:
            R, p = self.link_placement(link)
            C = ca.DM(self.spheres[link].centers.T)
            self._centres[link] = ca.mtimes(R, C) + ca.repmat(p, 1, C.shape[1])
        return self._centres[link]

    def radii(self, link: str) -> np.ndarray:
        """Radii [m] of the link's spheres, shape=(k,), in the order of :meth:`centres`."""
        return self.spheres[link].radii

    def close_sphere_pairs(self, a: str, b: str) -> list[tuple[int, int]]:
        """Sphere pairs (i of ``a``, k of ``b``) that come within the pruning threshold in some
        sampled configuration (:mod:`cxopt.nlp.pruning`)."""
        return self._pair_cache().pairs(a, b)

    def save_pruning(self) -> None:
        """Keep the close sphere pairs found so far on disk (:class:`~cxopt.nlp.pruning.PairCache`)."""
        if self._pairs is not None:
            self._pairs.save()

    def _pair_cache(self) -> "pruning.PairCache":
        if self._pairs is None:
            links = list(self.spheres)
            Q = pruning.sample_configurations(self.instance, self.prune_samples)
            samples = pruning.world_centres(self.instance, self.spheres, links, Q)
            self._pairs = pruning.PairCache(samples, {lk: self.radii(lk) for lk in links}, self.prune_threshold)
        return self._pairs

    def close_spheres(self, a: str, b: str) -> np.ndarray:
        """Indices of ``a``'s spheres that come within the pruning threshold of ``b``'s spheres
        in some sampled configuration (:mod:`cxopt.nlp.pruning`)."""
        return np.array(sorted({i for i, _ in self.close_sphere_pairs(a, b)}), dtype=int)

    # ------------------------------------------------------------------ payload geometry
    def to_local(self, R, t, p_world):
        """Points, shape=(3, k), from the root frame into a frame placed at (R, t)."""
        return ca.mtimes(R.T, p_world - ca.repmat(t, 1, p_world.shape[1]))

    def _sd_function(self, key, shape, cheap: bool = False) -> ca.Function:
        """Cached ``p_local (3,1) -> (sd, ∇sd (3,1))`` of a shape's smooth signed distance
        (``cheap``: a box's exact piecewise-smooth distance, :func:`~cxopt.nlp.smoothmath.box_distance`)."""
        key = (key, cheap)
        if key not in self._sd_functions:
            p = ca.SX.sym("p", 3, 1)
            if cheap and getattr(shape, "kind", "") == "box":
                sd, grad = box_distance_gradient(p, shape.half_extents)
            else:
                sd = shape.smooth_sd(p)
                grad = ca.gradient(sd, p)
            self._sd_functions[key] = ca.Function(f"sd_{len(self._sd_functions)}", [p], [sd, grad])
        return self._sd_functions[key]

    def _tapped_sd_function(self, key, shape, gradient: bool) -> ca.Function:
        """Cached ``(p_local (3,1), tap data (29,1)) -> (sd, ∇sd (3,1))`` of a mesh's smooth
        distance through its Taylor model (:mod:`cxopt.nlp.taps`): of order 3 when the gradient
        is read (its second derivatives are then exact too), else of order 2 and sd alone."""
        key = (key, "tap", gradient)
        if key not in self._sd_functions:
            p, d = ca.SX.sym("p", 3, 1), ca.SX.sym("d", N_DATA, 1)
            sd = shape.taylor_sd(p, d, 3 if gradient else 2)
            out = [sd, ca.gradient(sd, p)] if gradient else [sd]
            self._sd_functions[key] = ca.Function(f"sd_{len(self._sd_functions)}", [p, d], out)
        return self._sd_functions[key]

    def shape_sd(self, key, shape, R, t, p_world, cheap: bool = False, gradient: bool = True):
        """(sd row (1, k), outward gradients in the root frame (3, k), or None without
        ``gradient``) of ``shape`` placed at (R, t), at world points ``p_world`` shape=(3, k). A
        mesh is read through taps (:attr:`taps`: its spline's data at the points enter as inputs)."""
        local = self.to_local(R, t, p_world)
        k = p_world.shape[1]
        if hasattr(shape, "taylor_sd"):
            data = self.taps.add(shape, shape.grid_clamp(local))
            f = self._tapped_sd_function(key, shape, gradient).map(k)
            sd, grad = f(local, data) if gradient else (f(local, data), None)
        else:
            sd, grad = self._sd_function(key, shape, cheap).map(k)(local)
        return sd, (ca.mtimes(R, grad) if gradient else None)

    def link_sd_in_frame(self, link: str, p_world, cheap: bool = False) -> FrameDistance:
        """:meth:`link_sd` with its gradients and points in the frame of the link's one
        primitive (the root frame when it has several, or a mesh): a sum over the points then
        needs no rotation per point."""
        prims = self.primitives[link]
        if len(prims) > 1 or hasattr(prims[0].shape, "taylor_sd"):
            sd, grad = self.link_sd(link, p_world, cheap)
            return FrameDistance(sd, grad, p_world, ca.DM.eye(3), ca.DM.zeros(3, 1))
        Rp, tp = self.primitive_placement(link, 0)
        local = self.to_local(Rp, tp, p_world)
        sd, grad = self._sd_function(("link", f"{link}_0"), prims[0].shape, cheap).map(p_world.shape[1])(local)
        return FrameDistance(sd, grad, local, Rp, tp)

    def payload_sd(self, j: int, p_world, gradient: bool = True):
        """Smooth signed distance of payload ``j`` at world points (3, k): (sd (1, k), ∇ (3, k)
        or None without ``gradient``)."""
        R, t = self.poses[j]
        return self.shape_sd(("payload", j), self.instance.payloads[j].shape, R, t, p_world, gradient=gradient)

    def obstacle_pose(self, k: int):
        """(R, t) of obstacle ``k`` in the root frame (fixed to the hand or to a payload)."""
        ob = self.instance.obstacles[k]
        R0, t0 = ca.SX(quat_to_matrix(ob.pose.quaternion)), ca.SX(np.asarray(ob.pose.position, float))
        if ob.frame == "hand":
            return R0, t0
        j = [p.name for p in self.instance.payloads].index(ob.frame)
        R, t = self.poses[j]
        return ca.mtimes(R, R0), ca.mtimes(R, t0) + t

    def obstacle_sd(self, k: int, p_world, gradient: bool = True):
        """Smooth signed distance [m] of obstacle ``k`` at world points ``p_world`` (3, N): (sd (1, N),
        ∇ in the root frame (3, N) or None without ``gradient``)."""
        R, t = self.obstacle_pose(k)
        return self.shape_sd(("obstacle", k), self.instance.obstacles[k].shape, R, t, p_world, gradient=gradient)

    # ------------------------------------------------------------------ exact link shapes
    def has_shape(self, link: str) -> bool:
        """The link has an exact shape whose smooth distance is C^∞ (no capsule: its smooth
        distance is only C¹ across the end planes, which stalls Newton steps near a joint)."""
        prims = self.primitives.get(link)
        return bool(prims) and all(getattr(p.shape, "kind", "") != "capsule" for p in prims)

    def link_sd(self, link: str, p_world, cheap: bool = False):
        """Smooth signed distance of ``link``'s exact shape (soft minimum over its primitives) at
        world points ``p_world`` (3, k): (sd (1, k), outward gradient in the root frame (3, k)).
        ``cheap``: boxes by their exact piecewise-smooth distance (self-collision rows)."""
        sds, grads = [], []
        for i, prim in enumerate(self.primitives[link]):
            Rp, tp = self.primitive_placement(link, i)
            sd, g = self.shape_sd(("link", f"{link}_{i}"), prim.shape, Rp, tp, p_world, cheap)
            sds.append(sd)
            grads.append(g)
        if len(sds) == 1:
            return sds[0], grads[0]
        S = ca.vertcat(*sds)                      # (n_prim, k)
        vals, gs = [], []
        for c in range(S.shape[1]):
            v, w = softmin(S[:, c], self.tau)
            vals.append(v)
            gs.append(sum((w[i] * grads[i][:, c] for i in range(len(grads))), ca.SX.zeros(3, 1)))
        return ca.horzcat(*vals), ca.horzcat(*gs)

    # ------------------------------------------------------------------ contacts
    def link_contact(self, link: str, j: int) -> LinkContact:
        """Smooth contact geometry of ``link``'s spheres against payload ``j`` (cached): d the
        soft minimum of sd(centre_k) − r_k with weights w_k, the normal the payload's at the
        weighted centre, the point the weighted spheres' nearest point (:class:`LinkContact`;
        C^∞). A ball against a link with an exact C^∞ shape: sd_link(ball centre) − R, no
        sphere-set error."""
        key = (link, j)
        shape = self.instance.payloads[j].shape
        if key not in self._contacts and getattr(shape, "kind", "") == "sphere" and self.has_shape(link):
            # a ball against a link's exact shape: sd_link(centre) − R, no sphere-set error
            R_ball = float(shape.radius)
            c = self.poses[j][1]
            sd, grad = self.link_sd(link, c)
            g = grad[:, 0] / safe_norm(grad[:, 0])
            self._contacts[key] = LinkContact(link, j, sd[0] - R_ball, c - R_ball * g, -g)
        if key not in self._contacts:
            C = self.centres(link)
            r = ca.DM(self.radii(link)).T
            sd, _ = self.payload_sd(j, C, gradient=False)
            dist, w = softmin((sd - r).T, self.tau)
            if self.tau_point > 0 and getattr(shape, "kind", "") != "sphere":
                # wider weights for the point: with the distance's τ the weighted centre jumps
                # from sphere to sphere as a flat face or a mesh slides (optimal.md)
                _, w = softmin((sd - r).T, self.tau_point)
            # point and normal from one payload gradient, at the weighted centre: the surrogate
            # rows then differentiate one sd evaluation per link, not one per sphere
            c_bar = ca.mtimes(C, w)
            _, g_c = self.payload_sd(j, c_bar)
            n = g_c[:, 0] / safe_norm(g_c[:, 0])
            self._contacts[key] = LinkContact(link, j, dist, c_bar - ca.mtimes(r, w) * n, n)
        return self._contacts[key]

    def payload_distance(self, link: str, j: int):
        """Smooth distance [m] of ``link`` to payload ``j`` (see :meth:`link_contact`)."""
        return self.link_contact(link, j).distance


def _variables(instance) -> list[CXVariable]:
    hand = instance.hand
    out = []
    for j in instance.free_joints:
        i = hand.joint_index(j)
        out.append(CXVariable(j, "joint", None, i, float(hand.lower[i]), float(hand.upper[i])))
    for p in instance.payloads:
        for k, c in enumerate("xyz"):
            if p.free_position[k]:
                out.append(CXVariable(f"{p.name}.{c}", "position", p.name, k,
                                      float(p.position_lower[k]), float(p.position_upper[k])))
        if p.free_rotation:
            for k, c in enumerate("wxyz"):
                out.append(CXVariable(f"{p.name}.q{c}", "quaternion", p.name, k, -1.0, 1.0))
    return out
