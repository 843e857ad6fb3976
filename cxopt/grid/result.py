"""Grid candidates as grasps in the ``cxopt.grasp/1`` format, verified on exact geometry.

Grid configurations sit on grid nodes, not on the payload's surface, so they usually penetrate
by more than the penetration tolerance: their ``verification.passed`` is then False, with the
penetration recorded (the paper's own caveat about its grid, sec. V).
"""

from __future__ import annotations

from ..cxspace import CXSpace
from ..grasp import Grasp, make_grasp
from ..sets.contacts import as_contacts
from ..sets.verify import Verifier
from ..sim.pregrasp import PregraspChecker, pregrasp_record
from .search import GridRun


def grid_grasps(run: GridRun, top: int | None = 10, total_time: float | None = None,
                pregrasps: bool = True) -> list[Grasp]:
    """The ``top`` best survivors (all if None) as verified :class:`Grasp` objects, best first;
    each verified one with its pregrasp pose (:mod:`cxopt.sim.pregrasp`) unless ``pregrasps`` is
    False (then ``pregrasp`` stays ``{}``: a study that reads only Q and the verification)."""
    inst = run.instance
    space = CXSpace(inst)
    verifier = Verifier(inst)
    checker = PregraspChecker(inst, verifier.finder, verifier.sets) if pregrasps else None
    order = run.order if top is None else run.order[:top]
    res = run.axes.counts
    out = []
    for rank, s_i in enumerate(order, start=1):
        cand = int(run.survivors[s_i])
        cfg = space.point(run.x_of(cand))
        ver = verifier.verify(cfg)
        contacts = as_contacts(inst, ver.contacts)
        out.append(make_grasp(
            cfg, contacts,
            quality={"measure": inst.quality_measure, "value": float(run.quality[s_i])},
            verification=ver.to_dict(),
            solver={"method": "grid", "resolution": res[0] if len(set(res)) == 1 else list(res),
                    "sets": run.sets_mode, "rank": rank, "candidate": cand,
                    "time": float(total_time if total_time is not None else sum(run.times.values()))}))
        if ver.passed and pregrasps:
            out[-1].pregrasp = pregrasp_record(cfg, contacts, checker)
    return out
