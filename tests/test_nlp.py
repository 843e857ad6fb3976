"""The NLP over (θ, X): derivatives against finite differences, build inspection, solves."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from cxopt.configuration import Configuration
from cxopt.errors import FormulationError, InputError
from cxopt.instance import load_instance
from cxopt.nlp import NLPResult, SymbolicPoint, build_nlp
from cxopt.nlp.build import nominal_x
from cxopt.nlp.solve import CONSTANT_INFEASIBLE, NO_CONTACTS
from cxopt.sets import (FingerPairCollision, FingerSelfCollision, ObstacleCollision, PayloadCollision,
                        PayloadPayloadCollision, instance_sets)

CONTACTS = [("thumb_proximal", "ball"), ("index_distal", "ball")]
START = np.radians([10.0, 20.0, 70.0, 75.0])

# Every block kind at once: two payloads (a ball with free position, a box with free pose), a
# table fixed to the hand, 4 free joints of the Utah-MIT hand.
RICH = """
name = "rich"
hand = "utah_mit"
[joints]
free = ["thumb_proximal", "thumb_medial", "index_proximal", "index_medial"]
values = { thumb_roll = -13.0 }
[[payloads]]
name = "ball"
shape = "sphere"
radius = 0.02
position = [0.05, 0.0, 0.05]
free = ["x", "y", "z"]
position_lower = [0.03, -0.02, 0.03]
position_upper = [0.07, 0.02, 0.07]
[[payloads]]
name = "box"
shape = "box"
half_extents = [0.01, 0.012, 0.015]
position = [0.06, 0.0, 0.11]
free = ["x", "y", "z", "rotation"]
position_lower = [0.04, -0.02, 0.09]
position_upper = [0.08, 0.02, 0.13]
[[obstacles]]
name = "table"
shape = "plane"
frame = "hand"
normal = [-1.0, 0.0, 0.0]
offset = -0.12
[quality]
measure = "q1"
"""


@pytest.fixture(scope="module")
def paper():
    return load_instance("paper_utah_mit_sphere")


@pytest.fixture(scope="module")
def paper_nlp(paper):
    return build_nlp(paper, "optimal", contacts=CONTACTS, jit=False)


@pytest.fixture(scope="module")
def rich(tmp_path_factory):
    path = tmp_path_factory.mktemp("inst") / "rich.toml"
    path.write_text(RICH)
    return load_instance(path)


# ------------------------------------------------------------------------------------------ helpers
def _point(nlp, contacts, seed=0):
    """A random decision vector near the nominal configuration, with the setting's p."""
    rng = np.random.default_rng(seed)
    st = nlp._setting(frozenset(contacts), False)
    x = nominal_x(nlp.problem.sym)
    for k, v in enumerate(nlp.problem.sym.variables):
        if v.kind == "joint":
            x[k] = rng.uniform(v.lower + 0.2 * (v.upper - v.lower), v.upper - 0.2 * (v.upper - v.lower))
        elif v.kind == "quaternion":
            x[k] += rng.normal(0, 0.05)
    z = nlp._full_start(x, st) + rng.normal(0, 0.05, nlp.layout.n) * (st.lbx < st.ubx)
    p = st.p.copy()
    p[nlp.problem.params["x_ref"].start:nlp.problem.params["x_ref"].stop] = x + 0.01
    return z, p


def _fd_jacobian(fun, z, cols, eps=1e-6):
    """Central differences of ``fun`` along the columns ``cols`` of z."""
    out = []
    for k in cols:
        dz = np.zeros(len(z))
        dz[k] = eps
        out.append((np.array(fun(z + dz)).ravel() - np.array(fun(z - dz)).ravel()) / (2 * eps))
    return np.stack(out, axis=1)


def _columns(nlp, seed, extra=60):
    """Every configuration column plus a random sample of the others (forces, s, w, slacks)."""
    n, nx = nlp.layout.n, nlp.problem.sym.n
    rng = np.random.default_rng(seed)
    rest = np.arange(nx, n)
    return np.r_[np.arange(nx), rng.choice(rest, size=min(extra, len(rest)), replace=False)]


