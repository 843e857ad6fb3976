"""Contact-load QP (ProxQP): equilibrium, cones, infeasibility, agreement with SLSQP and Q1."""

from __future__ import annotations

import math

import numpy as np
import pytest
from proxsuite import proxqp
from scipy.optimize import linprog, minimize

from cxopt.errors import InputError
from cxopt.quality import (
    TEST_WRENCH_NAMES,
    friction_cone_facets,
    grasp_matrix,
    gravity_wrench,
    primitive_wrenches,
    q1,
    resist_test_wrenches,
    solve_loads,
)

R = 0.05  # sphere radius [m]


def three_finger_sphere(latitude=-math.pi / 6):
    """Three contacts 120 deg apart below the equator of a sphere about the origin."""
    a = 2 * np.pi * np.arange(3) / 3
    d = np.stack(
        [np.cos(latitude) * np.cos(a), np.cos(latitude) * np.sin(a), np.full(3, np.sin(latitude))],
        axis=1,
    )
    return R * d, -d, np.zeros(3)


def tetra_grasp():
    d = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], dtype=float) / math.sqrt(3)
    return R * d, -d, np.zeros(3)


def check_in_cones(res, points, normals, mu, center, f_min=0.0, m=8, tol=1e-7):
    f = res.forces
    A = friction_cone_facets(points, normals, mu, center, n_edges=m)
    for i in range(len(f)):
        assert np.all(A[i] @ f[i] >= -tol)  # linearised cone
        fn = normals[i] @ f[i]
        assert fn >= f_min - tol
        # the linearised cone is inscribed in the Coulomb cone
        assert np.linalg.norm(f[i] - fn * normals[i]) <= mu * fn + tol


def test_grasp_matrix():
    rng = np.random.default_rng(0)
    p, c = rng.normal(size=(3, 3)), rng.normal(size=3)
    f = rng.normal(size=(3, 3))
    G = grasp_matrix(p, c)
    assert G.shape == (6, 9)
    expected = np.concatenate([f.sum(0), np.cross(p - c, f).sum(0)])
    assert np.allclose(G @ f.ravel(), expected)
    # with the torque scale, G maps cone edges to the primitive wrenches of Q1
    n = -(p - c) / np.linalg.norm(p - c, axis=1)[:, None]
    W = primitive_wrenches(p, n, 0.5, c, n_edges=5, torque_scale=0.3).reshape(3, 5, 6)
    GL = grasp_matrix(p, c, torque_scale=0.3)
    for i in range(3):
        assert np.allclose(GL[:, 3 * i : 3 * i + 3] @ W[i, :, :3].T, W[i].T)
    assert grasp_matrix(np.zeros((0, 3)), c).shape == (6, 0)


@pytest.mark.parametrize("f_min", [0.0, 0.5])
def test_three_finger_sphere_resists_gravity(f_min):
    p, n, c = three_finger_sphere()
    mu = 0.5
    w = gravity_wrench(0.2)  # 200 g payload
    res = solve_loads(p, n, mu, c, w, f_min=f_min)
    assert res.feasible, res.status
    assert res.status == "PROXQP_SOLVED"
    assert res.forces.shape == (3, 3)
    G = grasp_matrix(p, c)
    assert np.linalg.norm(G @ res.forces.ravel() + w) <= 1e-6
    assert res.residual <= 1e-6
    check_in_cones(res, p, n, mu, c, f_min=f_min)
    # symmetric grasp -> equal vertical force shares m g / 3 each
    assert np.allclose(res.forces[:, 2], 0.2 * 9.81 / 3, atol=1e-6)
    assert res.iterations > 0 and res.solve_time >= 0.0


@pytest.mark.parametrize("lp_check", [True, False])
def test_antipodal_cannot_resist_torque_about_contact_line(lp_check):
    p = np.array([[R, 0, 0], [-R, 0, 0]])
    n = np.array([[-1.0, 0, 0], [1.0, 0, 0]])
    c = np.zeros(3)
    for sign in (1, -1):
        res = solve_loads(p, n, 1.0, c, np.array([0, 0, 0, sign * 0.01, 0, 0]), lp_check=lp_check)
        assert not res.feasible
        assert res.status != "PROXQP_SOLVED"
        assert res.residual > 1e-3
    # ... but it resists a force along the line and a weight (with enough friction)
    assert solve_loads(p, n, 1.0, c, np.array([1.0, 0, 0, 0, 0, 0]), lp_check=lp_check).feasible
    res = solve_loads(p, n, 1.0, c, gravity_wrench(0.1), f_min=0.2, lp_check=lp_check)
    assert res.feasible
    check_in_cones(res, p, n, 1.0, c, f_min=0.2)


