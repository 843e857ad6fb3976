"""The pregrasp pose of a grasp: the open hand a replay approaches the grasp from.

DexGraspBench / BODex replay a grasp as pregrasp → grasp → squeeze. cxopt's hold test starts at
the grasp itself and needs no pregrasp; this pose is for replays that approach. The payloads stay
where the grasp has them and the fingers open: each contact point on a link that joints move
retreats ``retreat`` along the payload's outward normal and no other link enters a payload
(Gauss–Newton steps on the exact distances: least-norm joint steps Δq with nᵢᵀJᵢ(q)Δq the
distance still missing, Jᵢ the Jacobian of the link's witness point), clipped to the joint
limits. The pose is kept only when, on exact geometry (coal), every
retreating contact link ends at least ``retreat``/2 from the payloads, and there and at 1/3 and
2/3 of the straight joint-space path from it to the grasp no link penetrates a payload deeper
than the penetration tolerance, no links collide with each other (the instance's self-collision
sets) and none touches an obstacle. Else 5 mm and 2.5 mm are tried; if none passes, the record
has no joints and says why. A contact on a link no joint moves (the palm) stays: a replay
approaches it with the wrist, which the grasp file does not hold.

    python -m cxopt.sim.pregrasp FILE...   # per grasp file: the pregrasps found again, and their time
"""

from __future__ import annotations

import sys
import time

import numpy as np

from ..configuration import Configuration
from ..sets.contacts import ContactFinder
from ..sets.collection import instance_sets
from ..sets.obstacles import ObstacleCollision
from ..sets.self_collision import FingerPairCollision, FingerSelfCollision

RETREAT = 0.01                 # [m] first try; then halved twice
TRIES = 3
PATH = (1 / 3, 2 / 3)          # intermediate poses of the approach checked, besides the pregrasp
STEPS = 8                      # Gauss–Newton steps of the opening
MOVES = 1e-9                   # [m/rad] a contact row below this: no joint moves the point along its normal


class PregraspChecker:
    """The exact tests of one instance's pregrasp poses (built once per instance: ~10 ms)."""

    def __init__(self, instance):
        self.instance = instance
        self.finder = ContactFinder(instance)
        sets = instance_sets(instance)
        self.self_sets = [s for s in sets if isinstance(s, (FingerSelfCollision, FingerPairCollision))]
        self.obstacles = [s for s in sets if isinstance(s, ObstacleCollision)]

    def fault(self, cfg, retreating: set[str], clearance: float | None) -> tuple[str, float]:
        """("", smallest distance of the ``retreating`` links [m]) when ``cfg`` passes, else
        (what fails, that distance); ``clearance``: the least distance asked of those links
        (None on the path, where only penetration counts)."""
        tol = self.instance.thresholds.penetration_tolerance
        dists = self.finder.distances(cfg)
        own = min([d.distance for d in dists if d.link in retreating], default=np.inf)
        deep = min(dists, key=lambda d: d.distance, default=None)
        if deep is not None and deep.distance < -tol:
            return f"{deep.link} {-deep.distance * 1e3:.2f} mm deep in {self.instance.payloads[deep.payload].name}", own
        if clearance is not None and own < clearance:
            return f"a retreating contact link only {own * 1e3:.2f} mm from the payload", own
        for s in self.self_sets:
            if s.contains(cfg):
                pairs = ", ".join(f"{a}/{b}" for a, b in s.colliding_links(cfg))
                return f"self-collision {pairs}", own
        for s in self.obstacles:
            if s.contains(cfg):
                return f"collision {s.name}", own
        return "", own