def _check_derivatives(nlp, contacts, seed=0):
    S = nlp.compiled.solver
    g_f, jac_f = S.get_function("nlp_g"), S.get_function("nlp_jac_g")
    grad_f, f_f, hess_f = S.get_function("nlp_grad_f"), S.get_function("nlp_f"), S.get_function("nlp_hess_l")
    z, p = _point(nlp, contacts, seed)
    cols = _columns(nlp, seed)
    # objective gradient
    g_an = np.array(grad_f(z, p)[1]).ravel()[cols]
    g_fd = _fd_jacobian(lambda v: f_f(v, p), z, cols).ravel()
    assert np.max(np.abs(g_an - g_fd)) < 1e-6 * max(1.0, np.max(np.abs(g_fd)))
    # constraint Jacobian, block by block
    J = np.array(ca.densify(jac_f(z, p)[1]))[:, cols]
    J_fd = _fd_jacobian(lambda v: g_f(v, p), z, cols)
    for name, b in nlp.layout.blocks.items():
        err = np.max(np.abs(J[b.rows] - J_fd[b.rows]))
        scale = max(1.0, np.max(np.abs(J_fd[b.rows])))
        assert err < 1e-5 * scale, f"{name}: Jacobian error {err:.2e}"
    # Lagrangian Hessian (rows without curvature enter linearised, by design)
    rng = np.random.default_rng(seed + 1)
    lam = rng.normal(0, 1, nlp.layout.m) * nlp.layout.curvature_mask()
    lam_f = 0.7

    def grad_lag(v):
        return lam_f * np.array(grad_f(v, p)[1]).ravel() + np.array(ca.densify(jac_f(v, p)[1])).T @ lam

    H = np.array(ca.densify(hess_f(z, p, lam_f, lam)))
    H = (np.triu(H) + np.triu(H, 1).T)[:, cols]
    H_fd = _fd_jacobian(grad_lag, z, cols)
    assert np.max(np.abs(H - H_fd)) < 1e-4 * max(1.0, np.max(np.abs(H_fd)))


# ------------------------------------------------------------------------------------------ tests
def test_build_is_inspectable_without_solving(paper_nlp):
    sizes = paper_nlp.sizes
    assert sizes["configuration"] == 4 and sizes["variables"] > 4 and sizes["constraints"] > 0
    names = paper_nlp.block_names
    for name in ("payload[thumb|ball]", "payload[index|ball]", "self[thumb,index]", "wrench[ball]",
                 "force_sum[ball]", "cone"):
        assert name in names
    covered = sorted(r for b in paper_nlp.layout.blocks.values() for r in b.rows)
    assert covered == list(range(paper_nlp.layout.m))          # blocks tile the constraint vector
    assert paper_nlp.jacobian_sparsity().shape == (paper_nlp.layout.m, paper_nlp.layout.n)
    assert paper_nlp.hessian_sparsity().shape == (paper_nlp.layout.n, paper_nlp.layout.n)
    assert paper_nlp.block("payload[thumb|ball]").row("thumb_proximal") in paper_nlp.block_rows("payload[thumb|ball]")
    assert "wrench[ball]" in paper_nlp.describe()
    with pytest.raises(InputError, match="no block"):
        paper_nlp.block("nonsense")


def test_paper_derivatives_match_finite_differences(paper_nlp, paper):
    idx = {c: paper.payloads.index(paper.payload(c[1])) for c in CONTACTS}
    _check_derivatives(paper_nlp, [(lk, idx[(lk, pn)]) for lk, pn in CONTACTS])


def test_free_contacts_derivatives_match_finite_differences(paper):
    nlp = build_nlp(paper, "free_contacts", jit=False)
    assert "complementarity" in nlp.block_names and "cone_relaxed" in nlp.block_names
    _check_derivatives(nlp, [("thumb_distal", 0), ("index_distal", 0)], seed=5)


@pytest.mark.parametrize("form", ["optimal", "adequate"])
def test_rich_derivatives_match_finite_differences(rich, form):
    nlp = build_nlp(rich, form, jit=False)
    names = nlp.block_names
    for name in ("quaternion[box]", "payloads[ball|box]", "obstacle[thumb|table]", "wrench[box]"):
        assert name in names
    if form == "adequate":
        assert "singular" in names and "quality" in names
    _check_derivatives(nlp, [("thumb_distal", 0), ("index_distal", 0), ("index_medial", 1)], seed=3)
    # obstacle rows keep each link's sphere-set error from the obstacle: the exact link clears it
    table = nlp.block("obstacle[thumb|table]")
    errors = nlp.problem.sym.sphere_errors
    assert list(table.lb) == [errors[lk] for lk in table.labels] and min(table.lb) > 0