def test_infeasible_gravity_on_frictionless_equator_grasp():
    # horizontal normals: only friction can carry m g (any mu > 0 does, by squeezing hard enough)
    p, n, c = three_finger_sphere(latitude=0.0)
    res = solve_loads(p, n, 0.0, c, gravity_wrench(1.0))
    assert not res.feasible and res.status == "LP_INFEASIBLE"
    # without the pre-check ProxQP fails first, then the LP decides
    res = solve_loads(p, n, 0.0, c, gravity_wrench(1.0), lp_check=False, max_iter=200)
    assert not res.feasible and res.status == "LP_INFEASIBLE"
    res = solve_loads(p, n, 0.05, c, gravity_wrench(1.0))
    assert res.feasible
    assert np.allclose(res.forces @ np.array([0, 0, 1.0]), 9.81 / 3, atol=1e-6)
    # t1 = world z here (fallback basis), so the vertical is a cone edge: f_n = (m g / 3) / mu
    assert np.allclose(np.einsum("ij,ij->i", res.forces, n), 9.81 / 3 / 0.05, rtol=1e-5)


def test_feasible_loads_that_need_large_forces_are_found():
    """Two pairs of nearly coincident contacts on a 3 cm ball (a grasp of the paper instance:
    the thumb's and the index's two phalanges touch it at their joints) hold its weight only
    with forces of hundreds of newtons. ProxQP on the unscaled QP calls it primal infeasible;
    scaled by the LP's forces it finds the least-squares forces, no larger than the LP's."""
    p = np.array([[0.00626, 0.00747, -0.02837], [0.00626, 0.00747, -0.02837],
                  [-0.0261, 0.0, 0.01479], [-0.02602, 0.0, 0.01493]])
    n = np.array([[-0.20882, -0.24911, 0.94569], [-0.20882, -0.24911, 0.94569],
                  [0.86998, 0.0, -0.49309], [0.86743, 0.0, -0.49755]])
    n /= np.linalg.norm(n, axis=1)[:, None]
    c, w = np.zeros(3), np.array([0.981, 0.0, 0.0, 0.0, 0.0, 0.0])
    G, A = grasp_matrix(p, c), friction_cone_facets(p, n, 0.5, c, n_edges=8)
    C = np.zeros((36, 12))
    for i in range(4):
        C[9 * i:9 * i + 9, 3 * i:3 * i + 3] = np.vstack([A[i], n[i]])
    lo = np.tile(np.r_[np.zeros(8), 0.1], 4)
    lp = linprog(np.zeros(12), A_ub=-C, b_ub=-lo, A_eq=G, b_eq=-w, bounds=[(None, None)] * 12, method="highs")
    assert lp.status == 0                                                    # feasible
    qp = proxqp.dense.QP(12, 6, 36)
    qp.settings.eps_abs, qp.settings.eps_rel, qp.settings.verbose = 1e-9, 0.0, False
    qp.init(2.0 * np.eye(12), np.zeros(12), G, -w, C, lo, np.full(36, np.inf))
    qp.solve()
    assert qp.results.info.status.name != "PROXQP_SOLVED"                   # what it got wrong
    for lp_check in (True, False):
        res = solve_loads(p, n, 0.5, c, w, f_min=0.1, lp_check=lp_check)
        assert res.feasible and res.status == "PROXQP_SOLVED", res.status
        assert np.linalg.norm(G @ res.forces.ravel() + w) <= 1e-6
        check_in_cones(res, p, n, 0.5, c, f_min=0.1)
        assert 100.0 < np.linalg.norm(res.forces) <= np.linalg.norm(lp.x) + 1e-6


def test_lp_forces_when_proxqp_stops_short():
    """A feasible load whose QP ProxQP does not finish (one iteration allowed) is reported with
    the LP's forces, checked like ProxQP's, not as unresistible."""
    p, n, c = three_finger_sphere()
    w = gravity_wrench(0.1)
    res = solve_loads(p, n, 0.5, c, w, f_min=0.1, max_iter=1)
    assert res.feasible and res.status == "LP_SOLUTION (PROXQP_MAX_ITER_REACHED)"
    assert np.linalg.norm(grasp_matrix(p, c) @ res.forces.ravel() + w) <= 1e-6
    check_in_cones(res, p, n, 0.5, c, f_min=0.1)
    best = solve_loads(p, n, 0.5, c, w, f_min=0.1)
    assert best.status == "PROXQP_SOLVED" and np.linalg.norm(best.forces) <= np.linalg.norm(res.forces) + 1e-9


