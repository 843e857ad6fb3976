"""Sphere-set approximation of collision geometry (cxopt.hand.spheres)."""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest

from cxopt.hand import spheres as S
from cxopt.hand.spheres import SphereSet, merge_capsules, sphere_set_error, sphere_sets
from cxopt.hand.spheres.primitives import _vec3s

DATA = Path(S.__file__).parents[1] / "data"  # cxopt/hand/data
TARGET = 0.002


def _allegro_urdf() -> Path:
    try:
        from cxopt.hand.resources import allegro_urdf_path
        return allegro_urdf_path()
    except ImportError:
        base = Path(importlib.metadata.distribution("example-robot-data").locate_file(""))
        return base / "cmeel.prefix/share/example-robot-data/robots/allegro_hand_description/urdf/allegro_right_hand.urdf"


def _load(urdf: Path):
    dirs = [str(urdf.parent)]
    try:
        from cxopt.hand.resources import cmeel_share_dirs
        dirs += [str(d) for d in cmeel_share_dirs()]
    except ImportError:
        pass
    return pin.buildModelsFromUrdf(str(urdf), package_dirs=dirs, geometry_types=[pin.GeometryType.COLLISION])


HANDS = {
    "utah_mit": lambda: _load(DATA / "utah_mit" / "utah_mit.urdf"),
    "parametric_3x3": lambda: _load(DATA / "parametric_3x3" / "parametric_3x3.urdf"),
    "allegro": lambda: _load(_allegro_urdf()),
}
# sphere counts of the 2 mm sets (results/sphere_sets.md); a regression guard with some slack
MAX_SPHERES = {"utah_mit": 200, "parametric_3x3": 160, "allegro": 680}


@pytest.fixture(scope="module", params=list(HANDS))
def hand(request):
    model, geom = HANDS[request.param]()
    return request.param, model, geom, sphere_sets(model, geom, max_error=TARGET, measure=False)


def _single(geometry, placement=None, max_error=TARGET):
    """A one-link model holding one geometry object."""
    model = pin.Model()
    fid = model.addFrame(pin.Frame("body", 0, 0, pin.SE3.Identity(), pin.FrameType.BODY))
    geom = pin.GeometryModel()
    geom.addGeometryObject(pin.GeometryObject("g", 0, fid, placement or pin.SE3.Identity(), geometry))
    sets = sphere_sets(model, geom, max_error=max_error, cache=False)
    return sets["body"], geom.geometryObjects[0], model


def test_every_link_within_target(hand):
    """Measured independently of the construction: both error sides <= 2 mm on every link."""
    name, model, geom, sets = hand
    by_frame = {}
    for g in geom.geometryObjects:
        by_frame.setdefault(g.parentFrame, []).append(g)
    assert set(sets) == {model.frames[f].name for f in by_frame}
    total = 0
    for link, s in sets.items():
        assert isinstance(s, SphereSet) and s.centers.shape == (len(s), 3) and s.radii.shape == (len(s),)
        outside, uncovered = sphere_set_error(s, by_frame[s.frame_id], model)
        assert outside <= TARGET + 1e-6 and uncovered <= TARGET + 1e-6, (name, link, outside, uncovered)
        total += len(s)
    assert total <= MAX_SPHERES[name]


def test_capsules_and_spheres_are_cheap(hand):
    name, model, geom, sets = hand
    for link, s in sets.items():
        kinds = {type(g.geometry).__name__ for g in geom.geometryObjects if model.frames[g.parentFrame].name == link}
        if kinds == {"Sphere"}:
            assert len(s) == 1
        if kinds == {"Cylinder", "Sphere"}:  # a generated phalanx capsule
            assert len(s) <= 4


def test_world_distances_match_exact_geometry(hand):
    """Frames: sphere centres are in the link body frame (data.oMf[frame_id]); near every link, the
    union's signed distance agrees with coal's exact distance within the 2 mm target."""
    name, model, geom, sets = hand
    rng = np.random.default_rng(1)
    q = pin.randomConfiguration(model)
    data, gdata = model.createData(), pin.GeometryData(geom)
    pin.framesForwardKinematics(model, data, q)
    pin.updateGeometryPlacements(model, data, geom, gdata, q)
    probe = coal.Sphere(1e-9)
    for link, s in sets.items():
        M = data.oMf[s.frame_id]
        world_c = s.centers @ M.rotation.T + M.translation
        ids = [i for i, g in enumerate(geom.geometryObjects) if g.parentFrame == s.frame_id]
        lo, hi = world_c.min(axis=0) - 0.01, world_c.max(axis=0) + 0.01
        for p in rng.uniform(lo, hi, size=(20, 3)):
            exact = min(coal.distance(geom.geometryObjects[i].geometry, gdata.oMg[i], probe,
                                      coal.Transform3s(np.eye(3), p), coal.DistanceRequest(), coal.DistanceResult())
                        for i in ids)
            approx = float(np.min(np.linalg.norm(world_c - p, axis=1) - s.radii))
            if exact > 0:  # outside: the union's distance is exact, hence within the errors
                assert abs(approx - exact) <= TARGET + 1e-6, (name, link, p, exact, approx)