def test_solve_paper_contacts_on_thumb_and_index(paper_nlp, paper):
    res = paper_nlp.solve(START)
    assert isinstance(res, NLPResult)
    assert res.success and res.status == "Solve_Succeeded"
    assert res.q.shape == (paper.hand.nq,) and len(res.poses) == 1
    assert {c.link for c in res.contacts} == {"thumb_proximal", "index_distal"}
    for c in res.contacts:
        assert abs(c.distance) < 1e-6                     # the ∂Ψ_pyld equalities hold
    assert res.residuals["payload[thumb|ball]"] < 1e-6 and res.residuals["payload[index|ball]"] < 1e-6
    assert max(res.residuals.values()) < 1e-6
    assert res.q1_lower_bound[0] > 0.0                   # certified force closure (smooth contacts)
    free = paper.free_indices
    lo, hi = paper.hand.lower[free], paper.hand.upper[free]
    assert np.all(res.q[free] >= lo) and np.all(res.q[free] <= hi)
    # the same start as a Configuration, and a warm restart from the result
    cfg = Configuration(paper, paper.q_nominal.copy(), [(paper.payloads[0].position, paper.payloads[0].quaternion)])
    cfg.q[free] = START
    again = paper_nlp.solve(Configuration(paper, cfg.q, cfg.poses))
    assert again.success and np.allclose(again.x, res.x, atol=1e-5)
    warm = paper_nlp.solve(res)                          # an NLPResult restarts from its z
    assert warm.success and abs(warm.objective - res.objective) < 1e-6


def test_a_failed_solve_is_retried_once_and_reported(paper_nlp):
    res = paper_nlp.solve(START, options={"max_iter": 1})     # both runs stop after one iteration
    assert not res.success and res.status == "Maximum_Iterations_Exceeded"
    assert [p["phase"] for p in res.phases] == ["fixed (first try)", "fixed"]
    assert res.iterations == sum(p["iterations"] for p in res.phases) == 2


def test_surrogate_maximises_sigma_at_a_fixed_configuration(paper_nlp):
    res = paper_nlp.solve(START)
    sur = paper_nlp.surrogate(res)
    assert sur.success
    assert np.allclose(sur.x, res.x, atol=1e-12)           # the configuration is what it is
    # σ* re-maximised over the forces alone: at least the solve's σ there (same contacts)
    assert sur.sigma[0] >= res.sigma[0] - 1e-6
    assert sur.q1_lower_bound[0] == pytest.approx(max(sur.sigma[0], 0.0), abs=1e-3)


def test_surrogate_needs_a_formulation_that_maximises_sigma(paper):
    nlp = build_nlp(paper, "adequate", contacts=CONTACTS, jit=False)
    with pytest.raises(FormulationError, match="sets.quality.*constraint"):
        nlp.surrogate(START)


def test_offsets_shift_distance_rows(paper_nlp):
    """δ shifts a link's distance row by −δ: an active contact is held at −δ, another link kept
    at ≥ lb − δ; a constant row (a link frozen away from the ball) has nothing to shift."""
    off = {("thumb_proximal", "ball"): -5e-4, ("thumb_medial", "ball"): -6e-4, ("middle_distal", "ball"): 1e-3}
    res = paper_nlp.solve(START, offsets=off)
    assert res.success
    d = {c.link: c.distance for c in res.contacts}
    assert d["thumb_proximal"] == pytest.approx(5e-4, abs=1e-7)      # held at −δ
    assert abs(d["index_distal"]) < 1e-7                              # not offset
    assert res.link_distances["index_distal", "ball"] == pytest.approx(d["index_distal"], abs=1e-8)
    assert res.link_distances["thumb_medial", "ball"] >= 6e-4 - 1e-8
    assert paper_nlp.payload_row("middle_distal", "ball") is None     # constant: ignored
    assert ("middle_distal", "ball") not in res.link_distances
    # with the thumb's proximal contact on the ball its medial link cannot keep 3 mm away
    assert not paper_nlp.solve(START, offsets={("thumb_medial", "ball"): -3e-3}).success
    with pytest.raises(InputError, match="no payload 'cube'"):
        paper_nlp.solve(START, offsets={("thumb_proximal", "cube"): 1e-3})