def test_matches_slsqp():
    p, n, c = three_finger_sphere(latitude=-0.3)
    p = p + np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.01], [0.005, 0.0, 0.0]])
    mu, m, f_min = 0.6, 6, 0.3
    w = np.array([0.2, -0.1, -1.5, 0.01, 0.005, -0.002])
    res = solve_loads(p, n, mu, c, w, n_edges=m, f_min=f_min)
    assert res.feasible, res.status
    G = grasp_matrix(p, c)
    A = friction_cone_facets(p, n, mu, c, n_edges=m)
    cons = [{"type": "eq", "fun": lambda f: G @ f + w, "jac": lambda f: G}]
    for i in range(3):
        Ci = np.zeros((m + 1, 9))
        Ci[:m, 3 * i : 3 * i + 3] = A[i]
        Ci[m, 3 * i : 3 * i + 3] = n[i]
        lo = np.r_[np.zeros(m), f_min]
        cons.append(
            {"type": "ineq", "fun": lambda f, C=Ci, lo=lo: C @ f - lo, "jac": lambda f, C=Ci: C}
        )
    x0 = np.tile([0.0, 0.0, 1.0], 3)
    ref = minimize(lambda f: f @ f, x0, jac=lambda f: 2 * f, constraints=cons, method="SLSQP",
                   options={"ftol": 1e-14, "maxiter": 500})
    assert ref.success, ref.message
    assert np.allclose(res.forces.ravel(), ref.x, atol=1e-5)
    assert res.forces.ravel() @ res.forces.ravel() == pytest.approx(ref.fun, rel=1e-6)


def test_random_feasible_solutions_respect_cones():
    rng = np.random.default_rng(4)
    solved = 0
    for _ in range(40):
        k = int(rng.integers(2, 6))
        d = rng.normal(size=(k, 3))
        d /= np.linalg.norm(d, axis=1)[:, None]
        n = -d + 0.3 * rng.normal(size=(k, 3))
        n /= np.linalg.norm(n, axis=1)[:, None]
        mu = rng.uniform(0.3, 1.0)
        w = rng.normal(size=6) * np.r_[np.ones(3), 0.05 * np.ones(3)]
        f_min = float(rng.choice([0.0, 0.2]))
        res = solve_loads(R * d, n, mu, np.zeros(3), w, f_min=f_min)
        if res.feasible:
            solved += 1
            assert res.residual <= 1e-6
            check_in_cones(res, R * d, n, mu, np.zeros(3), f_min=f_min)
    assert solved >= 5