def pregrasp_record(cfg, contacts, checker: PregraspChecker | None = None) -> dict:
    """The grasp file's ``pregrasp`` record of configuration ``cfg`` (a
    :class:`~cxopt.configuration.Configuration`) with its verified ``contacts``
    (:class:`~cxopt.grasp.Contact`, hand root frame), see the module doc:

    ``joints``: every movable joint by name [rad], or None when no pose passed;
    ``retreat`` [m]: the retreat that passed (0 when none); ``clearance`` [m]: the smallest exact
    distance of the retreating contact links to the payloads there; ``staying``: the contact
    links no joint moves (they stay in contact); ``path_checked``: the fractions of the path from
    the pregrasp to the grasp checked (the pregrasp is 0, the grasp 1); ``reason``: why no pose
    passed ("" when one did). ``{}`` without contacts.
    """
    if not contacts:
        return {}
    inst = cfg.instance
    hand = inst.hand
    checker = checker if checker is not None and checker.instance is inst else PregraspChecker(inst)
    q = np.asarray(cfg.q, float)
    rows, staying, retreating = [], set(), set()
    for c in contacts:
        n = np.asarray(c.normal, float)
        a = (n / (np.linalg.norm(n) or 1.0)) @ hand.point_jacobian(q, c.link, c.point)
        if np.linalg.norm(a) > MOVES:
            rows.append(a)
            retreating.add(c.link)
        else:
            staying.add(c.link)
    staying -= retreating            # a link with one movable contact row retreats
    record = {"joints": None, "retreat": 0.0, "clearance": None, "staying": sorted(staying),
              "path_checked": [0.0, *PATH], "reason": ""}
    if not rows:
        return {**record, "reason": "no contact is on a link that joints move"}
    reason = ""
    for k in range(TRIES):
        r = RETREAT / 2 ** k
        q1 = _opened(checker, cfg, retreating, r)
        reason, clearance = checker.fault(Configuration(inst, q1, cfg.poses), retreating, r / 2)
        for t in PATH:
            if reason:
                break
            reason, _ = checker.fault(Configuration(inst, q1 + t * (q - q1), cfg.poses), retreating, None)
        if not reason:
            return {**record, "joints": dict(zip(hand.joint_names, q1.tolist())), "retreat": r,
                    "clearance": float(clearance)}
        reason = f"at a {r * 1e3:g} mm retreat: {reason}"
    return {**record, "reason": reason}


def _opened(checker: PregraspChecker, cfg, links: set[str], r: float) -> np.ndarray:
    """Joints [rad] with each of ``links`` about ``r`` [m] from the payloads and no other link
    inside one: Gauss–Newton steps on the exact distances d (least-norm Δq with nᵀJΔq = r − d
    for each of ``links`` nearer than r and = −d for any other link with d < 0, J the Jacobian
    of its witness point, n the payload's outward normal there), clipped to the limits (a joint
    a step drives past its limit stays at it, and the next steps move the others), at most
    :data:`STEPS` of them."""
    inst, hand = cfg.instance, cfg.instance.hand
    q = np.asarray(cfg.q, float).copy()
    free = np.ones(len(q), bool)             # a joint the step drove past a limit stays there
    for _ in range(STEPS):
        rows, b = [], []
        for d in checker.finder.distances(Configuration(inst, q, cfg.poses)):
            goal = r if d.link in links else 0.0
            if d.distance < goal * (1 - 1e-3):
                a = d.normal @ hand.point_jacobian(q, d.link, d.hand_point)
                if np.linalg.norm(a) > MOVES:
                    rows.append(a)
                    b.append(goal - d.distance)
        if not rows or not free.any():
            break
        dq = np.zeros(len(q))
        dq[free] = np.linalg.lstsq(np.array(rows)[:, free], np.array(b), rcond=None)[0]
        step = q + dq
        free &= (step >= hand.lower) & (step <= hand.upper)
        q = np.clip(step, hand.lower, hand.upper)
    return q


def main(argv=None) -> int:
    """Per grasp file: how many of its grasps the pregrasp is found for, computed again from the
    file's joints and contacts (its instance loaded by name), and the median time a grasp."""
    from ..cli.parser import OneLineParser
    from ..grasp import read_grasps
    from ..instance import load_instance

    p = OneLineParser(prog="python -m cxopt.sim.pregrasp", description=main.__doc__.split("\n")[0])
    p.add_argument("files", nargs="+")
    args = p.parse_args(argv)
    for f in args.files:
        grasps = [g for g in read_grasps(f) if g.verified]
        if not grasps:
            print(f"{f}: no verified grasp")
            continue
        inst = load_instance(grasps[0].instance)
        checker, times, found = PregraspChecker(inst), [], 0
        for g in grasps:
            cfg = Configuration(inst, g.q(inst.hand.joint_names), [(o["position"], o["quaternion"]) for o in g.objects])
            t0 = time.perf_counter()
            found += pregrasp_record(cfg, g.contacts, checker).get("joints") is not None
            times.append(time.perf_counter() - t0)
        print(f"{f}: pregrasp for {found} of {len(grasps)} verified grasps, median {1e3 * np.median(times):.1f} ms "
              f"a grasp ({sum(times):.2f} s in all)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
