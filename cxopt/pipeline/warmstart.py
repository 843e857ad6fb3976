"""Warm starts: quasi-random samples of the decomposed subspaces near ∂Ψ_pyld, combined over fingers.

Following the paper's decomposition (sec. IV), a finger's contact with a payload depends only on
its own joints and the payload's pose. So, for each sampled payload pose, each active finger's
joints are sampled alone (scrambled Sobol, seeded) and kept when the finger's closest link lies
within ``[-inner, outer]`` of the payload surface on exact geometry (near the boundary of
Ψ_pyld,i); one kept sample per finger is combined into a full CX point, combinations in
finger–finger collision are dropped, and the rest are ranked by the exact quality of their
near-contacts (the instance's measure; with several payloads the smallest payload's), best
first. A finger none of whose samples is near a payload stays at its nominal joints, and the
palm where it is, so a payload pose where a link of such a finger or the palm lies deeper than
the band gives no start (in utah_mit_sphere's pose 10 of seed 0 every sample of the index finger
has a link deeper than the band). A finger (and the palm) brings one near-contact to each
payload it is near, so with two payloads one finger may hold both: with one contact per
finger, four fingers and the palm give two balls at most 3 + 2 contacts, and two point contacts
with friction never resist the torque about the line through them (Q1 = 0). The ranking
computes a convex hull only for candidates whose support-value upper bound on Q1 can still
reach the k best found (the same starts as computing every hull; ~1/3 of them are computed on
the Allegro instances).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.stats import qmc

from ..configuration import placement
from ..cxspace import CXSpace
from ..sets import ContactFinder, FingerPairCollision, LinkDistance, QualityAtLeast, hand_parts
from ..sets.parts import PALM


@dataclass(frozen=True)
class WarmStart:
    """A start: CX coordinates ``x`` shape=(dim,), its near-contacts (per contacting finger and
    payload the finger is near: the finger's closest link among those the NLP models exactly, e.g.
    its tip, else its closest link; and the palm when near), and its ranking ``score``
    (quality)."""

    x: np.ndarray
    contacts: tuple[LinkDistance, ...]
    score: float


@dataclass(frozen=True)
class WarmStartSettings:
    """Sampling sizes and the boundary band [m] (``inner`` inside, ``outer`` outside the surface).

    ``combinations_per_pose`` is for one payload; with J payloads it is multiplied by
    ``payload_factor`` ** (J − 1): a random combination gives every payload the three contacts
    force closure needs less often the more payloads share the fingers.
    ``fixed_pose_combinations``: the draws instead when every payload's pose is fixed (one pose
    is sampled, not ``poses``); None: ``combinations_per_pose``. A formulation sets it
    (``[warm_start]``, e.g. ``adequate``'s 2048: the 16 poses' draws, all at the one pose)."""

    poses: int = 16
    samples_per_finger: int = 256
    combinations_per_pose: int = 128
    payload_factor: int = 4
    inner: float = 0.004
    outer: float = 0.012
    fixed_pose_combinations: int | None = None

    def __post_init__(self):
        """Each count a whole number ≥ 1 (``fixed_pose_combinations`` also None), each band a
        finite length ≥ 0 [m]: else an :class:`~cxopt.errors.InputError` naming the field."""
        from ..errors import InputError
        from ..values import is_finite, whole_number_problem

        for name in ("poses", "samples_per_finger", "combinations_per_pose", "payload_factor",
                     "fixed_pose_combinations"):
            value = getattr(self, name)
            problem = None if value is None and name == "fixed_pose_combinations" else whole_number_problem(value, 1)
            if problem:
                raise InputError("WarmStartSettings", name, problem)
        for name in ("inner", "outer"):
            value = getattr(self, name)
            if not is_finite(value) or value < 0:
                raise InputError("WarmStartSettings", name, f"must be a finite length >= 0 [m], got {value!r}")

    @classmethod
    def of(cls, formulation) -> "WarmStartSettings":
        """The defaults with a :class:`~cxopt.nlp.formulation.Formulation`'s ``[warm_start]``."""
        return cls(fixed_pose_combinations=formulation.fixed_pose_combinations)

    def combinations(self, n_payloads: int, fixed: bool = False) -> int:
        """Combinations of finger samples drawn per payload pose (``fixed``: at the one pose of
        payloads whose poses are all fixed)."""
        per_pose = self.combinations_per_pose
        if fixed and self.fixed_pose_combinations is not None:
            per_pose = self.fixed_pose_combinations
        return per_pose * self.payload_factor ** max(n_payloads - 1, 0)


