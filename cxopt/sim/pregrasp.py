"""The pregrasp pose of a grasp: the open hand a replay approaches the grasp from.

DexGraspBench / BODex replay a grasp as pregrasp → grasp → squeeze. cxopt's hold test starts at
the grasp itself (``cxopt validate --set approach=pregrasp`` starts here instead); this pose is
for replays that approach. The payloads stay where the grasp has them and the instance's free
joints open (frozen ones keep their values): each contact point on a link that they move along
its normal retreats ``retreat`` along the payload's outward normal, no other link enters a
payload and (when they would collide otherwise) no two links and no link and obstacle come
nearer than :data:`SELF_CLEARANCE` (Gauss–Newton steps on coal's
exact distances: least-norm joint steps Δq with nᵀJ(q)Δq the distance still missing, J the
Jacobian of the witness point), clipped to the joint limits. The pose is kept only when, on
exact geometry, every retreating contact link ends at least ``retreat``/2 from the payloads, and
there and at the :data:`PATH` fractions of the straight joint-space path from it to the grasp no
link is deeper in a payload than at the grasp itself by more than :data:`PATH_SLACK` (a link
apart from the payloads at the grasp: not more than that inside), no two links collide (the instance's
self-collision sets) and none touches an obstacle. Else 5 mm and 2.5 mm are tried.

A contact no free joint moves along its normal (on the palm, or on a joint axis) is left by the
wrist: the hand root moves ``retreat`` along the mean normal of those contacts (``wrist``, in the
hand root frame at the grasp; payloads and obstacles stay where the grasp has them, so in the
hand's frame they move by −``wrist``), the fingers open as above, every contact link must end at
least ``retreat``/2 from the payloads, and the path checked moves the wrist back with the joints.
If that fails at every retreat, the fingers alone (those contacts staying) are tried; a grasp
with no such contact is tried so first. Then the wrist along the mean of all contact normals
(when it has length :data:`WRIST_MEAN_NORMAL` or more), then along the mean normal of the contact
links each failed opening of the fingers left short of ``retreat``/2 (a joint at its limit, a
link between two payloads). If nothing passes, the record has no joints and says why.

    python -m cxopt.sim.pregrasp FILE... [--instances DIR]   # per file and in all: pregrasps found again,
                                                            # their retreats, why not, their time
"""

from __future__ import annotations

import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

from ..configuration import Configuration
from ..grasp import read_grasps
from ..instance import load_instance
from ..sets.contacts import ContactFinder
from ..sets.collection import instance_sets
from ..sets.obstacles import ObstacleCollision
from ..sets.self_collision import FingerPairCollision, FingerSelfCollision

RETREAT = 0.01                 # [m] first try; then halved twice
TRIES = 3
PATH = tuple(k / 16 for k in range(1, 16))   # intermediate poses of the approach checked, besides the pregrasp
PATH_SLACK = 1e-4              # [m] on the path a link may be this much deeper than at the grasp
STEPS = 8                      # Gauss–Newton steps of the opening
SELF_CLEARANCE = 5e-4          # [m] links (or a link and an obstacle) nearer than this are pushed apart
MOVES = 1e-9                   # [m/rad] a contact row below this: no joint moves the point along its normal
WRIST_MEAN_NORMAL = 0.3        # |mean of the contact normals| needed to try the wrist when no contact stays


class WristConfiguration(Configuration):
    """A configuration with the hand root moved by ``wrist`` [m] shape=(3,) (in its frame at the
    grasp) from where the grasp has it: payloads given at their grasp poses and hand-fixed
    obstacles appear moved by −``wrist`` in the hand's frame (payload-fixed ones with their payload)."""

    def __init__(self, instance, q, poses, wrist):
        self.wrist = np.asarray(wrist, float)
        super().__init__(instance, q, [(np.asarray(t, float) - self.wrist, quat) for t, quat in poses])

    def obstacle_placement(self, index: int):
        M = super().obstacle_placement(index)
        if self.instance.obstacles[index].frame == "hand":
            M = M.copy()
            M.translation = M.translation - self.wrist
        return M


