"""Generated hands (cxopt.hand.generator): URDF structure, conventions and Utah-MIT geometry sanity."""

from __future__ import annotations

import itertools
import math
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest

from cxopt.errors import HandError
from cxopt.hand import generator as gen
from cxopt.hand.spec import read_hand_spec
from cxopt.hand.spheres import merge_capsules

DATA = Path(gen.__file__).parent / "data"
UTAH = DATA / "utah_mit" / "utah_mit.urdf"
BALL_CENTER = np.array([0.05, 0.0, 0.05])   # the paper's frozen payload position (palm frame)
BALL_RADIUS = 0.030


def _load(urdf: Path):
    model, geom = pin.buildModelsFromUrdf(str(urdf), geometry_types=[pin.GeometryType.COLLISION])
    return model, geom


@pytest.fixture(scope="module")
def utah():
    model, geom = _load(UTAH)
    return model, merge_capsules(geom)


def _q(model, **deg):
    q = np.zeros(model.nq)
    for name, v in deg.items():
        q[model.idx_qs[model.getJointId(name)]] = math.radians(v)
    return q


def _finger_geoms(model, geom, finger):
    return [i for i, g in enumerate(geom.geometryObjects) if model.frames[g.parentFrame].name.startswith(finger + "_")]


def _distance_to_ball(model, geom, q, finger, radius=BALL_RADIUS):
    """Min coal distance [m] between a finger's collision objects and the ball; the witness point."""
    data, gdata = model.createData(), pin.GeometryData(geom)
    pin.updateGeometryPlacements(model, data, geom, gdata, q)
    ball, Tb = coal.Sphere(radius), coal.Transform3s(np.eye(3), BALL_CENTER)
    best = (np.inf, None, None)
    for i in _finger_geoms(model, geom, finger):
        res = coal.DistanceResult()
        d = coal.distance(geom.geometryObjects[i].geometry, gdata.oMg[i], ball, Tb, coal.DistanceRequest(), res)
        if d < best[0]:
            best = (d, i, res.getNearestPoint1())
    return best


def _pair_distance(model, geom, q, f1, f2):
    data, gdata = model.createData(), pin.GeometryData(geom)
    pin.updateGeometryPlacements(model, data, geom, gdata, q)
    return min(coal.distance(geom.geometryObjects[i].geometry, gdata.oMg[i], geom.geometryObjects[j].geometry,
                             gdata.oMg[j], coal.DistanceRequest(), coal.DistanceResult())
               for i in _finger_geoms(model, geom, f1) for j in _finger_geoms(model, geom, f2))


# ---------------------------------------------------------------------------- structure
@pytest.mark.parametrize("design", gen.shipped_designs(), ids=lambda d: d.name)
def test_shipped_files_are_regenerated(design):
    """The shipped URDF/spec are exactly what the generator writes (python -m cxopt.hand.generator)."""
    folder = DATA / design.name
    assert (folder / f"{design.name}.urdf").read_text() == gen.to_urdf(design)
    assert (folder / f"{design.name}.toml").read_text() == gen.to_spec_toml(design, f"{design.name}.urdf")


def test_utah_joints_limits_fingers():
    model, geom = _load(UTAH)
    fingers = ("thumb", "index", "middle", "ring")
    expected = {f"{f}_{j}" for f in fingers for j in ("roll", "proximal", "medial", "distal")}
    assert set(model.names[1:]) == expected and model.nq == 16
    for jid in range(1, model.njoints):
        name, iq = model.names[jid], model.idx_qs[jid]
        lo, hi = np.degrees(model.lowerPositionLimit[iq]), np.degrees(model.upperPositionLimit[iq])
        if name.endswith("_roll"):
            assert (lo, hi) == pytest.approx((-60.0, 60.0), abs=1e-9)
        else:
            assert (lo, hi) == pytest.approx((0.0, 90.0), abs=1e-9)
    for f in fingers:
        for link in (f"{f}_roll_link", f"{f}_proximal", f"{f}_medial", f"{f}_distal", f"{f}_tip"):
            assert model.existFrame(link, pin.FrameType.BODY), link
    assert model.frames[model.getFrameId("palm")].parentJoint == 0
    spec = read_hand_spec(DATA / "utah_mit" / "utah_mit.toml")
    assert spec.root == "palm" and spec.frozen_deg == {}
    assert spec.fingers == {f: [f"{f}_roll_link", f"{f}_proximal", f"{f}_medial", f"{f}_distal", f"{f}_tip"]
                            for f in fingers}
    assert set(spec.contact_links) == {"palm"} | {f"{f}_{p}" for f in fingers for p in ("proximal", "medial", "distal")}
    # geometry: 3 palm boxes, each phalanx a cylinder + 2 spheres (= a capsule after merging)
    kinds = [type(g.geometry).__name__ for g in geom.geometryObjects]
    assert kinds.count("Box") == 3 and kinds.count("Cylinder") == 12 and kinds.count("Sphere") == 24
    merged = merge_capsules(geom)
    assert sorted(type(g.geometry).__name__ for g in merged.geometryObjects) == ["Box"] * 3 + ["Capsule"] * 12


