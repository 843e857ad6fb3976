"""Mesh splines read through taps: the numpy tensor spline against CasADi's B-spline (value and
every partial of order ≤ 3), and a mesh programme whose rows, Jacobian and Hessian equal those
of the B-spline expressions and match finite differences."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from conftest import REPO
from cxopt.geometry import TriangleMesh
from cxopt.geometry._spline import ORDERS
from cxopt.instance import load_instance
from cxopt.nlp import build_nlp
from test_nlp import _check_derivatives, _point

PEANUT = REPO / "instances" / "meshes" / "peanut.obj"

MESHY = f"""
name = "meshy"
hand = "utah_mit"
[joints]
free = ["thumb_proximal", "thumb_medial", "index_proximal", "index_medial"]
values = {{ thumb_roll = -13.0 }}
[[payloads]]
name = "peanut"
shape = "mesh"
file = "{PEANUT}"
mass = 0.1
position = [0.06, 0.0, 0.07]
free = ["x", "y", "z", "rotation"]
position_lower = [0.03, -0.03, 0.04]
position_upper = [0.09, 0.03, 0.10]
[quality]
measure = "q1"
"""


@pytest.fixture(scope="module")
def peanut():
    return TriangleMesh(PEANUT, max_cells=24)


@pytest.fixture(scope="module")
def meshy(tmp_path_factory):
    path = tmp_path_factory.mktemp("inst") / "meshy.toml"
    path.write_text(MESHY)
    return load_instance(path)


def test_tensor_spline_matches_the_casadi_bspline_to_third_order(peanut):
    x = ca.SX.sym("x", 3)
    e = peanut._spline().call([x], False, True)[0]
    H, g = ca.hessian(e, x)
    T = ca.jacobian(ca.vec(H), x)                                  # ∂H[i, j]/∂x_l at row i + 3j
    ref = ca.Function("ref", [x], [e, g, H, T])
    lo, hi = peanut.grid_bounds()
    rng = np.random.default_rng(3)
    P = np.concatenate([rng.uniform(-0.04, 0.04, (25, 3)), rng.uniform(lo, hi, (15, 3))])
    D = peanut.spline_derivatives(P)
    assert D.shape == (len(P), 20)
    for k, p in enumerate(P):
        v, gv, Hv, Tv = (np.asarray(o) for o in ref(p))
        want = {(0, 0, 0): v.item()}
        for (a, b, c) in ORDERS[1:]:
            idx = [0] * a + [1] * b + [2] * c
            want[(a, b, c)] = (gv.ravel()[idx[0]] if len(idx) == 1 else
                               Hv[idx[0], idx[1]] if len(idx) == 2 else Tv[idx[0] + 3 * idx[1], idx[2]])
        for col, o in enumerate(ORDERS):
            assert abs(D[k, col] - want[o]) <= 1e-9 * (1 + abs(want[o])), (k, o)


def test_taylor_model_is_exact_where_it_is_read(peanut):
    """sd, ∇sd and ∇²sd of the model with data read at the point equal the B-spline's, inside
    and beyond the grid."""
    p, d = ca.SX.sym("p", 3), ca.SX.sym("d", 29)
    model = peanut.taylor_sd(p, d)
    fm = ca.Function("m", [p, d], [model, ca.gradient(model, p), ca.hessian(model, p)[0]])
    e = peanut.smooth_sd(p)
    fr = ca.Function("r", [p], [e, ca.gradient(e, p), ca.hessian(e, p)[0]])
    lo, hi = peanut.grid_bounds()
    for q in [np.array([0.01, -0.02, 0.0]), np.array([0.0, 0.03, 0.01]), hi + 0.02, lo - [0.01, 0.0, 0.03]]:
        y = np.clip(q, lo, hi)
        data = np.concatenate([y, peanut.spline_derivatives(y[None])[0], lo, hi])
        for a, b in zip(fm(q, data), fr(q)):
            assert np.allclose(np.asarray(a), np.asarray(b), rtol=1e-9, atol=1e-9)


def test_mesh_programme_equals_the_bspline_programme(meshy, monkeypatch):
    nlp = build_nlp(meshy, "optimal", jit=False, cache=False)
    assert nlp.problem.sym.taps and nlp.problem.sym.taps.levels == [0, 1]
    contacts = [("thumb_distal", 0), ("index_distal", 0)]
    z, p = _point(nlp, contacts, seed=2)
    S = nlp.compiled.solver
    lam = np.random.default_rng(4).normal(0, 1, nlp.layout.m)
    ours = [np.asarray(ca.densify(o)) for o in (S.get_function("nlp_g")(z, p), S.get_function("nlp_jac_g")(z, p)[1],
                                               S.get_function("nlp_hess_l")(z, p, 0.7, lam))]
    # the same programme with the spline inside the expressions (CasADi's B-spline and its AD)
    monkeypatch.delattr(TriangleMesh, "taylor_sd")
    ref_nlp = build_nlp(meshy, "optimal", jit=False, cache=False)
    assert not ref_nlp.problem.sym.taps
    R = ref_nlp.compiled.solver
    ref = [np.asarray(ca.densify(o)) for o in (R.get_function("nlp_g")(z, p), R.get_function("nlp_jac_g")(z, p)[1],
                                              R.get_function("nlp_hess_l")(z, p, 0.7, lam))]
    for a, b in zip(ours, ref):
        assert np.allclose(a, b, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(b).max()))


def test_mesh_derivatives_match_finite_differences(meshy):
    nlp = build_nlp(meshy, "optimal", jit=False)
    _check_derivatives(nlp, [("thumb_distal", 0), ("index_distal", 0)], seed=6)
    geo = nlp.compiled.geometry(_point(nlp, [("thumb_distal", 0)], seed=6)[0][:nlp.problem.sym.n])
    assert all(np.all(np.isfinite(np.asarray(o))) for o in geo)


def test_a_mesh_programme_solves_with_the_mesh_options(meshy):
    nlp = build_nlp(meshy, "optimal", jit=False)
    form = nlp.formulation
    assert nlp.reads_mesh and form.ipopt_mesh
    assert nlp.compiled.ipopt_options["mu_strategy"] == form.ipopt_mesh["mu_strategy"]
    assert nlp.compiled.ipopt_options["max_iter"] == form.ipopt_mesh["max_iter"]
    primitive = build_nlp(load_instance("paper_utah_mit_sphere"), "optimal", jit=False)
    assert not primitive.reads_mesh
    assert primitive.compiled.ipopt_options["mu_strategy"] == form.ipopt["mu_strategy"]



def test_compiled_mesh_programme_equals_the_interpreted_one(meshy, monkeypatch):
    """A mesh programme with compiled functions (f, g and the derivatives, the taps' data
    appended to p at each iterate) gives the interpreted programme's values. The compiler is
    left out (its output is bit-identical, test_compile; this programme would take a minute of
    gcc): the "compiled" functions are the SX ones under the compiled names."""
    from cxopt.nlp import compile as comp

    monkeypatch.setattr(comp, "_compiled_functions",
                        lambda nlp, curvature, jac: {fn.name(): fn for fn in comp._oracles(nlp, curvature, jac)})
    fast, slow = (build_nlp(meshy, "optimal", jit=j, cache=False) for j in (True, False))
    assert fast.compiled.jit and fast.problem.sym.taps
    f_fast, f_slow = (str(nlp.compiled.nlp["f"]) for nlp in (fast, slow))   # which f each programme calls
    assert "nlp_f_taps" in f_slow and "nlp_f_taps" not in f_fast and "nlp_f" in f_fast
    contacts = [("thumb_distal", 0), ("index_distal", 0)]
    z, p = _point(slow, contacts, seed=3)
    lam = np.random.default_rng(5).normal(0, 1, slow.layout.m)
    for name, args in (("nlp_f", (z, p)), ("nlp_g", (z, p)), ("nlp_jac_g", (z, p)),
                       ("nlp_hess_l", (z, p, 0.7, lam))):
        a, b = (nlp.compiled.solver.get_function(name)(*args) for nlp in (fast, slow))
        for u, v in zip(a if isinstance(a, (list, tuple)) else [a], b if isinstance(b, (list, tuple)) else [b]):
            assert np.allclose(np.asarray(ca.densify(u)), np.asarray(ca.densify(v)), rtol=1e-12, atol=1e-12), name
