"""The gradient of a distance between two hand links, from the joints' twists.

A row of a self-collision block is a function of where two links a and b are. Moving the hand's
joints moves each link rigidly: joint J (with q index i) moves every point p of a link it
supports as d(p)/dq_i = v_J + ω_J × p (:meth:`~cxopt.hand.kinematics.CasadiKinematics.joint_twists`).
A distance d(points of a, points of b) with world gradients n_k at its points then has

    ∂d/∂q_i = Σ_{J of a} (v_J·N + ω_J·M_a) − Σ_{J of b} (v_J·N + ω_J·M_b),

the twist of each joint against the distance's *wrench*: N = Σ_k n_k (the force) and M_a =
Σ_k p_k^a × n_k, M_b = Σ_k p_k^b × n_k (its moments about the root origin at a's and b's points;
a soft minimum weights its terms). A joint moving both links moves them together and drops out.
Written this way the rows' Jacobian costs a few operations a term and a few a joint, where
CasADi's reverse sweep of each row walks the two fingers' kinematics again: the Allegro's 109
self-collision rows with their Jacobian took 204 k CasADi instructions by reverse sweeps, 147 k
by twists (the box distance's gradient written out too; ``formulations/adequate_geometry.md``).
"""

from __future__ import annotations

import casadi as ca


def pair_gradient(sym, a: str, b: str, N, M_a, M_b):
    """∂d/∂x, shape=(1, n) (per unit of the configuration variables ``sym.x``), of a distance
    between links ``a`` and ``b`` with wrench N shape=(3, 1), moments M_a, M_b shape=(3, 1)
    (the module docstring); None if a continuous (RUB) joint moves either link."""
    ta, tb = sym.joint_twists(a), sym.joint_twists(b)
    if ta is None or tb is None:
        return None
    dq = [ca.SX(1, 1)] * sym.q.numel()     # structurally empty: no entry where no joint acts
    for own, other, M, sign in ((ta, tb, M_a, 1.0), (tb, ta, M_b, -1.0)):
        for j, (i, v, w) in own.items():
            if j not in other:
                dq[i] = dq[i] + sign * (ca.dot(v, N) + ca.dot(w, M))
    return ca.mtimes(ca.horzcat(*dq), sym.q_jacobian)


def wrench(points, normals, weights):
    """(N, M) shape=(3, 1) each: Σ_k w_k n_k and Σ_k w_k p_k × n_k of points and normals
    shape=(3, k) [m], weights shape=(k, 1)."""
    return ca.mtimes(normals, weights), ca.mtimes(ca.cross(points, normals), weights)
