"""Contact loads of a verified grasp (the paper's post-processing step), with proxsuite.

For each payload: the least-squared contact forces that hold its weight m·g with gravity along
each of ±x, ±y, ±z of the hand frame (the hand's orientation in the world is not part of the
problem), and whether each of the 12 ±unit test wrenches can be resisted, inside the linearised
friction cones with a minimum normal force ``F_MIN`` [N].

Contacts of one payload at the same point (within the instance's contact tolerance, normals
within ``MERGE_ANGLE``: two phalanges touching the payload at their joint) are one contact
point to the loads: solved as one contact at their mean point, its force shared equally by
their links. Kept apart, their sub-millimetre lever arm "resists" torques about the line
through the other contacts with forces of 10³ N.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..quality.loads import gravity_wrench, resist_test_wrenches, solve_loads

F_MIN = 0.1        # [N] minimum normal force per contact
GRAVITY = 9.81     # [m/s²]
MERGE_ANGLE = np.radians(10.0)   # [rad] normals of contacts merged into one point, at most apart
AXES = {"+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0), "-y": (0, -1, 0), "+z": (0, 0, 1), "-z": (0, 0, -1)}


def grasp_loads(instance, cfg, contacts, *, force_closure: bool = False) -> dict:
    """Loads per payload: ``{"<payload>": {"contacts", "f_min", "weight": {axis: {...}}, "test_wrenches":
    {name: bool}, "merged"}}``.

    ``contacts``: the grasp's :class:`~cxopt.grasp.Contact` records (link, payload name, point
    [m], outward normal); forces [N] per contact link, in the hand root frame. ``force_closure``: every payload's ``contacts`` are
    known to be in force closure with the instance's cones (exact 6-D Q1 > 0). Then every wrench
    can be resisted (a particular solution plus a large enough interior internal force meets
    the minimum normal force), so the HiGHS feasibility pre-check of each QP is skipped (unless
    contacts were merged); ProxQP's own result still decides ``feasible``. ``merged``: the
    groups of links solved as one contact point (module doc).
    """
    bad = next((c for c in contacts if not all(hasattr(c, a) for a in ("link", "object", "point", "normal"))), None)
    if bad is not None:
        raise InputError(None, "contacts", f"{bad!r}: give the grasp's Contact records (cxopt.grasp.Contact: "
                                           "link, object, point, normal)")
    out = {}
    tol = instance.thresholds.contact_tolerance
    for j, p in enumerate(instance.payloads):
        mine = [c for c in contacts if c.object == p.name]
        if not mine:
            out[p.name] = {"contacts": [], "weight": {}, "test_wrenches": {}, "merged": []}
            continue
        groups = contact_points(np.array([d.point for d in mine]), np.array([d.normal for d in mine]), tol)
        pts = np.array([np.mean([mine[i].point for i in g], axis=0) for g in groups])
        nrm = np.array([np.sum([mine[i].normal for i in g], axis=0) for g in groups])
        nrm = -nrm / np.linalg.norm(nrm, axis=1, keepdims=True)   # forces push into the payload
        closure = force_closure and len(groups) == len(mine)

        def per_link(forces):
            f = np.zeros((len(mine), 3))
            for g, fg in zip(groups, forces):
                f[g] = fg / len(g)
            return f.tolist()

        center = cfg.payload_center(j)
        weight = {}
        for axis, g in AXES.items():
            res = solve_loads(pts, nrm, instance.friction, center,
                              gravity_wrench(p.mass, GRAVITY * np.array(g, float)),
                              n_edges=instance.friction_edges, f_min=F_MIN, lp_check=not closure)
            weight[f"gravity {axis}"] = {"feasible": res.feasible, "status": res.status,
                                         "forces": per_link(res.forces) if res.feasible else None}
        L = instance.torque_length(p)
        tests = resist_test_wrenches(pts, nrm, instance.friction, center, n_edges=instance.friction_edges,
                                     f_min=F_MIN, torque_scale=L, lp_check=not closure)
        out[p.name] = {"contacts": [d.link for d in mine], "f_min": F_MIN, "weight": weight,
                       "test_wrenches": {k: v.feasible for k, v in tests.items()},
                       "merged": [[mine[i].link for i in g] for g in groups if len(g) > 1]}
    return out


def contact_points(points, normals, tol: float) -> list[list[int]]:
    """Indices of ``points`` shape=(N, 3) [m] grouped into contact points: a contact joins the
    first group whose first point is within ``tol`` [m] and whose first normal (``normals``
    shape=(N, 3), unit) is within ``MERGE_ANGLE``; else it starts a group."""
    groups: list[list[int]] = []
    for i in range(len(points)):
        for g in groups:
            if np.linalg.norm(points[i] - points[g[0]]) <= tol and \
                    float(np.dot(normals[i], normals[g[0]])) >= np.cos(MERGE_ANGLE):
                g.append(i)
                break
        else:
            groups.append([i])
    return groups