def test_every_link_has_an_inertial():
    for design in gen.shipped_designs():
        robot = ET.fromstring(gen.to_urdf(design))
        for link in robot.findall("link"):
            mass = link.find("inertial/mass")
            assert mass is not None and float(mass.get("value")) > 0, link.get("name")
            inertia = link.find("inertial/inertia")
            ixx, iyy, izz = (float(inertia.get(k)) for k in ("ixx", "iyy", "izz"))
            assert min(ixx, iyy, izz) > 0 and ixx + iyy >= izz and iyy + izz >= ixx  # triangle inequality


def test_positive_pitch_curls_toward_the_palmar_side(utah):
    model, _ = utah
    data = model.createData()

    def tip(finger, **deg):
        pin.framesForwardKinematics(model, data, _q(model, **deg))
        return data.oMf[model.getFrameId(f"{finger}_tip")].translation.copy()

    straight = tip("index")
    assert straight == pytest.approx([0, 0, 0.098], abs=1e-9)
    assert tip("index", index_proximal=30)[0] > 0.03           # index flexes toward +x
    assert tip("thumb")[0] == pytest.approx(0.1)
    assert tip("thumb", thumb_proximal=30)[0] < 0.1 - 0.03     # the thumb toward -x (the index)
    assert tip("thumb", thumb_roll=-13, thumb_proximal=45)[1] > 0.01  # roll -13°: thumb plane toward +y
    assert tip("middle")[1] == pytest.approx(-0.025) and tip("ring")[1] == pytest.approx(-0.05)


# ---------------------------------------------------------------------------- Utah-MIT geometry sanity
@pytest.mark.parametrize("finger", ["thumb", "index"])
def test_straight_fingers_miss_the_ball(utah, finger):
    model, geom = utah
    d, _, _ = _distance_to_ball(model, geom, _q(model), finger)
    assert d == pytest.approx(0.011, abs=1e-6)  # 50 mm axis distance - 9 mm phalanx - 30 mm ball


@pytest.mark.parametrize("finger", ["thumb", "index"])
def test_flexion_sweeps_through_the_ball_palm_side_first(utah, finger):
    """Sweeping the proximal joint: free, palmar-side contact, penetration, dorsal-side exit.
    (Full flexion 90/90/90 curls the finger into a hook under the ball: no contact.)"""
    model, geom = utah
    data = model.createData()
    angles = np.arange(0, 90.5, 0.5)
    dist = []
    for a in angles:
        q = _q(model, **{f"{finger}_proximal": a})
        d, i, p = _distance_to_ball(model, geom, q, finger)
        dist.append(d)
    dist = np.array(dist)
    inside = np.nonzero(dist < 0)[0]
    assert len(inside) and dist[0] > 0 and dist[-1] > 0
    first, last = angles[inside[0]], angles[inside[-1]]
    assert 5 < first < 25 and 65 < last < 85
    assert dist[angles == 45][0] < -0.02  # pointing at the ball centre: deep penetration
    # just before the first contact and just after the last: which side of the link faces the ball
    for a, side in ((angles[inside[0] - 1], 1.0), (angles[inside[-1] + 1], -1.0)):
        q = _q(model, **{f"{finger}_proximal": a})
        pin.framesForwardKinematics(model, data, q)
        _, i, p = _distance_to_ball(model, geom, q, finger)
        g = geom.geometryObjects[i]
        M = data.oMf[g.parentFrame]
        axis_point = M.translation + M.rotation @ np.array([0, 0, (M.rotation.T @ (p - M.translation))[2]])
        # palmar direction of the flexed link = its local +x, expressed in the palm frame
        local_x = M.rotation[:, 0]
        assert side * np.dot(p - axis_point, local_x) > 0
    full = _q(model, **{f"{finger}_proximal": 90, f"{finger}_medial": 90, f"{finger}_distal": 90})
    assert _distance_to_ball(model, geom, full, finger)[0] > 0