def _sobol(dim: int, n: int, rng: np.random.Generator) -> np.ndarray:
    if dim == 0:
        return np.zeros((1, 0))
    return qmc.Sobol(dim, scramble=True, seed=rng).random(n)


class WarmStarter:
    """Builds ranked warm starts for one instance (exact geometry, coal)."""

    def __init__(self, instance, settings: WarmStartSettings | None = None):
        self.instance = instance
        self.settings = settings or WarmStartSettings()
        self.space = CXSpace(instance)
        self.finder = ContactFinder(instance, exact_depth=False)
        self.quality = QualityAtLeast(instance, q_min=0.0, finder=self.finder)
        parts = hand_parts(instance.hand)
        with_geometry = set(self.finder.links)
        self.fingers = [f for f in instance.active_fingers if parts.get(f)]
        self.finger_links = {f: [lk for lk in parts[f] if lk in with_geometry] for f in self.fingers}
        self.palm_links = [lk for lk in parts.get(PALM, []) if lk in with_geometry]
        self._kinematics = instance.hand.model.createData()
        self.contact_links = set(instance.hand.contact_links)
        self.exact_links = {lk for lk in self.contact_links if _round_link(instance.hand, lk)}
        self.pairs = [FingerPairCollision(instance, a, b, 0.0)
                      for i, a in enumerate(self.fingers) for b in self.fingers[i + 1:]]
        self.pose_idx = [k for k, c in enumerate(self.space.coordinates) if c.kind != "joint"]
        self.finger_idx = {f: self.space.indices(finger=f) for f in self.fingers}
        self.fingers_apart = self._fingers_move_their_own_links()

    def _fingers_move_their_own_links(self) -> bool:
        """No finger's coordinates move a link of another finger or of the palm: a finger
        sample's distances then hold in every combination of samples at that payload pose."""
        hand = self.instance.hand
        model, objects = hand.model, hand.collision_model.geometryObjects
        joint_of_q = {i: J for J in range(1, model.njoints)
                      for i in range(model.joints[J].idx_q, model.joints[J].idx_q + model.joints[J].nq)}

        def moved_by(link: str) -> set[int]:
            return {int(J) for g in hand.link_geometries.get(link, []) for J in model.supports[objects[g].parentJoint]}

        for f in self.fingers:
            mine = {joint_of_q[self.space.coordinates[k].index] for k in self.finger_idx[f]}
            others = [lk for g in self.fingers if g != f for lk in self.finger_links[g]] + self.palm_links
            if any(mine & moved_by(lk) for lk in others):
                return False
        return True

    def _scaled(self, idx: list[int], u: np.ndarray) -> np.ndarray:
        lo, hi = self.space.lower[idx], self.space.upper[idx]
        return lo + u * (hi - lo)

    def _pose_samples(self, rng) -> np.ndarray:
        nominal = self.space.nominal()[self.pose_idx]
        if not self.pose_idx:
            return nominal[None, :]
        samples = self._scaled(self.pose_idx, _sobol(len(self.pose_idx), self.settings.poses, rng))
        return np.vstack([nominal, samples[: self.settings.poses - 1]])

    def _near(self, x: np.ndarray, links: list[str]) -> list[LinkDistance] | None:
        """Contact links within the band; None if any link penetrates deeper than ``inner`` (inside Ψ_pyld)."""
        q, poses = self.space.split(x)
        return self._near_at(q, [placement(*pose) for pose in poses], links)

    def _near_at(self, q: np.ndarray, at: list, links: list[str]) -> list[LinkDistance] | None:
        """:meth:`_near` at joints ``q`` [rad] with the payloads placed at ``at`` (``pin.SE3``)."""
        s = self.settings
        pin.forwardKinematics(self.instance.hand.model, self._kinematics, q)
        dists = [d for j, M in enumerate(at)
                 for d in self.finder.distances_at(self._kinematics, M, links, j, upto=s.outer)]
        if any(d.distance < -s.inner for d in dists):
            return None
        return [d for d in dists if d.link in self.contact_links]

    def _pick(self, near: list[LinkDistance]) -> list[LinkDistance]:
        """The contacts to make active, one per payload the links are near: the closest link
        among those the NLP models exactly (spheres and capsules, e.g. fingertips), else the
        closest link."""
        picked = []
        for j in sorted({d.payload for d in near}):
            mine = [d for d in near if d.payload == j]
            exact = [d for d in mine if d.link in self.exact_links]
            picked.append(min(exact or mine, key=lambda d: d.distance))
        return picked

    def _deepest(self, x: np.ndarray, palm_near, idle: list[str]) -> LinkDistance | None:
        """The deepest link deeper than ``inner`` inside a payload at ``x`` among the palm's
        links (when ``palm_near`` is None: the palm was too deep) and the ``idle`` finger links
        (at their joints in ``x``), or None."""
        links = [*(self.palm_links if palm_near is None else []), *idle]
        if not links:
            return None
        q, poses = self.space.split(x)
        pin.forwardKinematics(self.instance.hand.model, self._kinematics, q)
        deep = [d for j, pose in enumerate(poses)
                for d in self.finder.distances_at(self._kinematics, placement(*pose), links, j, upto=-self.settings.inner)]
        return min(deep, key=lambda d: d.distance, default=None)

    def no_start_reason(self) -> str:
        """Why the last :meth:`starts` gave no start, in one sentence: when at every sampled
        payload pose the palm or a finger link left at its nominal joints lies deeper than the
        band inside a payload, which link and how deep [mm] at the nominal (first) pose."""
        inner_mm = self.settings.inner * 1e3
        blocked = self.blocked
        if blocked and all(b is not None for b in blocked):
            d = blocked[0]
            payload = self.instance.payloads[d.payload].name
            where = "at the payload's pose" if len(blocked) == 1 else \
                f"at every one of the {len(blocked)} sampled payload poses"
            return (f"{where} the palm or a finger link at its nominal joints lies deeper than {inner_mm:g} mm "
                    f"inside the payload (at the nominal pose link {d.link} lies {-d.distance * 1e3:.1f} mm "
                    f"inside {payload}) - does the payload overlap the hand?")
        deep = sum(b is not None for b in blocked)
        also = (f" ({deep} of {len(blocked)} sampled payload poses have a link deeper than {inner_mm:g} mm "
                "inside the payload)") if deep else ""
        return ("no sampled configuration brings two fingers (or a finger and the palm) near the payload "
                f"surface{also} - is the payload within reach?")

    def starts(self, k: int, seed: int = 0) -> list[WarmStart]:
        """Up to ``k`` distinct warm starts, best score first; reproducible for a given seed.
        ``blocked`` then holds, per sampled payload pose that gave no candidate, the deepest
        link that blocked it (see :meth:`no_start_reason`), else None."""
        rng = np.random.default_rng(seed)
        s = self.settings
        out: list[WarmStart] = []
        self.blocked: list[LinkDistance | None] = []
        base = self.space.nominal()
        n_payloads = len(self.instance.payloads)
        finger_u = {f: _sobol(len(self.finger_idx[f]), s.samples_per_finger, rng) for f in self.fingers}
        for pose in self._pose_samples(rng):
            x_pose = base.copy()
            x_pose[self.pose_idx] = pose
            q_pose, poses = self.space.split(x_pose)
            at = [placement(*p) for p in poses]              # once a pose: only the finger's joints vary
            kept: dict[str, list[tuple[np.ndarray, LinkDistance]]] = {}
            for f in self.fingers:
                idx = self.finger_idx[f]
                q_idx = [self.space.coordinates[k].index for k in idx]
                for values in self._scaled(idx, finger_u[f]):
                    q = q_pose.copy()
                    q[q_idx] = values
                    near = self._near_at(q, at, self.finger_links[f]) if self.finger_links[f] else []
                    if near:
                        kept.setdefault(f, []).append((values, self._pick(near)))
            near = self._near(x_pose, self.palm_links) if self.palm_links else []
            palm = self._pick(near or [])
            touching = [f for f in self.fingers if kept.get(f)]
            idle = [lk for f in self.fingers if f not in touching for lk in self.finger_links[f]]
            if len(touching) + bool(palm) < 2:
                self.blocked.append(self._deepest(x_pose, near, idle))
                continue
            # the palm and the fingers none of whose samples is near stay as at x_pose: too deep
            # there, no start (the combinations are still drawn, so the other poses' draws stay)
            deep = near is None or any(self._near(x_pose, self.finger_links[f]) is None
                                       for f in self.fingers if f not in touching and self.finger_links[f])
            self.blocked.append(self._deepest(x_pose, near, idle) if deep else None)
            for _ in range(s.combinations(n_payloads, fixed=not self.pose_idx)):
                x = x_pose.copy()
                contacts = list(palm)
                for f in touching:
                    values, picked = kept[f][rng.integers(len(kept[f]))]
                    x[self.finger_idx[f]] = values
                    contacts.extend(picked)
                if deep or any(sum(d.payload == j for d in contacts) < 2 for j in range(n_payloads)):
                    continue                      # every payload needs two contacts to be held
                cfg = self.space.point(x)
                if any(p.contains(cfg) for p in self.pairs):
                    continue
                # each picked distance is the one at x already when a finger's links move with
                # its own joints only (the payloads are at this pose): the same starts, ~0.92 of
                # the time at the paper instance's one pose
                found = contacts if self.fingers_apart else [
                    self.finder.link_distance(cfg, d.link, d.payload) for d in contacts]
                centers = [cfg.payload_center(j) for j in range(len(self.instance.payloads))]
                out.append((x, tuple(found), self.quality.wrenches(found, centers)))
        return self._best(out, k)

    def _best(self, candidates: list[tuple], k: int) -> list[WarmStart]:
        """The first ``k`` distinct candidates (x, contacts, wrenches) by exact quality, best
        first, ties in sampling order — as if every candidate's quality were computed, but the
        convex hulls are computed in order of a cheap upper bound (support values,
        :meth:`~cxopt.sets.quality.QualityAtLeast.bound_of_wrenches`) only until no remaining
        bound can reach the k-th best quality found."""
        Q = self.quality
        bounds = np.array([Q.bound_of_wrenches(W) for _, _, W in candidates])
        score = np.where(bounds > 0.0, np.nan, 0.0)     # bound 0: quality exactly 0
        order = [i for i in np.argsort(-bounds, kind="stable") if bounds[i] > 0.0]
        for n, i in enumerate(order):
            if n >= k and n % 8 == 0:
                top = self._ranked(candidates, score, k)
                if len(top) == k and bounds[i] < top[-1].score:
                    break
            score[i] = Q.of_wrenches(candidates[i][2])
        return self._ranked(candidates, score, k)

    @staticmethod
    def _ranked(candidates, score: np.ndarray, k: int) -> list[WarmStart]:
        """Distinct starts among the candidates with a known score, best first (stable)."""
        known = [i for i in np.argsort(-np.nan_to_num(score, nan=-np.inf), kind="stable") if not np.isnan(score[i])]
        return [WarmStart(candidates[i][0], candidates[i][1], float(score[i]))
                for i in _distinct([candidates[i][0] for i in known], known, k)]


def _round_link(hand, link: str) -> bool:
    """The link's collision geometry is spheres and capsules (cylinders with sphere caps) only."""
    geoms = [hand.collision_model.geometryObjects[g].geometry for g in hand.link_geometries.get(link, [])]
    kinds = [type(g).__name__ for g in geoms]
    return bool(kinds) and set(kinds) <= {"Sphere", "Capsule", "Cylinder"} and \
        kinds.count("Sphere") >= 2 * kinds.count("Cylinder")


def _distinct(xs: list[np.ndarray], ids: list[int], k: int, tol: float = 1e-9) -> list[int]:
    """The first ``k`` of ``ids`` whose points ``xs`` differ by more than ``tol`` from every one picked."""
    picked: list[int] = []
    seen: list[np.ndarray] = []
    for x, i in zip(xs, ids):
        if all(np.max(np.abs(x - y)) > tol for y in seen):
            picked.append(i)
            seen.append(x)
        if len(picked) == k:
            break
    return picked