class PregraspChecker:
    """The exact tests of one instance's pregrasp poses (built once per instance: ~10 ms)."""

    def __init__(self, instance, finder: ContactFinder | None = None, sets=None):
        """``finder``, ``sets``: a :class:`~cxopt.sets.verify.Verifier`'s, to share (else built)."""
        self.instance = instance
        self.finder = finder if finder is not None else ContactFinder(instance)
        sets = sets if sets is not None else instance_sets(instance)
        self.self_sets = [s for s in sets if isinstance(s, (FingerSelfCollision, FingerPairCollision))]
        self.obstacles = [s for s in sets if isinstance(s, ObstacleCollision)]

    def depths(self, cfg) -> dict[tuple[str, int], float]:
        """(link, payload index) -> how deep [m] the link lies in the payload at ``cfg`` (0 apart)."""
        return {(d.link, d.payload): max(-d.distance, 0.0) for d in self.finder.distances(cfg)}

    def fault(self, cfg, retreating: set[str], clearance: float | None, allowed: dict) -> tuple[str, float]:
        """("", smallest distance of the ``retreating`` links [m]) when ``cfg`` passes, else
        (what fails, that distance); ``clearance``: the least distance asked of those links
        (None on the path); ``allowed``: (link, payload) -> the depth [m] a link may have (its
        depth at the grasp, :meth:`depths`), plus :data:`PATH_SLACK`."""
        if clearance is None:      # on the path: only links that may lie inside a payload
            dists = [d for j in range(len(cfg.poses))
                     for d in self.finder.distances_at(cfg.data, cfg.payload_placement(j), self.finder.links, j, 0.0)]
        else:
            dists = self.finder.distances(cfg)
        own = min([d.distance for d in dists if d.link in retreating], default=np.inf)
        for d in dists:
            if -d.distance > allowed.get((d.link, d.payload), 0.0) + PATH_SLACK:
                return (f"{d.link} {-d.distance * 1e3:.2f} mm deep in {self.instance.payloads[d.payload].name}"
                        + (f" (at the grasp {allowed[(d.link, d.payload)] * 1e3:.2f} mm)"
                           if allowed.get((d.link, d.payload)) else ""), own)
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

    ``joints``: every movable joint by name [rad], or None when no pose passed; ``wrist`` [m]
    shape=(3,): the hand root's move at the pregrasp, in its frame at the grasp (zeros: the
    fingers alone); ``retreat`` [m]: the retreat that passed (0 when none); ``clearance`` [m]:
    the smallest exact distance of the retreating contact links (with a wrist move, of every
    contact link) to the payloads there (None when no pose passed); ``staying``: the contact
    links the pregrasp leaves in contact (with the fingers alone, those whose contact point no
    free joint moves along its normal: the palm, a point on a joint axis); ``path_checked``: the fractions of the path from the
    pregrasp to the grasp checked (the pregrasp is 0, the grasp 1); ``reason``: why no pose
    passed ("" when one did; the fingers' reason, then the wrist's when it was tried).
    ``{}`` without contacts.
    """
    if not contacts:
        return {}
    inst = cfg.instance
    hand = inst.hand
    checker = checker if checker is not None and checker.instance is inst else PregraspChecker(inst)
    q = np.asarray(cfg.q, float)
    staying, retreating, normals = set(), set(), {}
    free = np.zeros(len(q), bool)
    free[inst.free_indices] = True
    for c in contacts:
        n = np.asarray(c.normal, float)
        n = n / (np.linalg.norm(n) or 1.0)
        normals.setdefault(c.link, []).append(n)
        a = n @ hand.point_jacobian(q, c.link, c.point)
        if np.linalg.norm(a[free]) > MOVES:
            retreating.add(c.link)
        else:
            staying.add(c.link)
    staying -= retreating            # a link with one movable contact row retreats
    record = {"joints": None, "wrist": [0.0, 0.0, 0.0], "retreat": 0.0, "clearance": None,
              "staying": sorted(staying), "path_checked": [0.0, *PATH], "reason": ""}
    at_grasp = checker.depths(cfg)
    contact_links = set(normals)
    along = lambda links: _unit(sum(sum(normals[lk]) for lk in links))   # noqa: E731  mean normal
    mean = sum(sum(v) for v in normals.values()) / sum(map(len, normals.values()))
    reasons, tried = {}, []

    def wrist_pose(direction):
        """The record of the wrist moved along ``direction`` (None when it fails or was tried)."""
        if direction is None or any(np.allclose(direction, u, atol=1e-9) for u in tried):
            return None
        tried.append(direction)
        q1, t, r, clearance, reason, _ = _tries(checker, cfg, contact_links, free, direction, at_grasp)
        if reason:
            reasons["wrist"] = reason
            return None
        return found_pose(q1, t, r, clearance, [])

    def found_pose(q1, t, r, clearance, stay) -> dict:
        return {**record, "joints": dict(zip(hand.joint_names, q1.tolist())), "wrist": t.tolist(),
                "retreat": r, "clearance": float(clearance), "staying": stay}

    if staying and (found := wrist_pose(along(staying))):
        return found
    short = []
    if retreating:
        q1, t, r, clearance, reason, short = _tries(checker, cfg, retreating, free, np.zeros(3), at_grasp,
                                                    want_short=True)
        if not reason:
            return found_pose(q1, t, r, clearance, sorted(staying))
        reasons["fingers"] = reason
    else:
        reasons["fingers"] = "no contact is one that the free joints move along its normal"
    for direction in [_unit(mean) if np.linalg.norm(mean) >= WRIST_MEAN_NORMAL else None,
                      *(along(links) for links in short)]:
        if found := wrist_pose(direction):
            return found
    said = reasons["fingers"]
    if "wrist" in reasons:
        said = f"{said}; with the wrist, {reasons['wrist']}"
    return {**record, "reason": said}


def _unit(v: np.ndarray) -> np.ndarray | None:
    n = np.linalg.norm(v)
    return v / n if n > 1e-9 else None


def _tries(checker: PregraspChecker, cfg, links: set[str], free: np.ndarray, direction: np.ndarray,
           at_grasp: dict, want_short: bool = False):
    """(joints [rad], wrist [m], retreat [m], clearance [m], "", short) of the first retreat of
    :data:`RETREAT`, halved :data:`TRIES` − 1 times, at which ``links`` open and the pose passes
    (:func:`_checked`), the wrist moved by retreat × ``direction`` (a unit vector, or zeros);
    (None, None, 0, None, why the last failed, short) when none does. ``short`` (with
    ``want_short``, else empty): per failed retreat, the ``links`` its opening left nearer than
    retreat/2 to the payloads (empty sets left out): the wrist may take those back."""
    reason, short = "", []
    inst = cfg.instance
    for k in range(TRIES):
        r = RETREAT / 2 ** k
        wrist = r * direction
        for apart in (False, True):      # links pushed apart only when they collided without it
            q1 = _opened(checker, cfg, links, r, free, apart, wrist)
            reason, clearance = _checked(checker, cfg, q1, wrist, links, r, at_grasp)
            if not reason.startswith(("self-collision", "collision")):
                break
        if not reason:
            return q1, wrist, r, clearance, "", short
        if want_short:
            opened = WristConfiguration(inst, q1, cfg.poses, wrist)
            near = {d.link for d in checker.finder.distances(opened) if d.link in links and d.distance < r / 2}
            short += [near] if near else []
        reason = f"at a {r * 1e3:g} mm retreat: {reason}"
    return None, None, 0.0, None, reason, short


def _checked(checker: PregraspChecker, cfg, q1: np.ndarray, wrist: np.ndarray, links: set[str], r: float,
             at_grasp: dict) -> tuple[str, float]:
    """(what fails or "", the clearance [m] of ``links``) of the pregrasp joints ``q1`` [rad]
    with the wrist moved by ``wrist`` [m], and of the :data:`PATH` points from there to the
    grasp, joints and wrist on straight lines (:meth:`PregraspChecker.fault`)."""
    inst, q = cfg.instance, np.asarray(cfg.q, float)
    reason, clearance = checker.fault(WristConfiguration(inst, q1, cfg.poses, wrist), links, r / 2, at_grasp)
    for t in PATH:
        if reason:
            break
        at = WristConfiguration(inst, q1 + t * (q - q1), cfg.poses, (1 - t) * wrist)
        reason, _ = checker.fault(at, links, None, at_grasp)
        reason = reason and f"{reason}, {t:.3g} of the way to the grasp"
    return reason, clearance


def _apart_rows(checker: PregraspChecker, cq, b: list) -> list[np.ndarray]:
    """Rows of the hand's link pairs (the self-collision sets' pairs) and link–obstacle pairs
    nearer than :data:`SELF_CLEARANCE` at configuration ``cq``, their targets (clearance − d)
    appended to ``b``: nᵀ(J_b(p_b) − J_a(p_a)) for links a, b, −nᵀJ_a(p_a) for link a and an
    obstacle, p coal's witness points, n its normal from the first to the second."""
    hand = cq.instance.hand
    rows = []
    placed = [s.pairs.place(cq.data) for s in checker.self_sets]
    placed += [s.pairs.place(cq.data, [cq.obstacle_placement(s.k)]) for s in checker.obstacles]
    for pairs in placed:
        for (ga, gb), res in zip(pairs.pairs, pairs.distances()):
            if res.min_distance >= SELF_CLEARANCE:
                continue
            a = -hand.point_jacobian(cq.q, hand.link_of_geometry(ga), res.getNearestPoint1())
            if not isinstance(gb, tuple):               # another link, not an obstacle
                a = a + hand.point_jacobian(cq.q, hand.link_of_geometry(gb), res.getNearestPoint2())
            a = np.asarray(res.normal, float) @ a
            if np.linalg.norm(a) > MOVES:
                rows.append(a)
                b.append(SELF_CLEARANCE - res.min_distance)
    return rows