def _contact_boundary(model, geom, finger, extra):
    """The paper's figs 1-2 on a 10° grid: configurations in collision with the ball next to a free one."""
    grid = range(0, 100, 10)
    col = {}
    for j1, j2 in itertools.product(grid, grid):
        q = _q(model, **{f"{finger}_proximal": j1, f"{finger}_medial": j2}, **extra)
        col[j1, j2] = _distance_to_ball(model, geom, q, finger)[0] < 0
    out = []
    for (j1, j2), c in col.items():
        nb = [(j1 + a, j2 + b) for a, b in ((10, 0), (-10, 0), (0, 10), (0, -10)) if (j1 + a, j2 + b) in col]
        if c and any(not col[n] for n in nb):
            out.append((j1, j2))
    return out


def test_thumb_roll_minus_13_self_collisions_among_contacts(utah):
    model, geom = utah
    thumb = _contact_boundary(model, geom, "thumb", {"thumb_roll": -13})
    index = _contact_boundary(model, geom, "index", {})
    assert len(thumb) >= 8 and len(index) >= 8
    palm_side = lambda c: c[0] <= 30  # noqa: E731  (left boundary of the band: palmar contact)
    n_self, palm_palm_self = 0, 0
    for t, i in itertools.product(thumb, index):
        q = _q(model, thumb_roll=-13, thumb_proximal=t[0], thumb_medial=t[1], index_proximal=i[0], index_medial=i[1])
        if _pair_distance(model, geom, q, "thumb", "index") < 0:
            n_self += 1
            palm_palm_self += palm_side(t) and palm_side(i)
    assert n_self > 0               # self-collisions exist among contact configurations
    assert palm_palm_self == 0      # both palmar contacts: never (paper, fig. 3)


# ---------------------------------------------------------------------------- parametric hands
@pytest.mark.parametrize("nf,nj", [(3, 3), (1, 1), (2, 5), (5, 2)])
def test_parametric_hand(tmp_path, nf, nj):
    design = gen.parametric_hand(nf, nj)
    spec_path = gen.write_hand(design, tmp_path / design.name)
    assert spec_path == tmp_path / design.name / f"{design.name}.toml"
    model, geom = _load(spec_path.with_suffix(".urdf"))
    assert model.nq == nf * nj and len(design.fingers) == nf
    spec = tomllib.loads(spec_path.read_text())
    assert spec["root"] == "palm" and len(spec["fingers"]) == nf
    for f in design.fingers:
        lengths = [j.length for j in f.joints if j.type == "pitch"]
        assert sum(lengths) == pytest.approx(0.098)
        assert all(a > b for a, b in zip(lengths, lengths[1:]))
        types = [j.type for j in f.joints]
        assert types == (["roll"] + ["pitch"] * (nj - 1) if nj >= 2 else ["pitch"])
        assert spec["fingers"][f.name] == f.links
    if nf >= 2:
        thumb = design.fingers[0]
        assert thumb.base_xyz[0] == pytest.approx(0.1) and thumb.base_rpy[2] == pytest.approx(math.pi)
    # straight fingers: no two fingers' geometry overlap, and none overlaps the palm
    model_m, geom_m = model, merge_capsules(geom)
    data, gdata = model_m.createData(), pin.GeometryData(geom_m)
    pin.updateGeometryPlacements(model_m, data, geom_m, gdata, np.zeros(model_m.nq))
    frames = [model_m.frames[g.parentFrame] for g in geom_m.geometryObjects]
    for a, b in itertools.combinations(range(len(frames)), 2):
        fa, fb = frames[a].name.split("_")[0], frames[b].name.split("_")[0]
        if fa == fb:
            continue
        d = coal.distance(geom_m.geometryObjects[a].geometry, gdata.oMg[a], geom_m.geometryObjects[b].geometry,
                          gdata.oMg[b], coal.DistanceRequest(), coal.DistanceResult())
        assert d > 0, (frames[a].name, frames[b].name)