def test_resist_test_wrenches_force_closure_and_scaling():
    p, n, c = tetra_grasp()
    mu, L = 0.5, R
    assert q1(p, n, mu, c, torque_scale=L) > 0  # force closure -> every wrench is resistible
    out = resist_test_wrenches(p, n, mu, c, torque_scale=L, magnitude=2.0)
    assert tuple(out) == TEST_WRENCH_NAMES
    G = grasp_matrix(p, c)
    for k, name in enumerate(TEST_WRENCH_NAMES):
        res = out[name]
        assert res.feasible, (name, res.status)
        w = np.zeros(6)
        w[k // 2] = (1 if name[0] == "+" else -1) * 2.0 * (L if k >= 6 else 1.0)
        assert np.linalg.norm(G @ res.forces.ravel() + w) <= 1e-6
        check_in_cones(res, p, n, mu, c)


def test_force_closure_needs_no_lp_precheck():
    """With Q1 > 0 every wrench is resistible (with f_min too): the pipeline skips the HiGHS
    pre-check on verified 6-D grasps; the QP alone gives the same answers."""
    p, n, c = tetra_grasp()
    assert q1(p, n, 0.5, c, torque_scale=R) > 0
    a = resist_test_wrenches(p, n, 0.5, c, torque_scale=R, f_min=0.1)
    b = resist_test_wrenches(p, n, 0.5, c, torque_scale=R, f_min=0.1, lp_check=False)
    for name in TEST_WRENCH_NAMES:
        assert a[name].feasible and b[name].feasible, name
        assert np.allclose(a[name].forces, b[name].forces, atol=1e-9)
        check_in_cones(b[name], p, n, 0.5, c, f_min=0.1)


def test_resist_test_wrenches_partial():
    p, n, c = three_finger_sphere()  # not force closure: cannot resist an upward pull (+fz)
    out = resist_test_wrenches(p, n, 0.5, c, torque_scale=R)
    assert out["-fz"].feasible and not out["+fz"].feasible


def test_no_contacts_and_bad_input():
    e = np.zeros((0, 3))
    assert solve_loads(e, e, 0.5, np.zeros(3), np.zeros(6)).feasible
    res = solve_loads(e, e, 0.5, np.zeros(3), gravity_wrench(1.0))
    assert not res.feasible and res.status == "NO_CONTACTS"
    p, n, c = tetra_grasp()
    with pytest.raises(InputError):
        solve_loads(p, n, 0.5, c, np.zeros(5))
    with pytest.raises(InputError):
        solve_loads(p, n, 0.5, c, np.zeros(6), f_min=-1.0)
    with pytest.raises(InputError):
        solve_loads(p, n, -0.5, c, np.zeros(6))
    with pytest.raises(InputError):
        gravity_wrench(-1.0)


def _pinch(gap):
    """A ball of radius R at the origin pinched along x: one contact at +x, two at −x ``gap`` [m]
    apart along y (two phalanges touching at their joint)."""
    from types import SimpleNamespace as NS

    from cxopt.grasp import Contact

    def contact(link, p):
        p = np.asarray(p, float)
        return Contact(link, "ball", p.tolist(), (p / np.linalg.norm(p)).tolist(), 0.0)   # outward normal

    dy = gap / 2
    contacts = [contact("thumb_tip", (R, 0.0, 0.0)),
                contact("index_medial", (-math.sqrt(R**2 - dy**2), -dy, 0.0)),
                contact("index_distal", (-math.sqrt(R**2 - dy**2), dy, 0.0))]
    ball = NS(name="ball", mass=0.1, shape=NS(bounding_radius=R))
    inst = NS(payloads=[ball], friction=0.5, friction_edges=8, torque_scale=None,
              thresholds=NS(contact_tolerance=1e-3), torque_length=lambda p: p.shape.bounding_radius)
    cfg = NS(payload_center=lambda j: np.zeros(3))
    return inst, cfg, contacts


def test_contacts_at_one_point_are_one_contact_to_the_loads():
    from cxopt.pipeline.loads import grasp_loads

    # 0.2 mm apart: one contact point; kept apart, its lever arm "resists" the torque about the
    # pinch axis with forces of ~10³ N, which two point contacts cannot
    inst, cfg, contacts = _pinch(2e-4)
    out = grasp_loads(inst, cfg, contacts)["ball"]
    assert out["merged"] == [["index_medial", "index_distal"]]
    assert out["contacts"] == ["thumb_tip", "index_medial", "index_distal"]
    assert not out["test_wrenches"]["+tx"] and not out["test_wrenches"]["-tx"]
    apart = resist_test_wrenches(np.array([c.point for c in contacts]), -np.array([c.normal for c in contacts]),
                                 0.5, np.zeros(3), torque_scale=R, f_min=0.1)
    assert apart["+tx"].feasible and np.abs(apart["+tx"].forces).max() > 100.0
    # gravity along y (in the plane of the chord and the centre): held by squeezing, the merged
    # point's force shared equally by its two links
    held = out["weight"]["gravity +y"]
    assert held["feasible"]
    f = np.array(held["forces"])
    assert np.allclose(f[1], f[2])
    assert np.allclose(f.sum(axis=0), [0.0, -0.1 * 9.81, 0.0], atol=1e-6)   # the contacts balance the weight
    # 5 mm apart: two contacts
    inst, cfg, contacts = _pinch(5e-3)
    assert grasp_loads(inst, cfg, contacts)["ball"]["merged"] == []


def test_contact_points_groups_by_point_and_normal():
    from cxopt.pipeline.loads import contact_points

    pts = np.array([[0.0, 0.0, 0.0], [5e-4, 0.0, 0.0], [0.0, 0.0, 0.01], [0.0, 5e-4, 0.0]])
    up = np.array([0.0, 0.0, 1.0])
    tilted = np.array([0.0, np.sin(np.radians(20)), np.cos(np.radians(20))])
    assert contact_points(pts, np.array([up, up, up, up]), 1e-3) == [[0, 1, 3], [2]]
    assert contact_points(pts, np.array([up, up, up, tilted]), 1e-3) == [[0, 1], [2], [3]]
