"""The hold test's squeeze (cxopt.sim.squeeze): internal forces in balance, and the joint offsets
that press the contacts ``depth`` into the payload (no MuJoCo needed)."""

from __future__ import annotations

import numpy as np
import pytest

from cxopt.quality.loads import grasp_matrix
from cxopt.sim.squeeze import (
    INTERNAL_F_MIN,
    balanced_delta,
    internal_forces,
    normals_delta,
    squeeze_targets,
)


def _ball(dirs, r=0.03):
    """Points on a ball of radius r at the origin and their outward normals."""
    n = np.asarray(dirs, float)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return r * n, n


def test_internal_forces_put_no_wrench_on_the_payload():
    pts, nrm = _ball([[1, 0, 0], [-1, 0.2, 0], [0, 1, 0.3], [0.1, -1, -0.2]])
    mu = 0.5
    f = internal_forces(pts, nrm, mu, np.zeros(3))
    assert f is not None and f.shape == (4, 3)
    np.testing.assert_allclose(grasp_matrix(pts, np.zeros(3)) @ f.reshape(-1), 0.0, atol=1e-6)
    fn = np.einsum("ij,ij->i", f, -nrm)                       # pressing into the payload
    assert np.all(fn >= INTERNAL_F_MIN - 1e-6)
    ft = np.linalg.norm(f + fn[:, None] * nrm, axis=1)        # tangential part
    assert np.all(ft <= mu * fn + 1e-6)


def test_no_internal_forces_without_an_opposing_contact():
    assert internal_forces(*_ball([[1, 0, 0]]), 0.5, np.zeros(3)) is None
    assert internal_forces(*_ball([[1, 0, 0], [1, 0.1, 0]]), 0.5, np.zeros(3)) is None   # one side only


def _jacobians(n_contacts, n_joints, rng):
    return [rng.normal(size=(3, n_joints)) * 0.05 for _ in range(n_contacts)]


def test_balanced_squeeze_presses_depth_on_average_along_the_internal_forces():
    rng = np.random.default_rng(0)
    pts, nrm = _ball([[1, 0, 0], [-1, 0.2, 0], [0, 1, 0.3], [0.1, -1, -0.2]])
    f = internal_forces(pts, nrm, 0.5, np.zeros(3))
    Js = _jacobians(4, 16, rng)
    dq = balanced_delta(Js, list(nrm), f, 0.003)
    push = [-n @ (J @ dq) for J, n in zip(Js, nrm)]
    assert np.mean(push) == pytest.approx(0.003)
    tau = sum(J.T @ fi for J, fi in zip(Js, f))             # Δq = s·Jᵀf, s > 0: servo torque ∝ Jᵀf
    s = (dq @ tau) / (tau @ tau)
    assert s > 0 and np.allclose(dq, s * tau)


def test_normals_squeeze_moves_every_contact_depth_inward():
    rng = np.random.default_rng(1)
    _, nrm = _ball([[1, 0, 0], [-1, 0.2, 0], [0, 1, 0.3]])
    Js = _jacobians(3, 16, rng)                               # 9 rows, 16 joints: J⁺ is exact
    dq = normals_delta(Js, list(nrm), 0.003)
    for J, n in zip(Js, nrm):
        np.testing.assert_allclose(J @ dq, -n * 0.003, atol=1e-6)


def test_squeeze_targets_fall_back_to_normals_per_payload():
    rng = np.random.default_rng(2)
    pts, nrm = _ball([[1, 0, 0], [-1, 0.2, 0], [0, 1, 0.3], [0.1, -1, -0.2]])
    held = {"jacobians": _jacobians(4, 16, rng), "normals": list(nrm), "points": list(pts),
            "center": np.zeros(3), "mu": 0.5, "n_edges": 8}
    one_side = {"jacobians": _jacobians(2, 16, rng), "normals": [nrm[0], nrm[0]], "points": [pts[0], pts[0]],
                "center": np.zeros(3), "mu": 0.5, "n_edges": 8}
    sq = squeeze_targets("balanced", [held], 0.003, 16)
    assert sq.kind == "balanced" and sq.delta.shape == (16,)
    assert sq.forces[0].shape == (4, 3) and sq.scales[0] > 0
    np.testing.assert_allclose(sq.delta, sq.scales[0] * sum(J.T @ f for J, f in zip(held["jacobians"], sq.forces[0])))
    assert squeeze_targets("balanced", [one_side], 0.003, 16).kind == "normals"
    mixed = squeeze_targets("balanced", [held, one_side], 0.003, 16)
    assert mixed.kind == "balanced+normals" and mixed.forces[1] is None and mixed.scales[1] is None
    sq = squeeze_targets("normals", [held], 0.003, 16)
    assert sq.kind == "normals" and sq.forces == [None]
    np.testing.assert_allclose(sq.delta, normals_delta(held["jacobians"], held["normals"], 0.003))
    empty = {**held, "jacobians": [], "normals": [], "points": []}
    sq = squeeze_targets("balanced", [empty], 0.003, 16)
    assert sq.kind == "none" and np.all(sq.delta == 0) and sq.delta.shape == (16,)
    with pytest.raises(ValueError, match="squeeze"):
        squeeze_targets("sideways", [held], 0.003, 16)