def test_collision_blocks_are_the_sets_own_rows(paper_nlp, paper, rich):
    """Each collision set's NLP block is its ``CXSet.rows`` (the builder adds only bounds): the
    same labels, less the rows that are constant in the instance, and the same values at random
    points; payload, self-collision, obstacle and payload-pair sets, on two instances."""
    kinds = (PayloadCollision, FingerSelfCollision, FingerPairCollision, ObstacleCollision, PayloadPayloadCollision)
    rng = np.random.default_rng(4)
    seen = set()
    for inst, nlp in ((paper, paper_nlp), (rich, build_nlp(rich, "optimal", jit=False))):
        sym = nlp.problem.sym
        X = [np.array([rng.uniform(v.lower, v.upper) if np.isfinite(v.upper - v.lower) else rng.normal(0, 0.3)
                       for v in sym.variables]) for _ in range(3)]
        for s in instance_sets(inst):
            if not isinstance(s, kinds):
                continue
            rows = s.rows(sym)
            constant = {c.label for c in nlp.layout.constants if c.block == s.name}
            keep = [i for i, label in enumerate(rows.labels) if label not in constant]
            if not keep:
                assert s.name not in nlp.block_names
                continue
            block = nlp.block(s.name)
            assert block.labels == [rows.labels[i] for i in keep]
            f_nlp = ca.Function("a", [sym.x], [block.expr])
            f_set = ca.Function("b", [sym.x], [rows.expr[keep]])
            for x in X:
                assert np.array_equal(np.array(f_nlp(x)), np.array(f_set(x)))
            assert np.array_equal(np.array(f_set(X[0])), np.array(ca.Function("c", [sym.x], [s.smooth(sym)])(X[0]))[keep])
            seen.add(type(s))
    assert seen == set(kinds)


def test_infeasible_is_reported_by_status(write_toml):
    far = write_toml("""
name = "far"
hand = "utah_mit"
[joints]
free = ["thumb_proximal", "thumb_medial", "index_proximal", "index_medial"]
[[payloads]]
name = "ball"
shape = "sphere"
radius = 0.02
position = [0.30, 0.0, 0.30]
""")
    inst = load_instance(far)
    nlp = build_nlp(inst, "optimal", contacts=[("thumb_distal", "ball"), ("index_distal", "ball")], jit=False)
    res = nlp.solve(np.zeros(4))
    assert not res.success and res.status                 # Ipopt says why, no exception
    assert "Infeasible" in res.status or "Restoration" in res.status or "Maximum" in res.status


def test_constant_contact_and_missing_contacts_are_statuses(paper_nlp):
    res = paper_nlp.solve(START, contacts=[("middle_distal", "ball"), ("thumb_distal", "ball")])
    assert res.status == CONSTANT_INFEASIBLE and not res.success and res.iterations == 0
    res = paper_nlp.solve(START, contacts=[])
    assert res.status == NO_CONTACTS and not res.success


def test_contact_specifications(paper_nlp, paper):
    with pytest.raises(InputError, match="not a contact link"):
        paper_nlp.solve(START, contacts=[("thumb_tip", "ball")])
    with pytest.raises(InputError, match="unknown payload"):
        paper_nlp.solve(START, contacts=[("thumb_distal", "cube")])
    a = paper_nlp.with_contacts(["thumb_proximal", "index_distal"])
    assert a.contacts == paper_nlp.contacts and a.compiled is paper_nlp.compiled


def test_more_contacts_than_slots_builds_a_bigger_variant(paper_nlp):
    links = ["thumb_proximal", "thumb_medial", "index_medial", "index_distal"]
    res = paper_nlp.solve(START, contacts=links, options={"max_iter": 5})
    assert len(res.contacts) == 4 and res.status                # solved (or not) by a 4-slot programme


def test_jit_falls_back_when_the_compiler_is_missing(paper, monkeypatch, tmp_path):
    import cxopt.nlp.compile as comp

    monkeypatch.setenv("CC", "/nonexistent/cc")
    monkeypatch.setattr(comp, "cache_dir", lambda: tmp_path)      # no cached library to load
    nlp = build_nlp(paper, "optimal", contacts=CONTACTS, jit=True, cache=False)
    assert not nlp.compiled.jit and nlp.compiled.jit_error
    assert nlp.solve(START).success


