"""Small smooth CasADi building blocks: soft minimum and a norm smooth at zero."""

from __future__ import annotations

import casadi as ca


def softmin(values, tau: float):
    """Soft minimum of the entries of ``values`` (SX column) with temperature ``tau``.

    ``-tau·log Σ exp(-(v_k - m)/tau) + m`` with m = min v (the shift cancels analytically and
    only keeps the exponentials bounded). Lies in [min v − tau·log k, min v]: conservative for
    ``≥`` constraints. Returns (value, weights) with weights = softmax(−v/tau), Σ weights = 1.
    """
    v = ca.vec(values)
    if v.numel() == 1:
        return v[0], ca.SX.ones(1, 1) if isinstance(v, ca.SX) else ca.DM.ones(1, 1)
    m = ca.mmin(v)
    e = ca.exp(-(v - m) / tau)
    total = ca.sum1(e)
    return m - tau * ca.log(total), e / total


def safe_norm(v, eps: float = 1e-12):
    """sqrt(|v|² + eps²): the Euclidean norm, smooth at 0 (offset ≤ eps)."""
    return ca.sqrt(ca.sumsqr(v) + eps * eps)


def box_distance(p, half_extents):
    """The exact signed distance of an axis-aligned box (half extents h [m]) at a local point
    ``p`` (3, 1): ‖max(|p| − h, 0)‖ + min(max_i(|p_i| − h_i), 0). Piecewise smooth (C¹ outside
    the box, a kink on the medial axis inside), ~20 operations: the cheap form used for
    self-collision rows, whose curvature the Hessian omits anyway."""
    q = ca.fabs(p) - ca.DM(half_extents)
    outside = ca.sqrt(ca.sumsqr(ca.fmax(q, 0)) + 1e-18)
    return outside + ca.fmin(ca.mmax(q), 0)


def box_distance_gradient(p, half_extents):
    """(:func:`box_distance`, its gradient shape=(3, 1)) at a local point ``p`` (3, 1), the
    gradient written out (~25 operations where CasADi's AD of the max and min spends ~50 on
    their tie rules): sign(p) ⊙ (max(|p| − h, 0)/‖·‖ + e_i*·[inside]), i* the coordinate of
    the largest |p_i| − h_i (at a tie, inside the box on a medial plane, the mean of the tied
    faces' normals, as AD's rule gives).
    ``half_extents``: numbers or a symbol (3, 1)."""
    h = half_extents if isinstance(half_extents, (ca.SX, ca.MX)) else ca.DM(half_extents)
    q = ca.fabs(p) - h
    m = ca.fmax(q, 0)
    outside = ca.sqrt(ca.sumsqr(m) + 1e-18)
    top = ca.mmax(q)
    inside = ca.fmin(top, 0)
    tied = q >= top
    face = tied * ((top < 0) / ca.sum1(tied))
    return outside + inside, ca.sign(p) * (m * (1.0 / outside) + face)
