"""The squeeze pose of a grasp: the joint targets the physics hold test presses it with.

A grasp at exact contact held by position servos at its own joint values exerts no grip force:
every replay of it in physics (DexGraspBench / BODex's protocol: pregrasp, grasp, squeeze pose)
needs a squeeze. This is the hold test's (:mod:`cxopt.sim.squeeze`, the defaults of
:class:`~cxopt.sim.params.HoldParams`), computed here with Pinocchio from the grasp file's own
fields (joints, contacts, objects, friction, ``quality.friction_edges``), so it needs no MuJoCo
and gives the same targets as ``cxopt validate`` does (``tests/test_squeeze.py``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import HandError
from .params import HoldParams
from .squeeze import INTERNAL_F_MIN, squeeze_targets


def squeeze_record(hand, grasp, params: HoldParams = HoldParams()) -> dict:
    """The grasp file's ``squeeze`` record (README, "Grasp file format") for ``grasp`` on ``hand``
    (a :class:`~cxopt.hand.model.HandModel`):

    ``kind`` (balanced / normals / balanced+normals / none), ``depth`` [m] (the contacts' mean
    inward travel), ``joints``: the squeeze pose, every movable joint by name [rad], the grasp's
    joints plus Δq clipped to the joint limits (Δq = Σ_j s_j·J_jᵀf_j over the payloads);
    ``internal_forces``: per contact of the file's ``contacts`` (in their order) its internal
    force [N] in the hand root frame, applied on the payload (−f·normal ≥ ``f_min`` = 1 N),
    null where its payload was squeezed along the normals; ``scales``: per payload name its s_j
    [rad/(N·m)] (null there), so that a servo of gain kp presses a blocked finger with about
    kp·s_j·f. ``{}`` when a contact's point or normal is not finite or its normal is zero (a
    degenerate, unverified attempt).
    """
    pts = np.array([c.point for c in grasp.contacts], float).reshape(-1, 3)
    nrm = np.array([c.normal for c in grasp.contacts], float).reshape(-1, 3)
    if not (np.all(np.isfinite(pts)) and np.all(np.isfinite(nrm)) and np.all(np.linalg.norm(nrm, axis=1) > 0.5)):
        return {}                      # a degenerate attempt's contacts (a failed solve): no squeeze
    model = hand.model
    q = np.array([grasp.joints[j] for j in hand.joint_names], float)
    names = [o["name"] for o in grasp.objects]
    groups = [{"jacobians": [], "normals": [], "points": [], "index": [],
               "center": np.asarray(o["position"], float), "mu": float(grasp.friction),
               "n_edges": grasp.quality.get("friction_edges", 8)} for o in grasp.objects]
    for i, c in enumerate(grasp.contacts):
        if not model.existFrame(c.link, pin.BODY):
            raise HandError(hand.urdf_path, f"link {c.link}", "a contact's link is not a link of this URDF")
        g = groups[names.index(c.object)]
        n = np.asarray(c.normal, float)
        g["jacobians"].append(hand.point_jacobian(q, c.link, c.point))
        g["normals"].append(n / (np.linalg.norm(n) or 1.0))
        g["points"].append(np.asarray(c.point, float))
        g["index"].append(i)
    sq = squeeze_targets(params.squeeze, groups, params.squeeze_depth, model.nv)
    target = np.clip(q + sq.delta, hand.lower, hand.upper)
    forces: list = [None] * len(grasp.contacts)
    for g, f in zip(groups, sq.forces):
        for k, i in enumerate(g["index"]):
            forces[i] = None if f is None else f[k].tolist()
    return {"kind": sq.kind, "depth": params.squeeze_depth,
            "joints": dict(zip(hand.joint_names, target.tolist())),
            "internal_forces": forces, "f_min": INTERNAL_F_MIN, "scales": dict(zip(names, sq.scales))}