def _opened(checker: PregraspChecker, cfg, links: set[str], r: float, free: np.ndarray,
            apart: bool = False, wrist: np.ndarray = np.zeros(3)) -> np.ndarray:
    """Joints [rad] with each of ``links`` about ``r`` [m] from the payloads (the hand root
    moved by ``wrist`` [m], :class:`WristConfiguration`), no other link
    inside one and, with ``apart``, no two links and no link and obstacle nearer than
    :data:`SELF_CLEARANCE` (:func:`_apart_rows`):
    Gauss–Newton steps on the exact distances d (least-norm Δq over the ``free`` joints (mask,
    shape=(nq,)) with nᵀJΔq = r − d for each of ``links`` nearer than r and = −d for any other
    link with d < 0, J the Jacobian of its witness point, n the payload's outward normal there),
    clipped to the limits (a joint a step drives past its limit stays at it, and the next steps
    move the others), at most :data:`STEPS` of them."""
    inst, hand = cfg.instance, cfg.instance.hand
    q = np.asarray(cfg.q, float).copy()
    free = free.copy()
    for _ in range(STEPS):
        cq = WristConfiguration(inst, q, cfg.poses, wrist)
        rows, b = [], []
        for d in checker.finder.distances(cq):
            goal = r if d.link in links else 0.0
            if d.distance < goal * (1 - 1e-3):
                a = d.normal @ hand.point_jacobian(q, d.link, d.hand_point)
                if np.linalg.norm(a) > MOVES:
                    rows.append(a)
                    b.append(goal - d.distance)
        if apart:
            rows += _apart_rows(checker, cq, b)
        if not rows or not free.any():
            break
        dq = np.zeros(len(q))
        dq[free] = np.linalg.lstsq(np.array(rows)[:, free], np.array(b), rcond=None)[0]
        step = q + dq
        free &= (step >= hand.lower) & (step <= hand.upper)
        q = np.clip(step, hand.lower, hand.upper)
    return q

