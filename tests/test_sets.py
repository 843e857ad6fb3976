"""The CX-space sets as exact binary tests: they agree with direct coal queries."""

from __future__ import annotations

import math

import coal
import numpy as np
import pinocchio as pin
import pytest

from cxopt.configuration import Configuration
from cxopt.cxspace import CXSpace
from cxopt.instance import load_instance
from cxopt.sets import (
    ContactFinder,
    FingerPairCollision,
    FingerSelfCollision,
    JointLimits,
    NearSingularity,
    ObstacleCollision,
    PayloadCollision,
    QualityAtLeast,
    instance_sets,
)
from cxopt.sets.contacts import covering_balls
from cxopt.sets.parts import adjacent, hand_parts
from cxopt.sets.verify import Verifier


@pytest.fixture(scope="module")
def paper():
    return load_instance("paper_utah_mit_sphere")


def _cfg(inst, **deg):
    q = inst.q_nominal.copy()
    for name, v in deg.items():
        q[inst.hand.joint_index(name)] = math.radians(v)
    return Configuration(inst, q, [(p.position, p.quaternion) for p in inst.payloads])


def _coal_min_distance(inst, cfg, links, geom, placement):
    """Direct coal signed distance of the links' collision objects to a geometry."""
    best = np.inf
    for lk in links:
        for g in inst.hand.link_geometries.get(lk, []):
            obj = inst.hand.collision_model.geometryObjects[g]
            res = coal.DistanceResult()
            best = min(best, coal.distance(obj.geometry, cfg.geom_data.oMg[g], geom, placement,
                                           coal.DistanceRequest(), res))
    return best


def _random_cfgs(inst, n, seed=0):
    rng = np.random.default_rng(seed)
    space = CXSpace(inst)
    return [space.point(rng.uniform(space.lower, space.upper)) for _ in range(n)]


def test_payload_collision_agrees_with_coal_distance(paper):
    ball = paper.payloads[0]
    seen = set()
    for part in ("thumb", "index", "palm"):
        s = PayloadCollision(paper, part, 0)
        links = hand_parts(paper.hand)[part]
        for cfg in _random_cfgs(paper, 40, seed=1):
            d = _coal_min_distance(paper, cfg, links, ball.shape.coal_geometry(), cfg.payload_placement(0))
            assert s.contains(cfg) == (d <= 0.0)
            assert s.min_distance(cfg) == pytest.approx(d, abs=1e-6)
            seen.add(s.contains(cfg))
    assert seen == {True, False}


def test_contacts_are_on_the_sphere_with_radial_normals(paper):
    ball = paper.payloads[0]
    finder = ContactFinder(paper)
    cfg = _cfg(paper, thumb_proximal=30, thumb_medial=30, index_proximal=30, index_medial=30)
    found = finder.contacts(cfg, paper.thresholds.contact_tolerance)
    assert found, "both fingers are curled into the ball"
    assert len({(d.link, d.payload) for d in found}) == len(found)      # one per (link, payload)
    c, r = ball.position, ball.shape.to_dict()["size"][0]
    for d in found:
        assert np.linalg.norm(d.point - c) == pytest.approx(r, abs=1e-6)
        assert np.linalg.norm(d.normal) == pytest.approx(1.0)
        np.testing.assert_allclose(d.normal, (d.point - c) / r, atol=1e-6)
        direct = _coal_min_distance(paper, cfg, [d.link], ball.shape.coal_geometry(), cfg.payload_placement(0))
        assert d.distance == pytest.approx(direct, abs=1e-6)