def test_sphere_is_itself():
    s, g, model = _single(coal.Sphere(0.012), pin.SE3(np.eye(3), np.array([0.01, 0.0, 0.02])))
    assert len(s) == 1 and s.radii[0] == pytest.approx(0.012)
    assert s.centers[0] == pytest.approx([0.01, 0.0, 0.02])
    assert sphere_set_error(s, g, model) == pytest.approx((0.0, 0.0), abs=1e-9)


@pytest.mark.parametrize("max_error", [0.001, 0.002, 0.004])
def test_capsule_is_a_line_of_spheres(max_error):
    R = pin.utils.rpyToMatrix(0.3, -0.2, 0.5)
    s, g, model = _single(coal.Capsule(0.009, 0.045), pin.SE3(R, np.array([0.0, 0.0, 0.02])), max_error)
    out, unc = sphere_set_error(s, g, model)
    assert out <= max_error + 1e-6 and unc <= max_error + 1e-6
    # all centres on the segment, equal radii
    axis = R[:, 2]
    rel = s.centers - np.array([0.0, 0.0, 0.02])
    assert np.allclose(rel - np.outer(rel @ axis, axis), 0, atol=1e-12)
    assert np.ptp(s.radii) == 0
    assert len(s) <= 5


def test_inner_sets_with_max_outside_zero():
    model = pin.Model()
    fid = model.addFrame(pin.Frame("body", 0, 0, pin.SE3.Identity(), pin.FrameType.BODY))
    geom = pin.GeometryModel()
    geom.addGeometryObject(pin.GeometryObject("c", 0, fid, pin.SE3.Identity(), coal.Capsule(0.009, 0.03)))
    geom.addGeometryObject(pin.GeometryObject("b", 0, fid, pin.SE3(np.eye(3), np.array([0.0, 0.03, 0.0])),
                                              coal.Box(0.02, 0.02, 0.02)))
    s = sphere_sets(model, geom, max_error=0.002, max_outside=0.0, cache=False)["body"]
    out, unc = sphere_set_error(s, list(geom.geometryObjects), model)
    assert out <= 1e-6 and unc <= 0.002 + 1e-6


@pytest.mark.parametrize("geometry", [coal.Box(0.02, 0.03, 0.05), coal.Cylinder(0.015, 0.04)],
                         ids=["box", "cylinder"])
def test_box_and_cylinder(geometry):
    R = pin.utils.rpyToMatrix(0.1, 0.7, -0.4)
    s, g, model = _single(geometry, pin.SE3(R, np.array([0.01, -0.02, 0.03])))
    out, unc = sphere_set_error(s, g, model)
    assert out <= TARGET + 1e-6 and unc <= TARGET + 1e-6
    assert s.outside == pytest.approx(out, abs=1e-4) and s.uncovered == pytest.approx(unc, abs=1e-4)


def test_convex_mesh():
    pts = np.array([[0, 0, 0], [0.03, 0, 0], [0, 0.03, 0], [0, 0, 0.03], [0.02, 0.02, 0.02]], float)
    hull = coal.Convex.convexHull(_vec3s(pts), False, None)
    s, g, model = _single(hull, max_error=0.003)
    out, unc = sphere_set_error(s, g, model)
    assert out <= 0.003 + 1e-6 and unc <= 0.003 + 1e-6
    # a BVH mesh (as Pinocchio loads <mesh>) is approximated through the hull of its vertices
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(4, 4)
    bvh.addVertices(pts[:4])
    bvh.addTriangles(np.array([[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]]))
    bvh.endModel()
    s, g, model = _single(bvh, max_error=0.003)
    out, unc = sphere_set_error(s, g, model)
    assert out <= 0.003 + 1e-6 and unc <= 0.003 + 1e-6