def test_shipped_parametric_spec_loads():
    spec = read_hand_spec(DATA / "parametric_3x3" / "parametric_3x3.toml")
    assert spec.urdf.is_file() and list(spec.fingers) == ["f0", "f1", "f2"]


def test_a_hand_spec_edited_in_place_is_read_again(tmp_path):
    """The per-process model cache holds while the spec and its URDF are unchanged on disk."""
    import os
    import shutil

    from cxopt.hand.library import load_hand

    src = Path(__file__).resolve().parents[1] / "cxopt" / "hand" / "data" / "utah_mit"
    for name in ("utah_mit.toml", "utah_mit.urdf"):
        shutil.copy(src / name, tmp_path / name)
    spec = tmp_path / "utah_mit.toml"
    first = load_hand(spec)
    assert load_hand(spec) is first
    text = spec.read_text().replace('contact_links = ["palm", ', 'contact_links = [')
    spec.write_text(text)
    st = spec.stat()
    os.utime(spec, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))   # a new stamp even on coarse clocks
    second = load_hand(spec)
    assert second is not first
    assert "palm" in first.spec.contact_links and "palm" not in second.spec.contact_links
    assert load_hand(spec) is second


def _farthest_point(geometry, M) -> float:
    """Distance [m] from the root of the farthest point of a coal sphere, box or cylinder placed
    at ``M`` (exact for spheres and boxes; the cylinder's rim sampled every degree)."""
    if isinstance(geometry, coal.Sphere):
        return float(np.linalg.norm(M.translation)) + geometry.radius
    if isinstance(geometry, coal.Box):
        corners = np.array(list(itertools.product((-1, 1), repeat=3))) * geometry.halfSide
    else:
        t = np.radians(np.arange(360))
        rim = np.c_[geometry.radius * np.cos(t), geometry.radius * np.sin(t), np.zeros_like(t)]
        corners = np.r_[rim + [0, 0, geometry.halfLength], rim - [0, 0, geometry.halfLength]]
    return float(np.linalg.norm(corners @ M.rotation.T + M.translation, axis=1).max())


@pytest.mark.parametrize("name", ["utah_mit", "allegro", "parametric_3x3"])
def test_the_hand_extent_encloses_its_geometry_at_neutral(name):
    """``HandModel.extent``: a ball about the root that holds every collision shape at the
    neutral configuration, and little more (coal's sphere about each shape's bounding box: within
    1.4 % of the farthest shape point on these hands)."""
    from cxopt.hand.library import load_hand

    hand = load_hand(name)
    data, gdata = hand.model.createData(), pin.GeometryData(hand.collision_model)
    pin.updateGeometryPlacements(hand.model, data, hand.collision_model, gdata, hand.neutral())
    farthest = max(_farthest_point(g.geometry, gdata.oMg[i])
                   for i, g in enumerate(hand.collision_model.geometryObjects))
    assert farthest <= hand.extent <= 1.1 * farthest
    assert 0.1 < hand.extent < 0.3                                   # a hand, in metres


def _farthest_at(hand, q) -> float:
    data, gdata = hand.model.createData(), pin.GeometryData(hand.collision_model)
    pin.updateGeometryPlacements(hand.model, data, hand.collision_model, gdata, q)
    return max(_farthest_point(g.geometry, gdata.oMg[i]) for i, g in enumerate(hand.collision_model.geometryObjects))


@pytest.mark.parametrize("name", ["utah_mit", "allegro", "parametric_3x3"])
def test_the_reach_bound_holds_at_every_configuration(name):
    """``HandModel.reach_bound`` (``cxopt check``'s out-of-reach warning): no collision shape
    gets farther from the root at 500 random configurations within the URDF limits (frozen
    joints moved too) nor at the neutral one; and it is of the hand's size (within 1.4 × the
    farthest sample: the bound ignores the revolute joints' limits, so a thumb that may only
    bend inwards counts as bending outwards too)."""
    from cxopt.hand.library import load_hand

    hand = load_hand(name)
    rng = np.random.default_rng(0)
    lo, hi = hand.model.lowerPositionLimit, hand.model.upperPositionLimit
    samples = [lo + (hi - lo) * rng.random(hand.nq) for _ in range(500)] + [np.clip(np.zeros(hand.nq), lo, hi)]
    farthest = max(_farthest_at(hand, q) for q in samples)
    assert hand.extent <= hand.reach_bound and farthest <= hand.reach_bound <= 1.4 * farthest