def test_grouped_distances_equal_single_link_queries(paper):
    """One coal call for all links gives each link's own query; ``upto`` only drops the far ones."""
    finder = ContactFinder(paper)
    lone = ContactFinder(paper)
    cfg = _cfg(paper, thumb_proximal=25, thumb_medial=40, index_proximal=35, index_medial=20)
    every = finder.distances(cfg)
    assert [d.link for d in every] == finder.links
    for d in every:
        e = lone.link_distance(cfg, d.link, d.payload)
        assert d.distance == pytest.approx(e.distance, abs=1e-12)
        np.testing.assert_allclose(d.point, e.point, atol=1e-12)
        np.testing.assert_allclose(d.normal, e.normal, atol=1e-12)
    cut = sorted(d.distance for d in every)[len(every) // 2]
    near = finder.distances_at(cfg.data, cfg.payload_placement(0), finder.links, 0, upto=cut)
    assert [d.link for d in near] == [d.link for d in every if d.distance <= cut]


@pytest.mark.parametrize("name", ["allegro_box", "allegro_cylinder"])
def test_distances_do_not_depend_on_earlier_queries(name):
    """A configuration's distances and witness points are the same whatever was queried before
    (coal's GJK, as Pinocchio sets it up, starts from each pair's previous result: box contacts'
    witness points then moved by millimetres)."""
    inst = load_instance(name)
    rng = np.random.default_rng(0)
    lo, hi = inst.hand.model.lowerPositionLimit, inst.hand.model.upperPositionLimit
    poses = [(p.position, p.quaternion) for p in inst.payloads]
    cfgs = [Configuration(inst, lo + (hi - lo) * rng.random(len(lo)), poses) for _ in range(6)]
    used = ContactFinder(inst)
    again = [used.distances(c) for c in cfgs]
    for cfg, later in zip(cfgs, again):
        for d, e in zip(ContactFinder(inst).distances(cfg), later, strict=True):
            assert (d.link, d.distance) == (e.link, e.distance)
            assert np.array_equal(d.point, e.point) and np.array_equal(d.hand_point, e.hand_point)


def test_payload_pair_collision_outlives_its_geometries():
    """The two-payload test holds its coal geometries (coal's functor keeps raw pointers: with
    temporaries it read freed memory, and once other geometries took their place it found the two
    balls of allegro_two_spheres colliding 3 m apart)."""
    import gc

    from cxopt.sets.obstacles import PayloadPayloadCollision

    inst = load_instance("allegro_two_spheres")
    test = PayloadPayloadCollision(inst, 0, 1)
    gc.collect()
    junk = [coal.Sphere(5.0) for _ in range(2000)] + [coal.Box(1.0, 1.0, 1.0) for _ in range(2000)]
    q = inst.hand.neutral()
    r = [p.shape.radius for p in inst.payloads]

    def apart(gap):  # the balls' surfaces ``gap`` [m] apart along y
        c = np.array([0.06, 0.0, 0.05])
        return Configuration(inst, q, [(c, [1, 0, 0, 0]), (c + [0, r[0] + r[1] + gap, 0], [1, 0, 0, 0])])

    assert [test.contains(apart(g)) for g in (3.0, 1e-3, -1e-3)] == [False, False, True]
    assert len(junk) == 4000


def test_rotation_vector_composition_matches_scipy():
    from scipy.spatial.transform import Rotation

    from cxopt.cxspace import quaternion_product, rotvec_quaternion

    rng = np.random.default_rng(0)
    for scale in (0.0, 1e-10, 1e-4, 1.0, 3.0):
        v, q = rng.normal(size=3) * scale, rng.normal(size=4)
        q /= np.linalg.norm(q)
        want = (Rotation.from_rotvec(v) * Rotation.from_quat(q, scalar_first=True)).as_quat(scalar_first=True)
        np.testing.assert_allclose(quaternion_product(rotvec_quaternion(v), q), want, atol=1e-14)


def test_self_collision_sets_agree_with_coal(paper):
    hand = paper.hand
    pair = FingerPairCollision(paper, "thumb", "index")
    selfs = [FingerSelfCollision(paper, f) for f in ("thumb", "index")]
    parts = hand_parts(hand)
    seen = set()
    for cfg in _random_cfgs(paper, 40, seed=2) + [_cfg(paper, thumb_proximal=70, index_proximal=70)]:
        d = min(_coal_min_distance(paper, cfg, [a], g, cfg.geom_data.oMg[gb])
                for a in parts["thumb"] for b in parts["index"]
                for gb in hand.link_geometries[b]
                for g in [hand.collision_model.geometryObjects[gb].geometry])
        assert pair.contains(cfg) == (d <= 0.0)
        assert pair.min_distance(cfg) == pytest.approx(d, abs=1e-6)
        seen.add(pair.contains(cfg))
    assert seen == {True, False}
    # at the neutral (open) hand nothing collides; adjacent links are never tested
    neutral = Configuration(paper, hand.neutral(), [(p.position, p.quaternion) for p in paper.payloads])
    assert not any(s.contains(neutral) for s in selfs) and not pair.contains(neutral)
    for s in selfs:
        assert all(not adjacent(hand, a, b) for a, b in s.link_pairs)


def test_singularity_measure_matches_finite_differences(paper):
    s = NearSingularity(paper, "index")
    cfg = _cfg(paper, index_proximal=20, index_medial=40)
    link = "index_distal"
    fid = paper.hand.model.getFrameId(link, pin.BODY)
    local = np.array([0.004, 0.0, 0.01])                    # a point on the distal link
    point = cfg.data.oMf[fid].act(local)
    J = s.jacobian(cfg, link, point)
    assert J.shape == (3, 2)                               # the two free index joints
    h = 1e-6
    cols = []
    for j in ("index_proximal", "index_medial"):
        q = cfg.q.copy()
        q[paper.hand.joint_index(j)] += h
        c2 = Configuration(paper, q, cfg.poses)
        cols.append((c2.data.oMf[fid].act(local) - point) / h)
    np.testing.assert_allclose(J, np.stack(cols, 1), atol=1e-5)
    d_s = s.measure(cfg, link, point)
    assert d_s == pytest.approx(math.sqrt(np.linalg.det(J.T @ J)), rel=1e-9)
    assert not s.contains(cfg)
    # straight finger, fingertip: the two pitch columns are parallel -> singular
    straight = _cfg(paper, index_proximal=0, index_medial=0)
    assert s.measure(straight, "index_tip", straight.data.oMf[paper.hand.model.getFrameId("index_tip", pin.BODY)].translation) < 1e-12
    # a contact on the proximal link is moved by one joint only: J is 3x1, regular
    fp = paper.hand.model.getFrameId("index_proximal", pin.BODY)
    p1 = straight.data.oMf[fp].act(np.array([0.009, 0.0, 0.02]))
    assert s.jacobian(straight, "index_proximal", p1).shape == (3, 1)
    assert s.measure(straight, "index_proximal", p1) == pytest.approx(math.hypot(0.009, 0.02), rel=1e-6)



def test_planar_two_joint_finger_regular_is_not_singular(paper):
    # paper instance: index roll frozen, proximal and medial pitch free (parallel axes, a planar finger)
    s = NearSingularity(paper, "index")
    cfg = _cfg(paper, index_proximal=30, index_medial=30)
    link, point = s.contact_point(cfg)
    J = s.jacobian(cfg, link, point)
    assert J.shape == (3, 2) and np.linalg.matrix_rank(J, tol=1e-9) == 2
    assert np.allclose(J[1], 0.0)                                # planar: no motion along the pitch axis
    d_s = s.measure(cfg)
    assert d_s > s.d_min and d_s == pytest.approx(math.sqrt(np.linalg.det(J.T @ J)), rel=1e-9)
    assert not s.contains(cfg)
    assert not any("singular" in r for r in Verifier(paper).verify(cfg).reasons)


def test_stretched_planar_finger_is_singular(paper):
    s = NearSingularity(paper, "index")
    cfg = _cfg(paper, index_proximal=0, index_medial=0)         # straight; no ball contact -> the tip
    link, point = s.contact_point(cfg)
    assert link == paper.hand.fingers[[f.name for f in paper.hand.fingers].index("index")].tip
    assert np.linalg.matrix_rank(s.jacobian(cfg, link, point), tol=1e-9) == 1
    assert s.measure(cfg) <= s.d_min and s.contains(cfg)


@pytest.mark.parametrize("link", ["index_distal", "index_proximal", "thumb_medial"])
def test_singularity_measure_agrees_with_the_nlp_gram(paper, link):
    import casadi as ca

    from cxopt.nlp import SymbolicPoint
    from cxopt.nlp.rows import contact_jacobian_gram

    sym = SymbolicPoint(paper)
    f = ca.Function("g", [sym.x], [contact_jacobian_gram(sym, link, 0), sym.link_contact(link, 0).point])
    rng = np.random.default_rng(3)
    x = np.array([rng.uniform(v.lower, v.upper) for v in sym.variables])
    gram, point = (np.array(m) for m in f(x))
    assert all(v.kind == "joint" for v in sym.variables)
    q = paper.q_nominal.copy()
    for v, val in zip(sym.variables, x):
        q[v.index] = val                                         # paper instance: joints only
    cfg = Configuration(paper, q, [(p.position, p.quaternion) for p in paper.payloads])
    s = NearSingularity(paper, link.split("_")[0])
    d_s = s.measure(cfg, link, point.ravel())
    assert d_s > 0
    assert d_s == pytest.approx(math.sqrt(np.linalg.det(gram)), rel=1e-9, abs=1e-15)

PLANAR3 = """
name = "planar3"
hand = "utah_mit"
[joints]
free = ["index_proximal", "index_medial", "index_distal", "thumb_proximal", "thumb_medial"]
values = { thumb_roll = -13.0 }
[[payloads]]
name = "ball"
shape = "sphere"
radius = 0.03
position = [0.05, 0.0, 0.05]
"""


def test_planar_three_joint_finger_uses_its_generic_rank(write_toml):
    """Three parallel free joints: J (3×3) has rank 2 everywhere; d_s is the product of its two
    generic singular values, regular when bent, singular when stretched; the NLP's smooth d_s²
    (e_2 of the Gram matrix) equals it."""
    import casadi as ca

    from cxopt.nlp import SymbolicPoint
    from cxopt.nlp.rows import contact_jacobian_measure
    from cxopt.sets.singularity import generic_rank

    inst = load_instance(write_toml(PLANAR3))
    assert generic_rank(inst, "index_distal") == 2 and generic_rank(inst, "index_proximal") == 1
    s = NearSingularity(inst, "index")
    bent = _cfg(inst, index_proximal=30, index_medial=40, index_distal=20)
    J = s.jacobian(bent, *s.contact_point(bent))
    assert J.shape == (3, 3) and np.linalg.matrix_rank(J, tol=1e-9) == 2
    assert s.measure(bent) > s.d_min and not s.contains(bent)
    straight = _cfg(inst, index_proximal=0, index_medial=0, index_distal=0)
    assert s.contains(straight)
    sym = SymbolicPoint(inst)
    f = ca.Function("m", [sym.x], [contact_jacobian_measure(sym, "index_distal", 0),
                                   sym.link_contact("index_distal", 0).point])
    x = np.array([math.radians(v) for v in (30, 40, 20, 10, 20)])
    d2, point = (np.array(v) for v in f(x))
    q = inst.q_nominal.copy()
    for v, val in zip(sym.variables, x):
        q[v.index] = val
    cfg = Configuration(inst, q, [(p.position, p.quaternion) for p in inst.payloads])
    assert math.sqrt(float(d2.ravel()[0])) == pytest.approx(s.measure(cfg, "index_distal", point.ravel()), rel=1e-8)


def test_joint_limits(paper):
    s = JointLimits(paper)
    cfg = _cfg(paper, index_proximal=45)
    assert s.contains(cfg) and s.violations(cfg) == []
    q = cfg.q.copy()
    q[paper.hand.joint_index("index_medial")] = math.radians(95)
    bad = Configuration(paper, q, cfg.poses)
    assert not s.contains(bad) and s.violations(bad) == ["index_medial"]
    assert list(s.contains_batch(np.stack([cfg.q, q]))) == [True, False]


def test_depends_on_is_the_decomposition(paper):
    space = CXSpace(paper)
    names = lambda idx: {space.names[k] for k in idx}  # noqa: E731
    assert names(PayloadCollision(paper, "thumb", 0).depends_on(space)) == {"thumb_proximal", "thumb_medial"}
    assert names(FingerSelfCollision(paper, "index").depends_on(space)) == {"index_proximal", "index_medial"}
    assert len(FingerPairCollision(paper, "thumb", "index").depends_on(space)) == 4
    assert PayloadCollision(paper, "palm", 0).depends_on(space) == []
    sets = instance_sets(paper)
    assert len({s.name for s in sets}) == len(sets)
    assert all(callable(getattr(s, "smooth", None)) for s in sets)   # smooth forms: cxopt.nlp


def test_obstacle_collision_agrees_with_coal():
    inst = load_instance("allegro_sphere_table")
    assert inst.obstacles
    seen = set()
    for part in hand_parts(inst.hand):
        if not hand_parts(inst.hand)[part]:
            continue
        s = ObstacleCollision(inst, part, 0)
        for cfg in _random_cfgs(inst, 15, seed=3):
            M = cfg.obstacle_placement(0)
            res = coal.CollisionResult()
            direct = False
            for lk in hand_parts(inst.hand)[part]:
                for g in inst.hand.link_geometries[lk]:
                    res = coal.CollisionResult()
                    direct |= bool(coal.collide(inst.hand.collision_model.geometryObjects[g].geometry,
                                                cfg.geom_data.oMg[g], inst.obstacles[0].shape.coal_geometry(), M,
                                                coal.CollisionRequest(), res))
            assert s.contains(cfg) == direct
            seen.add(direct)
    assert True in seen or False in seen


def test_quality_set_and_verification(paper):
    qs = QualityAtLeast(paper)
    one = _cfg(paper, index_proximal=30, index_medial=30)          # only the index touches
    assert qs.value(one) == 0.0 and not qs.contains(one)
    two = _cfg(paper, thumb_proximal=20, thumb_medial=30, index_proximal=20, index_medial=30)
    q = qs.value(two)
    assert q > 0 and qs.contains(two)
    ver = Verifier(paper).verify(two)
    assert ver.quality == pytest.approx(q)
    assert ver.max_penetration > paper.thresholds.penetration_tolerance       # a grid-like point penetrates
    assert not ver.passed and any("penetration" in r for r in ver.reasons)
    assert len(ver.kinds) == len(ver.reasons) and "penetration" in ver.kinds
    assert ver.penetrating and all(-d.distance > paper.thresholds.penetration_tolerance for d in ver.penetrating)
    assert max(-d.distance for d in ver.penetrating) == pytest.approx(ver.max_penetration)
    alone = Verifier(paper).verify(one)
    assert "quality" in alone.kinds and alone.reasons[alone.kinds.index("quality")].startswith("no force closure")


@pytest.mark.parametrize("name", ["allegro_sphere", "paper_utah_mit_sphere"])
def test_covering_balls_contain_every_collision_object(name):
    """The broad phase's balls contain their object: points sampled in each object's local box
    (in the sphere, for a sphere) lie in some ball."""
    hand = load_instance(name).hand
    rng = np.random.default_rng(0)
    for obj in hand.collision_model.geometryObjects:
        centres, radii = covering_balls(obj)
        geom = obj.geometry
        geom.computeLocalAABB()
        lo, hi = np.array(geom.aabb_local.min_), np.array(geom.aabb_local.max_)
        p = lo + (hi - lo) * rng.random((3000, 3))
        if isinstance(geom, coal.Sphere):
            p = p[np.linalg.norm(p, axis=1) <= geom.radius]
        p = p @ np.asarray(obj.placement.rotation).T + obj.placement.translation
        gap = np.linalg.norm(p[:, None, :] - centres[None], axis=2) - radii[None]
        assert gap.min(axis=1).max() <= 1e-12, obj.name
        assert radii.max() <= np.linalg.norm(hi - lo) / 2 + 1e-12      # no worse than one ball


def test_mesh_broad_phase_keeps_every_link_within_reach():
    """On a mesh payload, ``distances_at(..., upto)`` leaves links out before coal's query when
    the mesh's lower bound puts them beyond ``upto``: the same links and distances as the full
    query filtered by ``upto``, over random configurations."""
    inst = load_instance("allegro_mesh")
    finder, full = ContactFinder(inst), ContactFinder(inst)
    full._bounded = {0: False}                      # no broad phase: every link to coal
    culled = 0
    for cfg in _random_cfgs(inst, 30, seed=3):
        for upto in (0.004, 0.012, 0.03):
            got = finder.distances_at(cfg.data, cfg.payload_placement(0), finder.links, 0, upto=upto)
            want = full.distances_at(cfg.data, cfg.payload_placement(0), full.links, 0, upto=upto)
            assert [(d.link, d.distance) for d in got] == [(d.link, d.distance) for d in want]
            culled += len(finder.links) - len(finder._maybe_within(
                cfg.data, cfg.payload_placement(0), tuple(finder.links), 0, upto))
    assert culled > 0