def test_symbolic_point_substitutes_frozen_joints(paper):
    sym = SymbolicPoint(paper)
    assert sym.n == 4 and sym.q.shape == (paper.hand.nq, 1)
    frozen = [i for i in range(paper.hand.nq) if i not in set(paper.free_indices)]
    assert all(not ca.depends_on(sym.q[i], sym.x) for i in frozen)


def test_ball_against_exact_link_shapes_matches_coal():
    """A ball against a link with an exact (box/sphere) shape: the NLP's distance, contact point
    and normal come from the link's shape at the ball's centre; they agree with coal to the
    box rounding (≤ 1 mm at edges), and the contact point lies on the ball."""
    from cxopt.sets import ContactFinder

    inst = load_instance("allegro_sphere")
    sym = SymbolicPoint(inst)
    links = [lk for lk in inst.hand.contact_links if sym.has_shape(lk)]
    assert "link_1.0" in links and "palm_link" in links
    cons = [sym.link_contact(lk, 0) for lk in links]
    fun = ca.Function("geo", [sym.x], [ca.horzcat(*[c.distance for c in cons]),
                                       ca.horzcat(*[c.point for c in cons]), ca.horzcat(*[c.normal for c in cons])])
    finder = ContactFinder(inst)
    ball = inst.payloads[0]
    rng = np.random.default_rng(3)
    for _ in range(5):
        x = nominal_x(sym)
        q = inst.q_nominal.copy()
        for k, v in enumerate(sym.variables):
            if v.kind == "joint":
                x[k] = q[v.index] = rng.uniform(v.lower, v.upper)
        cfg = Configuration(inst, q, [(ball.position, ball.quaternion)])
        d, P, N = (np.array(v) for v in fun(x))
        for i, lk in enumerate(links):
            exact = finder.link_distance(cfg, lk, 0).distance
            assert abs(d[0, i] - exact) < 1.2e-3, (lk, d[0, i], exact)
            assert abs(np.linalg.norm(P[:, i] - ball.position) - ball.shape.radius) < 1e-9
            assert abs(np.linalg.norm(N[:, i]) - 1.0) < 1e-9


@pytest.mark.parametrize("tau_point, max_angle", [(0.0, 12.0), (3e-3, 20.0)])
def test_box_contact_normal_and_point_agree_with_exact_geometry(tau_point, max_angle):
    """Sphere-set links against a box: the NLP's normal (the box's at the spheres' weighted
    centre) is within ``max_angle`` [deg] of the exact nearest-point normal, and its contact
    point lies as far from the box as the link does (within the sphere sets' 2 mm), near contact
    (|d| < 4 mm). The shipped, wider weights of the point average the normal over a patch of
    the face: near an edge it tilts further (15° for a thumb link 2.7 mm inside the box)."""
    from cxopt.cxspace import CXSpace
    from cxopt.geometry.pose import quat_to_matrix
    from cxopt.pipeline.warmstart import WarmStarter
    from cxopt.sets import ContactFinder

    inst = load_instance("utah_mit_box")
    sym = SymbolicPoint(inst, tau_point=tau_point)
    links = [lk for lk in inst.hand.contact_links if lk in sym.spheres]
    cons = [sym.link_contact(lk, 0) for lk in links]
    fun = ca.Function("geo", [sym.x], [ca.horzcat(*[c.point for c in cons]), ca.horzcat(*[c.normal for c in cons])])
    finder = ContactFinder(inst)
    space = CXSpace(inst)
    box = inst.payloads[0]
    assert [v.owner for v in sym.variables if v.kind != "joint"] == [box.name] * 7
    checked = 0
    for w in WarmStarter(inst).starts(4, 0):
        q, poses = space.split(w.x)
        cfg = Configuration(inst, q, poses)
        x = np.array([q[v.index] if v.kind == "joint"
                      else np.asarray(poses[0][0] if v.kind == "position" else poses[0][1], float)[v.index]
                      for v in sym.variables])
        P, N = (np.array(v) for v in fun(x))
        for i, lk in enumerate(links):
            exact = finder.link_distance(cfg, lk, 0)
            if abs(exact.distance) >= 4e-3:
                continue
            checked += 1
            assert np.degrees(np.arccos(np.clip(N[:, i] @ exact.normal, -1.0, 1.0))) < max_angle, lk
            t, quat = poses[0]
            local = quat_to_matrix(np.asarray(quat) / np.linalg.norm(quat)).T @ (P[:, i] - np.asarray(t))
            assert abs(float(box.shape.sd(local[None, :])[0]) - exact.distance) < 2e-3, lk
    assert checked >= 4