def reason_kind(reason: str) -> str:
    """The kind of a record's ``reason`` ("" when a pose passed): short of the retreat, deeper
    than at the grasp, self-collision, obstacle collision, no contact to retreat."""
    if not reason:
        return ""
    reason = reason.split("; with the wrist,")[0]
    for words, kind in (("retreating contact link only", "short"), (" deep in ", "deeper"),
                        ("self-collision", "self-collision"), ("collision", "obstacle"),
                        ("no contact is one", "none retreats")):
        if words in reason:
            return kind
    return "other"


def main(argv=None) -> int:
    """Per grasp file, and over all: for how many verified grasps the pregrasp is found,
    computed again from the file's joints and contacts (its instance loaded by name), at which
    retreat, how many with a wrist move, why not for the others (:func:`reason_kind`), and the median time a grasp."""
    from ..cli.parser import doc_summary, one_line_errors, OneLineParser

    p = OneLineParser(prog="python -m cxopt.sim.pregrasp", description=doc_summary(main.__doc__))
    p.add_argument("files", nargs="+")
    p.add_argument("--instances", metavar="DIR", help="look for <instance>.toml here first (e.g. the YCB "
                                                       "instances in the cxopt cache)")
    args = p.parse_args(argv)
    return one_line_errors(p.prog, lambda: _report(args.files, args.instances))