def test_the_reach_bound_counts_a_prismatic_joint_stroke(tmp_path):
    """A slider of 50 mm stroke under a revolute finger: the bound grows by the stroke, and the
    slider's far end is within it."""
    from cxopt.hand.model import HandModel
    from cxopt.hand.spec import HandSpec

    limit = '<limit lower="0" upper="1.5" effort="5" velocity="3"/>'
    urdf = f"""<robot name="h">
  <link name="palm"><collision><origin xyz="0 0 -0.01" rpy="0 0 0"/><geometry><box size="0.02 0.02 0.01"/></geometry></collision></link>
  <joint name="j0" type="{{kind}}"><parent link="palm"/><child link="slide"/><axis xyz="1 0 0"/>{{slide}}</joint>
  <link name="slide"><collision><geometry><sphere radius="0.005"/></geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="slide"/><child link="prox"/><origin xyz="0 0 0.01"/><axis xyz="0 1 0"/>{limit}</joint>
  <link name="prox"><collision><origin xyz="0 0 0.02" rpy="0 0 0"/><geometry><cylinder radius="0.007" length="0.03"/></geometry></collision></link>
  <joint name="j2" type="revolute"><parent link="prox"/><child link="dist"/><origin xyz="0 0 0.04" rpy="0 0 0"/><axis xyz="0 1 0"/>{limit}</joint>
  <link name="dist"><collision><geometry><sphere radius="0.008"/></geometry></collision></link>
</robot>"""
    bounds = {}
    for kind, slide in [("prismatic", '<limit lower="-0.01" upper="0.05" effort="5" velocity="3"/>'),
                        ("revolute", limit)]:
        path = tmp_path / f"{kind}.urdf"
        path.write_text(urdf.format(kind=kind, slide=slide))
        hand = HandModel(HandSpec(name="h", urdf=path))
        bounds[kind] = hand.reach_bound
        q = np.array([0.05, 0.0, 0.0]) if kind == "prismatic" else np.zeros(3)
        assert _farthest_at(hand, q) <= hand.reach_bound
    assert bounds["prismatic"] == pytest.approx(bounds["revolute"] + 0.05)


# ---------------------------------------------------------------------------- bad hand specs
_UTAH_SPEC = (DATA / "utah_mit" / "utah_mit.toml").read_text()