def test_wider_point_weights_slide_the_contact_point_smoothly():
    """A box slid past a fixed link by 0.1 mm steps, 0.5 mm from it: with the distance's τ
    (0.2 mm) as the point's weights, the contact point jumps from sphere to sphere; with the
    shipped 3 mm it moves by less than 1 mm a step, and the distance row is the same either way."""
    from cxopt.nlp.formulation import load_formulation

    inst = load_instance("utah_mit_box")
    tau_point = load_formulation("optimal").smoothing.contact_point_softmin
    assert tau_point == 3e-3
    q, box = inst.hand.neutral(), inst.payloads[0]
    link = inst.hand.contact_links[0]
    funs = []
    for tp in (0.0, tau_point):
        sym = SymbolicPoint(inst, tau_point=tp)
        c = sym.link_contact(link, 0)
        funs.append(ca.Function("geo", [sym.x], [c.point, c.distance, c.normal]))
    pos = [k for k, v in enumerate(sym.variables) if v.kind == "position"]
    x0 = np.array([q[v.index] if v.kind == "joint" else
                   (np.asarray(box.position, float)[v.index] if v.kind == "position"
                    else np.asarray(box.quaternion, float)[v.index]) for v in sym.variables])
    for _ in range(3):   # move the box along its normal until its face is 0.5 mm from the link
        _, d, n = (np.array(v).ravel() for v in funs[0](x0))
        x0[pos] += (d[0] - 5e-4) * n
    assert abs(d[0] - 5e-4) < 1e-4
    t = np.cross(n, [0.0, 0.0, 1.0] if abs(n[2]) < 0.9 else [1.0, 0.0, 0.0])
    t /= np.linalg.norm(t)
    path = []
    for s_ in np.arange(-0.01, 0.01, 1e-4):
        x = x0.copy()
        x[pos] += s_ * t
        path.append(x)
    jumps, dists = [], []
    for fun in funs:
        out = [fun(x) for x in path]
        P = np.array([np.array(p).ravel() for p, _, _ in out])
        dists.append([float(d) for _, d, _ in out])
        jumps.append(np.max(np.linalg.norm(np.diff(P, axis=0), axis=1)))
    np.testing.assert_allclose(dists[1], dists[0], rtol=0, atol=1e-15)
    assert jumps[1] < 1e-3 < jumps[0]


def test_close_sphere_pairs_are_kept_on_disk(tmp_path, monkeypatch):
    """The self-collision pruning (most of an Allegro build) is found once, then read back."""
    from cxopt.nlp import pruning

    monkeypatch.setenv("CXOPT_CACHE_DIR", str(tmp_path))
    inst = load_instance("utah_mit_sphere")
    a, b = "index_distal", "middle_distal"
    sym = SymbolicPoint(inst, prune_samples=200)
    first = sym.close_sphere_pairs(a, b)
    assert first                                   # neighbouring fingertips do come close
    sym.save_pruning()
    assert len(list((tmp_path / "prune").glob("*.json"))) == 1
    real = pruning.close_pairs
    monkeypatch.setattr(pruning, "close_pairs", lambda *args: pytest.fail("recomputed despite the cache"))
    again = SymbolicPoint(inst, prune_samples=200)
    assert again.close_sphere_pairs(a, b) == first
    other = SymbolicPoint(inst, prune_samples=200, prune_distance=0.02)
    assert other._pair_cache().path != again._pair_cache().path      # another threshold, another file
    again._pair_cache().path.write_text("{not json")
    monkeypatch.setattr(pruning, "close_pairs", real)
    assert SymbolicPoint(inst, prune_samples=200).close_sphere_pairs(a, b) == first   # unreadable: recomputed


def test_build_nlp_takes_an_instance_name_or_path_as_solve_does(paper, paper_nlp):
    """``build_nlp`` loads an instance given by name or path (as ``cxopt.solve`` and
    ``pipeline.run`` do) into the same programme as for the loaded instance."""
    for given in ("paper_utah_mit_sphere", paper.path, str(paper.path)):
        nlp = build_nlp(given, "optimal", contacts=CONTACTS, jit=False)
        assert nlp.instance.name == paper.name and nlp.sizes == paper_nlp.sizes