def _report(files: list[str], instances: str | None) -> int:
    """:func:`main`'s lines for ``files``, instances looked up in the folder ``instances`` first."""
    total = {"grasps": 0, "found": 0, "wrist": 0, "retreats": Counter(), "reasons": Counter()}

    def tally(d: dict) -> str:
        retreats = ", ".join(f"{n} at {r * 1e3:g} mm" for r, n in sorted(d["retreats"].items(), reverse=True))
        reasons = ", ".join(f"{n} {k}" for k, n in d["reasons"].most_common())
        wrist = f"; {d['wrist']} with a wrist move" if d["wrist"] else ""
        return (f"pregrasp for {d['found']} of {d['grasps']} verified grasps ({retreats or 'none'}{wrist})"
                + (f"; without: {reasons}" if reasons else ""))

    for f in files:
        grasps = [g for g in read_grasps(f) if g.verified]
        if not grasps:
            print(f"{f}: no verified grasp")
            continue
        name = grasps[0].instance
        local = Path(instances) / f"{name}.toml" if instances else None
        inst = load_instance(local if local is not None and local.is_file() else name)
        checker, times = PregraspChecker(inst), []
        mine = {"grasps": len(grasps), "found": 0, "wrist": 0, "retreats": Counter(), "reasons": Counter()}
        for g in grasps:
            cfg = Configuration.of_grasp(inst, g)
            t0 = time.perf_counter()
            rec = pregrasp_record(cfg, g.contacts, checker)
            times.append(time.perf_counter() - t0)
            if rec.get("joints") is not None:
                mine["found"] += 1
                mine["wrist"] += bool(np.any(rec["wrist"]))
                mine["retreats"][rec["retreat"]] += 1
            else:
                mine["reasons"][reason_kind(rec.get("reason", ""))] += 1
        for k in total:
            total[k] += mine[k]
        print(f"{f}: {tally(mine)}; median {1e3 * np.median(times):.1f} ms a grasp ({sum(times):.2f} s in all)")
    if len(files) > 1:
        print(f"all: {tally(total)}")
    return 0

if __name__ == "__main__":
    sys.exit(main())
