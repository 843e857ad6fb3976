"""The squeeze of the hold test: joint targets that press a grasp's contacts into its payloads.

Two kinds (:attr:`~cxopt.sim.params.HoldParams.squeeze`), both driving the contact points
``squeeze_depth`` [m] into the payload along their inward normals on average (the targets'
offset Δq, mapped by the contact-point Jacobians J, has mean inward normal component
``squeeze_depth`` over the contacts the joints move, so not a palm contact's; a blocked finger
presses instead of moving):

- ``"balanced"``: along the grasp's internal forces. Per payload, f are the least-norm contact
  forces in the linearised friction cones with a minimum normal force that put *no* net wrench
  on it (:func:`~cxopt.quality.loads.solve_loads` with w_ext = 0, the cones of the grasp file's
  ``friction`` and ``friction_edges``), and Δq = s·Jᵀf. A position servo turns the offset into
  the torque kp·Δq, which a finger blocked at its contacts balances by pressing with forces ∝ f:
  a squeeze in equilibrium, so it does not push the payload away. A payload whose contacts have
  no such forces (e.g. Q1 = 0 with fewer than two contacts) gets the ``"normals"`` squeeze.
- ``"normals"``: each contact point moved ``squeeze_depth`` along its inward normal,
  Δq = J⁺(−n·depth). The forces this asks for need not balance (two fingers on one face and
  none opposite push the payload off).

``results/physics/README.md`` ("A balanced squeeze") says why, and how the two compare.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..quality.loads import solve_loads

SQUEEZE_KINDS = ("balanced", "normals")
INTERNAL_F_MIN = 1.0   # [N] minimum normal force of the internal forces (their scale is s's)


def internal_forces(points, normals, mu: float, center, n_edges: int = 8) -> np.ndarray | None:
    """Least-norm contact forces on a payload with zero net wrench, shape=(N, 3) [N], in the
    linearised friction cones with normal force ≥ :data:`INTERNAL_F_MIN`; None if there are none.

    Args:
        points: contact points shape=(N, 3) [m]; normals: payload *outward* unit normals
            shape=(N, 3) (as in a grasp file); mu: friction coefficient; center: torque
            reference shape=(3,) [m]; n_edges: edges of each linearised cone.
    """
    pts = np.asarray(points, float).reshape(-1, 3)
    if len(pts) < 2:
        return None
    inward = -np.asarray(normals, float).reshape(-1, 3)
    r = solve_loads(pts, inward, mu, np.asarray(center, float), np.zeros(6), n_edges=n_edges,
                    f_min=INTERNAL_F_MIN)
    return r.forces if r.feasible else None


def normals_delta(jacobians: list[np.ndarray], normals: list[np.ndarray], depth: float) -> np.ndarray:
    """Δq [rad] shape=(n,) moving every contact point ``depth`` [m] along its inward normal:
    J⁺(−n·depth), J the stacked point Jacobians shape=(3, n) (damped by 1e-6)."""
    J = np.vstack(jacobians)
    dx = np.concatenate([-np.asarray(n, float) * depth for n in normals])
    return J.T @ np.linalg.solve(J @ J.T + 1e-6 * np.eye(len(dx)), dx)


def _jtf(jacobians: list[np.ndarray], forces) -> np.ndarray:
    """Σ_i J_iᵀ f_i [N·m] shape=(n,)."""
    return sum(J.T @ f for J, f in zip(jacobians, forces))


def balanced_scale(jacobians: list[np.ndarray], normals: list[np.ndarray], forces: np.ndarray,
                   depth: float) -> float | None:
    """The scale s [rad/(N·m)] of :func:`balanced_delta` (Δq = s·Jᵀf), or None if Jᵀf moves the
    contacts outward or not at all."""
    tau = _jtf(jacobians, forces)
    moved = [(J, n) for J, n in zip(jacobians, normals) if np.any(J)]
    push = np.mean([-np.asarray(n, float) @ (J @ tau) for J, n in moved]) if moved else 0.0
    return depth / push if push > 1e-12 else None


def balanced_delta(jacobians: list[np.ndarray], normals: list[np.ndarray], forces: np.ndarray,
                   depth: float) -> np.ndarray | None:
    """Δq = s·Jᵀf [rad] shape=(n,) for one payload's contacts (Jacobians shape=(3, n), outward
    ``normals``, internal ``forces`` shape=(N, 3)), s such that the contact points' mean inward
    normal displacement J·Δq is ``depth`` [m] (the mean over contacts the joints move: not the
    palm's); None if Jᵀf moves them outward or not at all."""
    s = balanced_scale(jacobians, normals, forces, depth)
    return None if s is None else s * _jtf(jacobians, forces)


@dataclass
class Squeeze:
    """A squeeze: ``delta`` Δq [rad] shape=(n_joints,) (the grasp's, the sum of its payloads'),
    ``kind`` used (``"balanced"``, ``"normals"``, ``"balanced+normals"`` when some payloads fell
    back, ``"none"`` without contacts); per payload of the ``groups`` given, ``forces``: its
    internal forces shape=(N, 3) [N], in its contacts' order, the forces the fingers apply *on*
    the payload (inward normal component −f·n ≥ :data:`INTERNAL_F_MIN`), and ``scales``: its s
    [rad/(N·m)] (its Δq = s·Jᵀf); both None where it was squeezed along the normals."""

    delta: np.ndarray
    kind: str
    forces: list[np.ndarray | None]
    scales: list[float | None]


def squeeze_targets(kind: str, groups: list[dict], depth: float, n_joints: int) -> Squeeze:
    """The squeeze of ``kind`` (module doc) pressing ``depth`` [m] on average.

    ``groups``: one dict per payload with its contacts' ``jacobians`` (each shape=(3, n)),
    outward ``normals``, ``points`` [m], and the payload's ``center`` [m], ``mu`` and
    ``n_edges``. A payload's Δq is its own, with its own scale (its contacts travel ``depth`` on
    average under it alone); the grasp's is their sum.
    """
    if kind not in SQUEEZE_KINDS:
        raise ValueError(f"squeeze must be one of {SQUEEZE_KINDS}, got {kind!r}")
    forces: list[np.ndarray | None] = [None] * len(groups)
    scales: list[float | None] = [None] * len(groups)
    live = [i for i, g in enumerate(groups) if g["jacobians"]]
    if not live:
        return Squeeze(np.zeros(n_joints), "none", forces, scales)
    if kind == "normals":      # every contact at once, as the hold test did before the balanced kind
        return Squeeze(normals_delta([J for i in live for J in groups[i]["jacobians"]],
                                     [n for i in live for n in groups[i]["normals"]], depth), "normals",
                       forces, scales)
    total, used = 0.0, set()
    for i in live:
        g = groups[i]
        f = internal_forces(g["points"], g["normals"], g["mu"], g["center"], g["n_edges"])
        s = None if f is None else balanced_scale(g["jacobians"], g["normals"], f, depth)
        if s is None:
            total = total + normals_delta(g["jacobians"], g["normals"], depth)
        else:
            forces[i], scales[i] = f, s
            total = total + s * _jtf(g["jacobians"], f)
        used.add("normals" if s is None else "balanced")
    return Squeeze(total, "+".join(k for k in SQUEEZE_KINDS if k in used), forces, scales)