def _random_x(sym, rng):
    return np.array([rng.uniform(v.lower, v.upper) if np.isfinite(v.upper - v.lower) else rng.normal(0, 0.3)
                     for v in sym.variables])


@pytest.mark.parametrize("name, formulation, mode", [
    ("paper_utah_mit_sphere", "optimal", "hard"), ("allegro_sphere", "optimal", "hard"),
    ("paper_utah_mit_sphere", "optimal", "penalty"), ("allegro_sphere", "adequate_geometry", "hard")])
def test_written_jacobians_equal_ad(name, formulation, mode):
    """The Jacobians the sets write out — the self-collision rows' from the joints' twists
    (:mod:`cxopt.nlp.twists`), the singularity rows' from one sweep per candidate — equal
    CasADi's AD of the rows: per block at random points (the Utah-MIT's capsule rows over sphere
    pairs, the Allegro's over a box), and the programme's whole Jacobian as the compiler gets it
    (a penalised block's slack columns too)."""
    import dataclasses

    from cxopt.nlp import compile as comp
    from cxopt.nlp.formulation import load_formulation

    form = dataclasses.replace(load_formulation(formulation), self_collision=mode)
    nlp = build_nlp(load_instance(name), form, jit=False, cache=False)
    lay, sym = nlp.layout, nlp.problem.sym
    blocks = [b for b in lay.blocks.values() if b.x_jacobian is not None]
    assert {b.name for b in blocks} == {b.name for b in lay.blocks.values() if b.name.startswith("self[")
                                        or b.name == "singular"}
    assert ("singular" in lay.blocks) == (formulation == "adequate_geometry")
    rng = np.random.default_rng(7)
    X = [_random_x(sym, rng) for _ in range(4)]
    z, p = lay.z(), nlp.problem.p
    for b in blocks:
        written = ca.Function("w", [sym.x, p], [b.x_jacobian])
        ad = ca.Function("ad", [sym.x, p], [ca.jacobian(b.expr, sym.x)])
        for x in X:
            pp = rng.uniform(0, 1, p.numel())      # the singularity slots' selections among them
            np.testing.assert_allclose(np.array(written(x, pp)), np.array(ad(x, pp)), rtol=1e-9, atol=1e-12)
    whole = ca.Function("j", [z, p], [comp._jacobian(lay)])
    ad = ca.Function("ad", [z, p], [ca.jacobian(lay.g(), z)])
    for x in X[:2]:
        zz = np.concatenate([x, rng.uniform(0, 0.01, lay.n - len(x))])
        pp = rng.normal(size=p.numel())
        np.testing.assert_allclose(np.array(ca.densify(whole(zz, pp))), np.array(ca.densify(ad(zz, pp))),
                                   rtol=1e-9, atol=1e-12)
    if mode == "penalty":
        assert any(name.startswith("slack_lo[self[") for name in lay.groups)


def test_box_distance_gradient_is_the_gradient():
    """The box's written-out gradient equals AD's of its distance off the kinks, and central
    differences."""
    from cxopt.nlp.smoothmath import box_distance, box_distance_gradient

    p, h = ca.SX.sym("p", 3), np.array([0.01, 0.02, 0.015])
    sd, grad = box_distance_gradient(p, h)
    ref = box_distance(p, h)
    f = ca.Function("f", [p], [sd, grad, ref, ca.gradient(ref, p)])
    rng = np.random.default_rng(3)
    for x in rng.normal(0, 0.03, (500, 3)):
        a, g, b, g_ad = (np.array(v).ravel() for v in f(x))
        assert a[0] == b[0]
        np.testing.assert_allclose(g, g_ad, atol=1e-12)
        fd = [(float(f(x + e)[0]) - float(f(x - e)[0])) / 2e-7 for e in np.eye(3) * 1e-7]
        np.testing.assert_allclose(g, fd, atol=1e-6)
    sd, grad = box_distance_gradient(p, [0.5, 0.25, 0.125])     # exact in binary: an exact tie
    ref = box_distance(p, [0.5, 0.25, 0.125])
    tie = ca.Function("t", [p], [grad, ca.gradient(ref, p)])([0.0, -0.125, 0.0])   # as near the y face as the z face
    np.testing.assert_array_equal(np.array(tie[0]).ravel(), np.array(tie[1]).ravel())
    np.testing.assert_array_equal(np.array(tie[0]).ravel(), [0.0, -0.5, 0.0])