@pytest.mark.parametrize("old, new, key, problem", [
    ("frozen = {}", "frozen = 5", "frozen", "must be a table joint name -> value [deg]"),
    ("frozen = {}", 'frozen = ["ring_roll"]', "frozen", "must be a table joint name -> value [deg]"),
    ("frozen = {}", 'frozen = {ring_roll = "10"}', "frozen.ring_roll", "must be a finite number [deg]"),
    ("frozen = {}", "frozen = {ring_roll = nan}", "frozen.ring_roll", "must be a finite number [deg]"),
    ("frozen = {}", "frozen = {ring_roll = 500.0}", "frozen.ring_roll",
     "500 deg is outside the joint's URDF limits [-60, 60] deg"),
    ("frozen = {}", "frozen = {nope = 1.0}", "frozen.nope", "unknown joint 'nope'"),
    ('thumb = ["thumb_roll_link", "thumb_proximal", "thumb_medial", "thumb_distal", "thumb_tip"]', "thumb = []",
     "fingers.thumb", "is empty: give at least one link name"),
    ('thumb = ["thumb_roll_link", "thumb_proximal", "thumb_medial", "thumb_distal", "thumb_tip"]', 'thumb = "thumb_tip"',
     "fingers.thumb", "must be a list of link names"),
    ('thumb = ["thumb_roll_link", "thumb_proximal", "thumb_medial", "thumb_distal", "thumb_tip"]', 'thumb = [1, 2]',
     "fingers.thumb", "must be a list of link names"),
    # fingers that share links (a traceback in the solve's self-collision pairs) or hang below another
    ('thumb = ["thumb_roll_link", "thumb_proximal", "thumb_medial", "thumb_distal", "thumb_tip"]',
     'thumb = ["thumb_roll_link", "thumb_proximal", "thumb_medial", "thumb_distal", "thumb_tip"]\nextra = ["thumb_tip"]',
     "fingers.extra", "link 'thumb_tip' is already in finger thumb"),
    ('thumb = ["thumb_roll_link", "thumb_proximal", "thumb_medial", "thumb_distal", "thumb_tip"]',
     'thumb = ["thumb_roll_link", "thumb_proximal"]\nthumb_end = ["thumb_medial", "thumb_distal", "thumb_tip"]',
     "fingers.thumb_end", "its first link 'thumb_medial' hangs below finger thumb's link 'thumb_proximal'"),
    ("contact_links = ", "contact_links = []", "contact_links", "is empty: give at least one link name"),
    ("contact_links = ", 'contact_links = ["", "palm"]', "contact_links", "must be a list of link names"),
    ('name = "utah_mit"', "name = 3", "name", "must be a non-empty string"),
    ("description = ", "description = 7", "description", "must be a string"),
    ('root = "palm"', "root = 1", "root", "must be a string"),
    # an integer no float holds; paths no file can have (not OSError or ValueError)
    pytest.param("frozen = {}", "frozen = {ring_roll = 1" + "0" * 400 + "}", "frozen.ring_roll",
                 "must be a finite number [deg]", id="frozen-integer-beyond-floats"),
    pytest.param('urdf = "utah_mit.urdf"', f'urdf = "{"a" * 300}.urdf"', "urdf", "File name too long",
                 id="urdf-name-too-long"),
    ('urdf = "utah_mit.urdf"', 'urdf = "utah\\u0000.urdf"', "urdf", "a path cannot hold a NUL byte"),
    ('urdf = "utah_mit.urdf"', 'urdf = "utah_mit.urdf"\npackage_dirs = ["\\u0000"]', "package_dirs[0]",
     "a path cannot hold a NUL byte"),
    pytest.param('urdf = "utah_mit.urdf"', 'urdf = "utah_mit.urdf"\ndeep = ' + "[" * 50_000 + "]" * 50_000, "",
                 "nested too deeply", id="nested-too-deeply"),
])
def test_a_bad_hand_spec_is_one_hand_error(tmp_path, old, new, key, problem):
    """Every key of a hand spec has its type checked: a HandError naming the spec and the key
    (the line of the shipped spec that starts with ``old`` becomes ``new``)."""
    import shutil

    from cxopt.hand.library import load_hand

    shutil.copy(UTAH, tmp_path / "utah_mit.urdf")
    lines = _UTAH_SPEC.splitlines()
    (i,) = [k for k, line in enumerate(lines) if line.startswith(old)]
    lines[i] = new
    spec = tmp_path / "utah_mit.toml"
    spec.write_text("\n".join(lines) + "\n")
    with pytest.raises(HandError) as err:
        load_hand(spec)
    assert err.value.path == str(spec) and err.value.key == key
    assert problem in err.value.problem


def test_a_hand_spec_that_is_not_utf8_is_one_hand_error(tmp_path):
    spec = tmp_path / "h.toml"
    spec.write_bytes(_UTAH_SPEC.encode().replace(b"# links allowed", b"# \xff links allowed"))
    with pytest.raises(HandError) as err:
        read_hand_spec(spec)
    assert err.value.key == "" and "not UTF-8 text (byte 0xff on line 6)" in err.value.problem


def test_a_frozen_joint_at_its_limit_loads(tmp_path):
    import shutil

    from cxopt.hand.library import load_hand

    shutil.copy(UTAH, tmp_path / "utah_mit.urdf")
    spec = tmp_path / "utah_mit.toml"
    spec.write_text(_UTAH_SPEC.replace("frozen = {}", "frozen = {ring_roll = -60.0}"))
    hand = load_hand(spec)
    assert hand.frozen["ring_roll"] == pytest.approx(math.radians(-60))
