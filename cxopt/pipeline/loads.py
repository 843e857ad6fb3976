"""Contact loads of a verified grasp (the paper's post-processing step), with proxsuite.

For each payload: the least-squared contact forces that hold its weight m·g with gravity along
each of ±x, ±y, ±z of the hand frame (the hand's orientation in the world is not part of the
problem), and whether each of the 12 ±unit test wrenches can be resisted, inside the linearised
friction cones with a minimum normal force ``F_MIN`` [N].
"""

from __future__ import annotations

import numpy as np

from ..quality.loads import gravity_wrench, resist_test_wrenches, solve_loads

F_MIN = 0.1        # [N] minimum normal force per contact
GRAVITY = 9.81     # [m/s²]
AXES = {"+x": (1, 0, 0), "-x": (-1, 0, 0), "+y": (0, 1, 0), "-y": (0, -1, 0), "+z": (0, 0, 1), "-z": (0, 0, -1)}


def grasp_loads(instance, cfg, contacts, *, force_closure: bool = False) -> dict:
    """Loads per payload: ``{"<payload>": {"weight": {axis: {...}}, "test_wrenches": {name: bool}}}``.

    ``contacts`` are :class:`~cxopt.sets.contacts.LinkDistance` of the grasp; forces [N] per
    contact link, in the hand root frame. ``force_closure``: every payload's ``contacts`` are
    known to be in force closure with the instance's cones (exact 6-D Q1 > 0). Then every wrench
    can be resisted (a particular solution plus a large enough interior internal force meets
    the minimum normal force), so the HiGHS feasibility pre-check of each QP is skipped; ProxQP's
    own result still decides ``feasible``.
    """
    out = {}
    for j, p in enumerate(instance.payloads):
        mine = [d for d in contacts if d.payload == j]
        if not mine:
            out[p.name] = {"contacts": [], "weight": {}, "test_wrenches": {}}
            continue
        pts = np.array([d.point for d in mine])
        nrm = -np.array([d.normal for d in mine])       # forces push into the payload
        center = np.asarray(cfg.payload_placement(j).translation)
        weight = {}
        for axis, g in AXES.items():
            res = solve_loads(pts, nrm, instance.friction, center,
                              gravity_wrench(p.mass, GRAVITY * np.array(g, float)),
                              n_edges=instance.friction_edges, f_min=F_MIN, lp_check=not force_closure)
            weight[f"gravity {axis}"] = {"feasible": res.feasible, "status": res.status,
                                         "forces": res.forces.tolist() if res.feasible else None}
        L = instance.torque_scale if instance.torque_scale is not None else p.shape.bounding_radius
        tests = resist_test_wrenches(pts, nrm, instance.friction, center, n_edges=instance.friction_edges,
                                     f_min=F_MIN, torque_scale=L, lp_check=not force_closure)
        out[p.name] = {"contacts": [d.link for d in mine], "f_min": F_MIN, "weight": weight,
                       "test_wrenches": {k: v.feasible for k, v in tests.items()}}
    return out