def test_body_frame_of_a_fixed_link():
    """Allegro fingertip spheres hang on a fixed joint: their centres are the body frame origin."""
    model, geom = HANDS["allegro"]()
    sets = sphere_sets(model, geom, links=["link_3.0_tip"], measure=False)
    s = sets["link_3.0_tip"]
    assert model.frames[s.frame_id].name == "link_3.0_tip"
    assert s.centers == pytest.approx(np.zeros((1, 3)), abs=1e-12) and s.radii == pytest.approx([0.012])


def test_merge_capsules_keeps_distances():
    model, geom = HANDS["utah_mit"]()
    merged = merge_capsules(geom)
    q = pin.randomConfiguration(model)
    data = model.createData()
    ga, gb = pin.GeometryData(geom), pin.GeometryData(merged)
    pin.updateGeometryPlacements(model, data, geom, ga, q)
    pin.updateGeometryPlacements(model, data, merged, gb, q)
    probe = coal.Sphere(0.02)
    for p in np.random.default_rng(0).uniform(-0.05, 0.12, size=(30, 3)):
        T = coal.Transform3s(np.eye(3), p)
        d = [min(coal.distance(gm.geometryObjects[i].geometry, gd.oMg[i], probe, T, coal.DistanceRequest(),
                               coal.DistanceResult()) for i in range(gm.ngeoms))
             for gm, gd in ((geom, ga), (merged, gb))]
        assert d[0] == pytest.approx(d[1], abs=1e-9)


def test_report_runs():
    text = S.report(hands=["parametric_3x3"], errors=(0.005,))
    assert "| f0_proximal | capsule |" in text and "| palm | box |" in text


def test_pruning_finds_the_pairs_a_full_search_finds():
    """The bounding-sphere sample filter of cxopt.nlp.pruning drops no pair a search over every
    sample and every sphere pair would keep."""
    from cxopt.nlp.pruning import close_pairs

    rng = np.random.default_rng(3)
    n, ka, kb = 400, 7, 5
    la, lb = rng.normal(size=(ka, 3)) * 0.01, rng.normal(size=(kb, 3)) * 0.01   # link-frame centres
    ra, rb = rng.uniform(0.002, 0.006, ka), rng.uniform(0.002, 0.006, kb)
    ca_, cb = np.empty((n, ka, 3)), np.empty((n, kb, 3))
    for s in range(n):           # both links rigidly moved per sample, sometimes close
        ca_[s] = la @ pin.rpy.rpyToMatrix(*rng.uniform(-3, 3, 3)).T + rng.normal(size=3) * 0.01
        cb[s] = lb @ pin.rpy.rpyToMatrix(*rng.uniform(-3, 3, 3)).T + rng.normal(size=3) * 0.01 + [0.06, 0, 0]
    for threshold in (0.0, 0.005, 0.02):
        gap = np.linalg.norm(ca_[:, :, None, :] - cb[:, None, :, :], axis=3) - ra[:, None] - rb[None, :]
        want = sorted(map(tuple, np.argwhere(gap.min(axis=0) < threshold).tolist()))
        assert sorted(close_pairs(ca_, ra, cb, rb, threshold)) == want
        assert 0 < len(want) or threshold == 0.0


def test_a_damaged_sphere_cache_is_computed_again(monkeypatch, tmp_path):
    """Truncated cache files of the sphere sets (the NLP's, and the covers they are made of) are
    misses, not errors (a truncated .npz was a BadZipFile traceback)."""
    import cxopt.hand.spheres.sets as cover_sets
    import cxopt.nlp.spheres as nlp_spheres
    from cxopt import paths
    from cxopt.hand.library import load_hand

    monkeypatch.setenv("CXOPT_CACHE_DIR", str(tmp_path))
    assert paths.cache_dir("spheres").parent == tmp_path
    cover_sets._cover_cached.cache_clear()
    hand = load_hand("utah_mit")
    first = nlp_spheres.nlp_sphere_sets(hand)
    files = sorted(tmp_path.glob("spheres/*.npz"))
    assert files
    for f in files:
        f.write_bytes(f.read_bytes()[: f.stat().st_size // 2])
    cover_sets._cover_cached.cache_clear()
    again = nlp_spheres.nlp_sphere_sets(hand)
    assert list(again) == list(first)
    for lk in first:
        np.testing.assert_array_equal(again[lk].centers, first[lk].centers)
