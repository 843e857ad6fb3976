"""Ferrari–Canny Q1: analytic values, degenerate cases, invariances, independent cross-checks."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, QhullError
from scipy.spatial.transform import Rotation

from cxopt.errors import InputError
from cxopt.quality import (
    QualitySpec,
    friction_cone_edges,
    friction_cone_facets,
    primitive_wrenches,
    q1,
    q1_batch,
    q1_of_wrenches,
    q1_upper_bound,
    tangent_basis,
    unit_directions,
)

# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------


def random_grasp(rng, n_contacts, radius=0.05, noise=0.3):
    """Contacts on a sphere of ``radius`` about a random centre; inward normals tilted by noise."""
    c = rng.normal(size=3) * 0.1
    d = rng.normal(size=(n_contacts, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    p = c + radius * d
    n = -d + noise * rng.normal(size=(n_contacts, 3))
    n /= np.linalg.norm(n, axis=1)[:, None]
    return p, n, c


def brute_force_q1(W, tol=1e-9):
    """Q1 by enumerating every d-subset of the points as a candidate facet (no qhull).

    For a non-singular subset S, the hyperplane through it is {x : u.x = 1}. It is a facet with the
    origin inside if every point has u.w <= 1; the origin is outside if some such hyperplane has
    every point on the far side (u.w >= 1). Returns (Q1, unit outward normal of the closest facet).
    """
    K, d = W.shape
    best, best_u = math.inf, None
    for S in itertools.combinations(range(K), d):
        A = W[list(S)]
        if np.linalg.cond(A) > 1e10:
            continue
        u = np.linalg.solve(A, np.ones(d))
        s = W @ u
        if np.all(s >= 1 - tol):
            return 0.0, None  # separating hyperplane: origin not inside
        if np.all(s <= 1 + tol):
            dist = 1.0 / np.linalg.norm(u)
            if dist < best:
                best, best_u = dist, u * dist
    return (best, best_u) if best_u is not None else (0.0, None)


def gauge(W, u):
    """LP: min sum(lambda) s.t. W^T lambda = u, lambda >= 0 (the gauge of conv(W) at u)."""
    r = linprog(np.ones(len(W)), A_eq=W.T, b_eq=u, bounds=(0, None), method="highs")
    assert r.status == 0, r.message
    return r.fun


def rigid(rng):
    return Rotation.random(random_state=rng).as_matrix(), rng.normal(size=3)


# --------------------------------------------------------------------------------------------
# analytic and degenerate cases
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("m", [3, 4, 5, 6, 8, 12])
@pytest.mark.parametrize("mu", [0.1, 0.5, 1.2, 3.0])
def test_two_antipodal_contacts_forces_only_analytic(m, mu):
    # Two opposite contacts: the 2m primitive forces are two aligned regular m-gons of
    # circumradius mu at heights +-1 along the contact line, whose hull is a prism: top/bottom at
    # distance 1, m sides at the inradius mu cos(pi/m).
    rng = np.random.default_rng(m * 100 + int(mu * 10))
    e = rng.normal(size=3)
    e /= np.linalg.norm(e)
    c = rng.normal(size=3)
    r = 0.04
    p = np.array([c + r * e, c - r * e])
    n = np.array([-e, e])
    expected = min(1.0, mu * math.cos(math.pi / m))
    assert q1(p, n, mu, c, n_edges=m, forces_only=True) == pytest.approx(expected, rel=1e-9)
    # prism check: the two polygons are aligned (same tangential vertex set)
    edges = friction_cone_edges(p, n, mu, c, n_edges=m)
    tang = edges - (edges @ e)[..., None] * e
    d = np.linalg.norm(tang[0][:, None, :] - tang[1][None, :, :], axis=2)
    assert np.allclose(d.min(axis=1), 0.0, atol=1e-12)
    # with torques the hull is flat (no torque about the contact line): not force closure
    assert q1(p, n, mu, c, n_edges=m) == 0.0


def test_zero_and_one_contact_give_zero():
    c = np.zeros(3)
    assert q1(np.zeros((0, 3)), np.zeros((0, 3)), 0.5, c) == 0.0
    assert q1([], [], 0.5, c, forces_only=True) == 0.0
    p = np.array([[0.05, 0.0, 0.0]])
    n = np.array([[-1.0, 0.0, 0.0]])
    for mu in (0.0, 0.5, 10.0):
        assert q1(p, n, mu, c) == 0.0
        assert q1(p, n, mu, c, forces_only=True) == 0.0


def test_all_normals_one_way_give_zero():
    rng = np.random.default_rng(1)
    p = rng.normal(size=(5, 3)) * 0.05
    n = np.tile([0.0, 0.0, 1.0], (5, 1))
    for mu in (0.3, 1.0, 5.0):
        assert q1(p, n, mu, np.zeros(3)) == 0.0
        assert q1(p, n, mu, np.zeros(3), forces_only=True) == 0.0


@pytest.mark.parametrize(
    "points,normals",
    [
        ([[0.05, 0, 0], [-0.05, 0, 0]], [[-1, 0, 0], [1, 0, 0]]),  # mu = 0: two collinear forces
        ([[0.05, 0, 0], [-0.05, 0, 0], [0, 0.05, 0]], [[-1, 0, 0], [1, 0, 0], [0, -1, 0]]),
    ],
)
def test_degenerate_hulls_give_zero(points, normals):
    assert q1(points, normals, 0.0, np.zeros(3)) == 0.0
    assert q1(points, normals, 0.0, np.zeros(3), forces_only=True) == 0.0


def test_force_closure_grasp_positive():
    # regular tetrahedron of contacts on a sphere, normals to the centre
    d = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], dtype=float) / math.sqrt(3)
    p, n = 0.05 * d, -d
    assert q1(p, n, 0.5, np.zeros(3), torque_scale=0.05) > 0.0
    assert q1(p, n, 0.5, np.zeros(3), forces_only=True) > 0.0


# --------------------------------------------------------------------------------------------
# invariances (hypothesis)
# --------------------------------------------------------------------------------------------

seeds = st.integers(0, 2**32 - 1)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=seeds, n_contacts=st.integers(2, 5), mu=st.floats(0.2, 1.5), forces_only=st.booleans(),
       L=st.sampled_from([None, 0.05]))
def test_rigid_motion_invariance(seed, n_contacts, mu, forces_only, L):
    rng = np.random.default_rng(seed)
    p, n, c = random_grasp(rng, n_contacts)
    R, t = rigid(rng)
    a = q1(p, n, mu, c, torque_scale=L, forces_only=forces_only)
    b = q1(p @ R.T + t, n @ R.T, mu, R @ c + t, torque_scale=L, forces_only=forces_only)
    assert b == pytest.approx(a, rel=1e-7, abs=1e-10)


def test_rigid_motion_invariance_sphere_grasp():
    # normals through the centre (p_i - c has no tangential part): t1 comes from the centroid
    rng = np.random.default_rng(7)
    d = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]) + 0.3 * rng.normal(size=(4, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    p, n, c = 0.05 * d, -d, np.zeros(3)
    a = q1(p, n, 0.8, c, torque_scale=0.05)
    assert a > 0
    for _ in range(5):
        R, t = rigid(rng)
        b = q1(p @ R.T + t, n @ R.T, 0.8, R @ c + t, torque_scale=0.05)
        assert b == pytest.approx(a, rel=1e-9)


def test_symmetric_grasp_within_linearisation_bounds():
    # Regular tetrahedron: centre, contact and centroid collinear, so t1 falls back to a world
    # axis and Q1 may change under rotation, but only within the linearisation bounds
    # Q1_circ(mu cos(pi/m)) <= Q1_m <= Q1_circ(mu), bracketed here with 24-gon cones.
    d = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], dtype=float) / math.sqrt(3)
    p, n, c = 0.05 * d, -d, np.zeros(3)
    mu, m = 0.4, 8
    lo = q1(p, n, mu * math.cos(math.pi / m), c, n_edges=24, torque_scale=0.05)
    hi = q1(p, n, mu / math.cos(math.pi / 24), c, n_edges=24, torque_scale=0.05)
    rng = np.random.default_rng(7)
    for _ in range(10):
        R, t = rigid(rng)
        b = q1(p @ R.T + t, n @ R.T, mu, R @ c + t, n_edges=m, torque_scale=0.05)
        assert lo - 1e-12 <= b <= hi + 1e-12


@settings(max_examples=30, deadline=None)
@given(seed=seeds, n_contacts=st.integers(2, 5), forces_only=st.booleans())
def test_permutation_invariance(seed, n_contacts, forces_only):
    rng = np.random.default_rng(seed)
    p, n, c = random_grasp(rng, n_contacts)
    perm = rng.permutation(n_contacts)
    a = q1(p, n, 0.6, c, forces_only=forces_only)
    b = q1(p[perm], n[perm], 0.6, c, forces_only=forces_only)
    assert b == pytest.approx(a, rel=1e-9, abs=1e-12)


@settings(max_examples=30, deadline=None)
@given(seed=seeds, n_contacts=st.integers(2, 5), mu=st.floats(0.1, 1.0), k=st.floats(1.0, 3.0))
def test_monotone_in_mu(seed, n_contacts, mu, k):
    # the m-gon of radius mu is inside the m-gon of radius k*mu (same basis): W(mu) in conv W(k mu)
    rng = np.random.default_rng(seed)
    p, n, c = random_grasp(rng, n_contacts)
    assert q1(p, n, k * mu, c) >= q1(p, n, mu, c) - 1e-12


@settings(max_examples=30, deadline=None)
@given(seed=seeds, s=st.floats(0.1, 10.0))
def test_scale_invariance_with_torque_scale(seed, s):
    # scaling the whole geometry by s and L by s leaves every primitive wrench unchanged
    rng = np.random.default_rng(seed)
    p, n, c = random_grasp(rng, 4)
    a = q1(p, n, 0.5, c, torque_scale=0.05)
    assert q1(s * p, n, 0.5, s * c, torque_scale=0.05 * s) == pytest.approx(a, rel=1e-7, abs=1e-12)
    assert q1(s * p, n, 0.5, s * c) == pytest.approx(q1(p, n, 0.5, c), rel=1e-7, abs=1e-12)


# --------------------------------------------------------------------------------------------
# independent cross-checks
# --------------------------------------------------------------------------------------------


def _closure_grasps(forces_only, n_edges, count, n_contacts):
    rng = np.random.default_rng(12345 + n_edges + 10 * forces_only)
    out = []
    while len(out) < count:
        p, n, c = random_grasp(rng, n_contacts, noise=0.2)
        if q1(p, n, 0.7, c, n_edges=n_edges, forces_only=forces_only) > 0:
            out.append((p, n, c))
    return out


@pytest.mark.parametrize("forces_only,n_contacts", [(True, 3), (False, 4)])
def test_matches_brute_force_facet_enumeration(forces_only, n_contacts):
    m = 4  # 16 wrenches in 6-D: C(16, 6) = 8008 candidate facets
    for p, n, c in _closure_grasps(forces_only, m, 3, n_contacts):
        W = primitive_wrenches(p, n, 0.7, c, n_edges=m, forces_only=forces_only)
        expected, _ = brute_force_q1(W)
        got = q1(p, n, 0.7, c, n_edges=m, forces_only=forces_only)
        assert got == pytest.approx(expected, rel=1e-7)
    # and a grasp that is not force closure
    p = np.array([[0.05, 0, 0], [0, 0.05, 0], [0, 0, 0.05]])
    n = -p / 0.05
    W = primitive_wrenches(p, n, 0.3, np.zeros(3), n_edges=m, forces_only=forces_only)
    assert brute_force_q1(W)[0] == 0.0
    assert q1(p, n, 0.3, np.zeros(3), n_edges=m, forces_only=forces_only) == 0.0


@pytest.mark.parametrize("forces_only", [True, False])
def test_ball_property_by_lp(forces_only):
    """Q1 = 1 / max_{|u|=1} gauge(u), gauge(u) = min{sum lambda : W^T lambda = u, lambda >= 0}.

    The LP gauge is the least total normal force resisting the unit wrench -u; every direction
    needs at most 1/Q1, and the closest facet's normal needs exactly 1/Q1.
    """
    rng = np.random.default_rng(3)
    for p, n, c in _closure_grasps(forces_only, 8, 3, 4):
        W = primitive_wrenches(p, n, 0.7, c, forces_only=forces_only)
        Q = q1(p, n, 0.7, c, forces_only=forces_only)
        d = W.shape[1]
        for _ in range(30):
            u = rng.normal(size=d)
            u /= np.linalg.norm(u)
            assert gauge(W, u) <= 1.0 / Q * (1 + 1e-7)
            assert np.max(W @ u) >= Q - 1e-9  # support function >= Q1
        eq = ConvexHull(W).equations
        u_star = eq[np.argmin(-eq[:, -1]), :-1]
        assert gauge(W, u_star) == pytest.approx(1.0 / Q, rel=1e-7)
        assert np.max(W @ u_star) == pytest.approx(Q, rel=1e-9)


# --------------------------------------------------------------------------------------------
# cone construction, batch, spec, input errors
# --------------------------------------------------------------------------------------------


def test_cone_edges_and_facets_consistent():
    rng = np.random.default_rng(5)
    p, n, c = random_grasp(rng, 3)
    mu, m = 0.6, 7
    E = friction_cone_edges(p, n, mu, c, n_edges=m)
    A = friction_cone_facets(p, n, mu, c, n_edges=m)
    t1, t2 = tangent_basis(p, n, c)
    for i in range(3):
        assert np.allclose(E[i] @ n[i], 1.0)
        assert np.allclose(np.linalg.norm(E[i] - n[i], axis=1), mu)
        assert np.allclose(np.cross(t1[i], t2[i]), n[i])
        S = A[i] @ E[i].T  # S[j, k] = a_j . e_k >= 0; zero on the facet's two edges j, j+1
        assert np.all(S >= -1e-12)
        for j in range(m):
            assert abs(S[j, j]) < 1e-12 and abs(S[j, (j + 1) % m]) < 1e-12
        assert np.all(A[i] @ n[i] > 0)  # the normal is strictly inside


def test_batch_and_spec():
    rng = np.random.default_rng(9)
    grasps = [random_grasp(rng, k) for k in (2, 3, 4, 5)]
    P = [g[0] for g in grasps]
    N = [g[1] for g in grasps]
    C = np.array([g[2] for g in grasps])
    ref = [q1(p, n, 0.8, c) for p, n, c in grasps]
    assert np.allclose(q1_batch(P, N, 0.8, C), ref)
    Pa = np.array([random_grasp(rng, 4)[0] for _ in range(3)])
    Na = -Pa / np.linalg.norm(Pa, axis=2, keepdims=True)
    assert np.allclose(
        q1_batch(Pa, Na, 0.8, np.zeros(3), torque_scale=[0.1, None, 0.2]),
        [q1(Pa[0], Na[0], 0.8, np.zeros(3), torque_scale=0.1),
         q1(Pa[1], Na[1], 0.8, np.zeros(3)),
         q1(Pa[2], Na[2], 0.8, np.zeros(3), torque_scale=0.2)],
    )
    p, n, c = grasps[2]
    assert QualitySpec("q1", 0.8, 8, 0.05).evaluate(p, n, c) == q1(p, n, 0.8, c, torque_scale=0.05)
    assert QualitySpec("q1_forces", 0.8).evaluate(p, n, c) == q1(p, n, 0.8, c, forces_only=True)


@pytest.mark.parametrize(
    "kwargs",
    [dict(measure="q2"), dict(mu=-0.1), dict(mu=float("nan")), dict(n_edges=2), dict(n_edges=4.0),
     dict(torque_scale=0.0), dict(torque_scale=-1.0)],
)
def test_spec_rejects_bad_values(kwargs):
    with pytest.raises(InputError):
        QualitySpec(**kwargs)


def test_bad_inputs_raise_input_error():
    c = np.zeros(3)
    with pytest.raises(InputError):
        q1(np.zeros((2, 2)), np.zeros((2, 2)), 0.5, c)
    with pytest.raises(InputError):
        q1(np.zeros((2, 3)), np.zeros((3, 3)), 0.5, c)
    with pytest.raises(InputError):
        q1(np.ones((1, 3)), np.zeros((1, 3)), 0.5, c)  # zero normal
    with pytest.raises(InputError):
        q1(np.ones((1, 3)), np.ones((1, 3)), 0.5, np.zeros(2))
    with pytest.raises(InputError):
        q1(np.full((1, 3), np.nan), np.ones((1, 3)), 0.5, c)


# --------------------------------------------------------------------------------------------
# the support-value upper bound (the warm start's pruning)
# --------------------------------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(seed=seeds, n_contacts=st.integers(1, 5), mu=st.floats(0.1, 1.5), forces_only=st.booleans(),
       noise=st.floats(0.0, 2.0))
def test_upper_bound_is_above_q1_and_zero_means_zero(seed, n_contacts, mu, forces_only, noise):
    rng = np.random.default_rng(seed)
    p, n, c = random_grasp(rng, n_contacts, noise=noise)
    W = primitive_wrenches(p, n, mu, c, forces_only=forces_only)
    exact = q1_of_wrenches(W)
    bound = q1_upper_bound(W, unit_directions(W.shape[1]))
    assert bound >= exact
    if bound == 0.0:
        assert exact == 0.0


def test_upper_bound_tight_with_the_facet_normal():
    rng = np.random.default_rng(4)
    p, n, c = random_grasp(rng, 4, noise=0.1)
    W = primitive_wrenches(p, n, 0.8, c)
    hull = ConvexHull(W)
    k = int(np.argmin(-hull.equations[:, -1]))
    u = hull.equations[k, :-1]          # the closest facet's outward normal: the support is Q1
    exact = q1_of_wrenches(W)
    assert exact > 0
    assert q1_upper_bound(W, u[None, :]) == pytest.approx(exact, rel=1e-7)
    assert q1_upper_bound(np.zeros((0, 6)), unit_directions(6)) == 0.0


def test_q1_hull_without_merging_matches_qhull_default(monkeypatch):
    """The fast hull (qhull Q0, checked) gives qhull's default Q1; a failing Q0 falls back."""
    import importlib

    from cxopt.quality import primitive_wrenches, q1_of_wrenches

    q1mod = importlib.import_module("cxopt.quality.q1")   # the module (cxopt.quality.q1 is the function)

    rng = np.random.default_rng(7)
    for trial in range(120):
        N = int(rng.integers(2, 8))
        d = rng.standard_normal((N, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        if trial % 4 == 0 and N > 2:    # a near-duplicate contact
            d[1] = d[0] + 1e-7 * rng.standard_normal(3)
            d[1] /= np.linalg.norm(d[1])
        W = primitive_wrenches(0.05 * d, -d, 0.5, np.zeros(3), n_edges=8, torque_scale=0.05)
        try:
            want = max(float(np.min(-ConvexHull(W).equations[:, -1])), 0.0)
        except QhullError:       # a flat hull: no interior, Q1 = 0
            want = 0.0
        got = q1_of_wrenches(W)
        assert got == pytest.approx(want, rel=1e-11, abs=1e-12)

    real = q1mod.ConvexHull

    def no_q0(points, qhull_options=None):
        if qhull_options == "Q0":
            raise q1mod.QhullError("forced")
        return real(points)

    monkeypatch.setattr(q1mod, "ConvexHull", no_q0)
    assert q1_of_wrenches(W) == pytest.approx(want, rel=1e-11, abs=1e-12)


@pytest.mark.parametrize("ring", [3, 4, 5])
def test_rigid_motion_invariance_ring_grasp(ring):
    """Contacts on a regular ring of a ball: p_i − c and mean(p) − p_i lie on the normals, so t1
    comes from the ring's axis (it came from a world axis: Q1 0.2759 → 0.2663–0.2707 under rigid
    motions of three contacts at 120°)."""
    phi = 2 * np.pi * np.arange(ring) / ring
    d = np.stack([np.cos(phi), np.sin(phi), np.zeros(ring)], axis=1)
    p, n, c = 0.03 * d, -d, np.zeros(3)
    rng = np.random.default_rng(3)
    for forces_only in (False, True):
        a = q1(p, n, 0.5, c, torque_scale=0.03, forces_only=forces_only)
        assert a > 0
        for _ in range(6):
            R, t = rigid(rng)
            b = q1(p @ R.T + t, n @ R.T, 0.5, R @ c + t, torque_scale=0.03, forces_only=forces_only)
            assert b == pytest.approx(a, rel=1e-9)


def test_an_axis_of_the_contacts_is_oriented_for_an_odd_polygon():
    """With an odd number of cone edges t1 and −t1 give other polygons: an axis is used only
    with a sign of its own (the points' third moment), so the cones stay covariant. Three
    contacts on a ring at z = 0.5 and two at z = −0.75 of a ball: their centroid is its centre."""
    def ring(k, z, phase):
        phi = phase + 2 * np.pi * np.arange(k) / k
        r = math.sqrt(1 - z * z)
        return np.stack([r * np.cos(phi), r * np.sin(phi), np.full(k, z)], axis=1)

    d = np.vstack([ring(3, 0.5, 0.0), ring(2, -0.75, 0.3)])
    assert np.allclose(d.mean(axis=0), 0.0)
    p, n, c = 0.03 * d, -d, np.zeros(3)
    rng = np.random.default_rng(4)
    for m in (7, 8):
        a = q1(p, n, 0.5, c, n_edges=m, torque_scale=0.03)
        assert a > 0
        for _ in range(6):
            R, t = rigid(rng)
            b = q1(p @ R.T + t, n @ R.T, 0.5, R @ c + t, n_edges=m, torque_scale=0.03)
            assert b == pytest.approx(a, rel=1e-9)
