"""Physics hold test (cxopt.sim) and ``cxopt validate``."""

from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import numpy as np
import pytest

from cxopt.sim._mujoco import MissingExtraError, import_mujoco

try:
    import_mujoco()                # sets MUJOCO_GL for headless rendering before MuJoCo's import
except MissingExtraError:
    pytest.skip("the sim extra (mujoco) is not installed", allow_module_level=True)

import cxopt.cli as cli  # noqa: E402
from cxopt.errors import InputError, ResultFileError  # noqa: E402
from cxopt.grasp import write_grasps  # noqa: E402
from cxopt.hand.library import load_hand  # noqa: E402
from cxopt.sim import HoldParams, hold_test  # noqa: E402
from cxopt.sim.batch import params_with, summarize  # noqa: E402
from cxopt.sim.convex import convex_pieces, mesh_volume  # noqa: E402
from cxopt.sim.fixture import ball_grasp  # noqa: E402
from cxopt.sim.mjcf import build_model  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
TIPS = ["link_3.0_tip", "link_7.0_tip", "link_11.0_tip", "link_15.0_tip"]
FAST = HoldParams(squeeze_time=0.05, settle_time=0.05, force_time=0.1)   # only for "builds and runs"


@pytest.fixture(scope="module")
def allegro():
    return load_hand("allegro")


@pytest.fixture(scope="module")
def good(allegro):
    """Four Allegro fingertips on a 3 cm ball (constructed by IK, contacts within 0.1 mm)."""
    g = ball_grasp(allegro, TIPS, 0.03, [0.11, 0.02, 0.03])
    assert g.solver["residual"] < 1e-4
    return g


def peanut_obj(path, scale=0.02):
    """A closed, non-convex peanut mesh (waist at z = 0) written as OBJ; returns (V, F)."""
    import trimesh

    m = trimesh.creation.icosphere(3, 1.0)
    V = m.vertices.copy()
    w = 0.3 + 0.7 * V[:, 2] ** 2
    V = np.c_[V[:, 0] * w, V[:, 1] * w, 1.6 * V[:, 2]] * scale
    trimesh.Trimesh(V, m.faces).export(path)
    return V, m.faces


# ------------------------------------------------------------------------------ protocol
def test_constructed_grasp_holds(good):
    r = hold_test(good)
    assert r.passed and r.status == "held"
    assert [d.direction for d in r.directions] == ["+x", "-x", "+y", "-y", "+z", "-z"]
    assert all(d.passed for d in r.directions)
    assert r.penetration < 1e-3 and r.squeeze_contacts == len(good.contacts)


def test_utah_mit_grasp_holds():
    hand = load_hand("utah_mit")
    g = ball_grasp(hand, ["thumb_distal", "index_distal", "middle_distal", "ring_distal"], 0.03, [0.06, 0.0, 0.06])
    assert hold_test(g).passed


def test_open_hand_with_payload_away_fails(allegro, good):
    g = copy.deepcopy(good)
    g.joints = dict(zip(allegro.joint_names, map(float, allegro.neutral())))
    g.objects[0]["position"] = [0.3, 0.0, 0.0]
    g.contacts = []
    r = hold_test(g)
    assert not r.passed and r.status == "dropped" and r.squeeze_contacts == 0 and r.squeeze == "none"
    far = [d.displacement > 1.0 for d in r.directions]         # free flight: ½·10 m/s²·(2 s)² = 20 m,
    assert sum(far) == 5 and all(d.displacement > 0.05 for d in r.directions)   # but −x hits the hand


def test_deep_penetration_is_rejected(good):
    g = copy.deepcopy(good)
    g.objects[0]["size"] = [0.03 + 0.015]                      # every fingertip 15 mm inside
    r = hold_test(g)
    assert not r.passed and r.status == "penetration"
    assert r.penetration == pytest.approx(0.015, abs=1e-3) and not r.directions


def test_shallow_penetration_single_finger_drops(allegro):
    g = ball_grasp(allegro, ["link_15.0_tip"], 0.03, [0.11, 0.02, 0.03], depth=-0.005)
    r = hold_test(g)
    assert 0.004 < r.penetration < 0.01                          # not rejected by the 1 cm rule ...
    assert not r.passed and r.status == "dropped"                 # ... but one thumb cannot hold it


def test_squeeze_presses_contacts_inward(good):
    """Normals: every contact point moves inward; balanced: ``squeeze_depth`` on average."""
    import mujoco

    from cxopt.sim.hold import _contacts, squeeze_delta

    sm = build_model(good)
    d = mujoco.MjData(sm.model)
    d.qpos[:] = sm.initial_qpos()
    mujoco.mj_forward(sm.model, d)
    contacts = _contacts(mujoco, sm, d, good, HoldParams(), None)
    jacp = np.zeros((3, sm.model.nv))
    push = {}
    for kind in ("normals", "balanced"):
        dq, how = squeeze_delta(mujoco, sm, d, contacts, good, HoldParams(squeeze=kind))
        assert how == kind
        push[kind] = []
        for body, point, normal, _ in contacts:
            mujoco.mj_jac(sm.model, d, jacp, None, point, body)
            push[kind].append(-(jacp[:, sm.dofadr] @ dq) @ normal)
    assert min(push["normals"]) > 1e-4                          # each contact point moves into the payload
    assert np.mean(push["balanced"]) == pytest.approx(0.003)
    assert hold_test(good).squeeze == "balanced"


@pytest.mark.parametrize("name", ["solver_allegro_two_spheres.jsonl", "solver_paper_utah_mit_sphere.jsonl",
                                  "solver_allegro_box.jsonl"])
def test_the_grasp_files_squeeze_pose_is_the_hold_tests(name):
    """The ``squeeze`` record (Pinocchio) is the hold test's target (MuJoCo's Jacobians, its
    clip), its internal forces balance each payload, and the committed files carry it current."""
    import mujoco

    from cxopt.grasp import read_grasps
    from cxopt.sim.hold import _contacts, squeeze_delta
    from cxopt.sim.squeeze_pose import squeeze_record

    for g in read_grasps(REPO / "results" / "physics" / name):
        sm = build_model(g)
        d = mujoco.MjData(sm.model)
        d.qpos[:] = sm.initial_qpos()
        mujoco.mj_forward(sm.model, d)
        dq, how = squeeze_delta(mujoco, sm, d, _contacts(mujoco, sm, d, g, HoldParams(), None), g, HoldParams())
        lo, hi = sm.model.actuator_ctrlrange.T
        rec = squeeze_record(load_hand(g.hand), g)
        assert rec["kind"] == how == "balanced"
        np.testing.assert_allclose([rec["joints"][j] for j in sm.joints], np.clip(sm.q0 + dq, lo, hi), atol=1e-12)
        assert g.squeeze["kind"] == rec["kind"] and g.squeeze["f_min"] == rec["f_min"]
        assert g.squeeze["scales"] == pytest.approx(rec["scales"], rel=1e-9)
        np.testing.assert_allclose([g.squeeze["joints"][j] for j in sm.joints],
                                   [rec["joints"][j] for j in sm.joints], atol=1e-9)
        for obj in g.objects:
            mine = [(c, f) for c, f in zip(g.contacts, rec["internal_forces"]) if c.object == obj["name"]]
            f = np.array([f for _, f in mine])
            r = np.array([c.point for c, _ in mine]) - obj["position"]
            np.testing.assert_allclose(f.sum(0), 0, atol=1e-6)
            np.testing.assert_allclose(np.cross(r, f).sum(0), 0, atol=1e-7)
            assert min(-f[k] @ c.normal for k, (c, _) in enumerate(mine)) > rec["f_min"] - 1e-6


def test_model_matches_grasp(good, allegro):
    """MuJoCo's bodies sit where Pinocchio puts the URDF links; payload mass and friction as in the file."""
    import mujoco
    import pinocchio as pin

    sm = build_model(good)
    m = sm.model
    d = mujoco.MjData(m)
    d.qpos[:] = sm.initial_qpos()
    mujoco.mj_forward(m, d)
    data = allegro.model.createData()
    pin.framesForwardKinematics(allegro.model, data, good.q(allegro.joint_names))
    for link in TIPS:
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, link)
        np.testing.assert_allclose(d.xpos[b], data.oMf[allegro.model.getFrameId(link)].translation, atol=1e-9)
    assert m.body_mass[sm.payload_bodies[0]] == pytest.approx(good.objects[0]["mass"])
    assert np.all(m.geom_friction[:, 0] == pytest.approx(good.friction))
    assert np.all(m.geom_friction[:, 1] == pytest.approx(0.02))
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert m.nu == len(allegro.joint_names) and np.allclose(m.actuator_gainprm[:, 0], HoldParams().kp)


SHAPES = {
    "sphere": {"size": [0.03]},
    "box": {"size": [0.02, 0.025, 0.03]},
    "cylinder": {"size": [0.025, 0.03]},
    "capsule": {"size": [0.02, 0.02]},
    "ellipsoid": {"size": [0.03, 0.025, 0.02]},
    "polytope": {"size": [], "vertices": [[0.03, 0, 0], [-0.03, 0, 0], [0, 0.03, 0], [0, -0.03, 0],
                                          [0, 0, 0.03], [0, 0, -0.03]]},
    "mesh": {"size": [], "scale": 1.0},
}


@pytest.mark.parametrize("shape", list(SHAPES))
def test_every_payload_shape_builds_and_simulates(shape, good, tmp_path):
    g = copy.deepcopy(good)
    obj = g.objects[0]
    obj.update(shape=shape, quaternion=[0.9238795, 0.3826834, 0.0, 0.0], **copy.deepcopy(SHAPES[shape]))
    if shape == "mesh":
        peanut_obj(tmp_path / "peanut.obj")
        obj["mesh"] = str(tmp_path / "peanut.obj")
    sm = build_model(g, FAST)
    assert sm.model.body_mass[sm.payload_bodies[0]] == pytest.approx(obj["mass"])
    if shape == "mesh":
        assert len(sm.payload_geoms[0]) > 1 and sm.mesh_excess[0] < 0.05
    r = hold_test(g, FAST)
    assert r.status in ("held", "dropped", "penetration")
    assert np.isfinite(r.penetration)
    if r.status != "penetration":
        assert len(r.directions) == 6 and all(np.isfinite(d.displacement) for d in r.directions)


def test_two_payloads(good):
    g = copy.deepcopy(good)
    g.objects.append({**g.objects[0], "name": "ball2", "position": [0.3, 0.0, 0.0]})
    sm = build_model(g, FAST)
    assert len(sm.payload_bodies) == 2
    assert not hold_test(g, FAST).passed                        # the second ball floats away


def test_bad_grasp_inputs(good):
    g = copy.deepcopy(good)
    g.objects[0]["size"] = [-0.03]
    with pytest.raises(ResultFileError, match="size"):
        build_model(g)
    g = copy.deepcopy(good)
    g.joints.pop("joint_0.0")
    with pytest.raises(ResultFileError, match="joint_0.0"):
        build_model(g)
    g = copy.deepcopy(good)
    g.objects[0].update(shape="mesh", mesh="/nonexistent.obj")
    with pytest.raises(ResultFileError, match="mesh"):
        build_model(g)


@pytest.mark.parametrize("change, key, says", [
    (lambda g: g.joints.update({"joint_1.0": 100.0}), "joints.joint_1.0", "100 rad is outside the URDF limits"),
    (lambda g: g.joints.update({"joint_1.0": -0.196 - 1e-4}), "joints.joint_1.0", "outside the URDF limits"),
    (lambda g: setattr(g, "frame", "nosuch_frame"), "frame", "is not the root link 'palm_link'"),
])
def test_a_grasp_the_urdf_rules_out_is_not_simulated(good, tmp_path, run_cli, change, key, says):
    """A joint outside its URDF limits (by more than JOINT_LIMIT_TOL) or a frame that is not the
    URDF's root link: the hold test refuses the grasp, and ``cxopt validate`` says so in one
    line naming the grasp before simulating any grasp of the file."""
    bad = copy.deepcopy(good)
    change(bad)
    with pytest.raises(ResultFileError) as err:
        build_model(bad)
    assert err.value.key == key and says in err.value.problem
    path = write_grasps(tmp_path / "g.jsonl", [good, bad])
    code, out, err = run_cli("validate", path)
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert err.startswith(f"cxopt validate: error: {path}: grasp 1: {key}: ") and says in err
    assert "grasp 0" not in err                      # no progress line: nothing was simulated


def test_a_continuous_joint_in_the_urdf_is_one_line(good, tmp_path, run_cli):
    """A grasp whose URDF has a continuous joint (MuJoCo's servo needs a range; the hand model
    refuses it too): ``cxopt validate`` says so in one line naming the URDF and the joint."""
    from pathlib import Path as P

    urdf = tmp_path / "hand.urdf"
    text = P(good.hand_urdf).read_text()
    assert 'name="joint_1.0" type="revolute"' in text
    urdf.write_text(text.replace('name="joint_1.0" type="revolute"', 'name="joint_1.0" type="continuous"'))
    bad = copy.deepcopy(good)
    bad.hand_urdf = str(urdf)
    code, out, err = run_cli("validate", write_grasps(tmp_path / "g.jsonl", [bad]))
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert str(urdf) in err and "joint joint_1.0" in err and "continuous" in err


def test_joints_at_their_urdf_limits_pass(good, allegro):
    """At a limit, or beyond it by less than JOINT_LIMIT_TOL (a solver's bound, a JSON round
    trip), a joint is fine."""
    from cxopt.grasp_hand import JOINT_LIMIT_TOL, check_grasp_hand

    g = copy.deepcopy(good)
    g.frame = allegro.root
    for k, name in enumerate(allegro.joint_names):
        g.joints[name] = float(allegro.lower[k] - 0.5 * JOINT_LIMIT_TOL if k % 2 else allegro.upper[k])
    check_grasp_hand(g)
    build_model(g)


def test_convex_pieces_of_a_peanut(tmp_path):
    """The pieces cover the solid, their hulls reach at most ~0.2 mm outside its surface (checked
    on 20 000 fresh points a hull), where one hull alone reaches more than 3 mm out at the waist."""
    from scipy.spatial import ConvexHull, Delaunay

    from cxopt.geometry.mesh import TriangleMesh

    V, F = peanut_obj(tmp_path / "p.obj")
    mesh = TriangleMesh(tmp_path / "p.obj")
    dec = convex_pieces(V, F, mesh.sd)
    assert len(dec.pieces) > 1 and dec.deviation <= 2e-4
    assert sum(dec.volumes) >= mesh_volume(V, F) and dec.excess < 0.01
    rng = np.random.default_rng(1)
    inside = rng.uniform(V.min(axis=0), V.max(axis=0), (20000, 3))
    inside = inside[mesh.sd(inside) < 0]
    covered = np.zeros(len(inside), bool)
    for P in dec.pieces:
        covered |= Delaunay(P).find_simplex(inside) >= 0
    assert covered.all()
    worst = 0.0
    for P in dec.pieces:
        h = ConvexHull(P)
        tri = P[h.simplices]
        area = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
        k = rng.choice(len(tri), 20000, p=area / area.sum())
        u, v = rng.random((2, 20000))
        u, v = np.where(u + v > 1, 1 - u, u), np.where(u + v > 1, 1 - v, v)
        pts = tri[k, 0] + u[:, None] * (tri[k, 1] - tri[k, 0]) + v[:, None] * (tri[k, 2] - tri[k, 0])
        worst = max(worst, float(mesh.sd(pts).max()))
    assert worst < 3e-4
    assert convex_pieces(V, F, mesh.sd, max_pieces=1).deviation > 3e-3   # one hull bridges the waist


def test_contact_settings_are_dexgraspbenchs(good):
    """impratio 10, two no-slip iterations and stiff hand contacts, as DexGraspBench's model."""
    sm = build_model(good)
    m = sm.model
    assert m.opt.impratio == 10.0 and m.opt.noslip_iterations == 2
    hand = np.array(sm.hand_geoms)
    np.testing.assert_allclose(m.geom_solref[hand, :2], [[0.005, 1.0]] * len(hand))
    np.testing.assert_allclose(m.geom_solimp[hand, :3], [[0.5, 0.99, 0.0001]] * len(hand))
    p = params_with(["hand_solref=0.01,1", "noslip_iterations=0"])
    assert p.hand_solref == (0.01, 1.0) and p.noslip_iterations == 0
    with pytest.raises(InputError, match="2 comma-separated"):
        params_with(["hand_solref=0.01"])


def test_urdf_joint_friction_is_replaced(good):
    """The Allegro URDF's <dynamics friction> (5–12 N·m) would lock the 5 N·m/rad servos."""
    sm = build_model(good)
    assert np.all(sm.model.dof_frictionloss[sm.dofadr] == 0.0)
    sm = build_model(good, HoldParams(joint_frictionloss=0.01))
    assert np.allclose(sm.model.dof_frictionloss[sm.dofadr], 0.01)


def test_params_overrides():
    p = params_with(["kp=7", "gravity=true", "condim=3", "squeeze=normals"])
    assert p.kp == 7.0 and p.gravity is True and p.condim == 3 and p.squeeze == "normals"
    assert HoldParams().squeeze == "balanced"
    for bad in (["kp"], ["nope=1"], ["kp=x"], ["kp=-1"], ["squeeze=1"]):
        with pytest.raises(InputError):
            params_with(bad)


@pytest.mark.parametrize("item", ["timestep=0", "timestep=0.1", "noslip_iterations=99999999999999999999",
                                  "noslip_iterations=-1", "force_time=0", "impratio=0", "hand_solimp=5,9,0",
                                  "hand_solimp=0.9,0.5,0.001", "hand_solimp=0.5,0.99,0", "hand_solref=0,1",
                                  "condim=2", "kp=0", "settle_time=-1", "squeeze_time=1e9", "kv=inf", "max_rotation_deg=0"])
def test_params_out_of_range_name_the_key(item):
    """Each field within its range (HoldParams' docstring): one clear error naming it, not a
    ZeroDivisionError, a MuJoCo TypeError or a silently meaningless test."""
    key = item.partition("=")[0]
    with pytest.raises(InputError) as err:
        params_with([item])
    assert err.value.key == key and err.value.path == "--set"


def test_the_default_params_are_in_range():
    from cxopt.sim.params import check_params

    assert check_params(HoldParams()) == HoldParams()
    p = params_with(["timestep=0.002", "noslip_iterations=0", "hand_solimp=0.9,0.95,0.001", "squeeze_time=0"])
    assert p.timestep == 0.002 and p.noslip_iterations == 0 and p.hand_solimp == (0.9, 0.95, 0.001)


@pytest.mark.parametrize("field, value, message", [
    ("noslip_iterations", 2.5, "must be a whole number, got 2.5"),      # MuJoCo's TypeError in the test
    ("noslip_iterations", True, "must be a whole number, got True"),
    ("condim", 4.0, "must be a whole number, got 4.0"),
    ("gravity", 1, "must be true or false, got 1"),
    ("kp", "5", "must be a number, got '5'"),
    ("hand_solref", (0.01,), "must be 2 numbers"),
    ("squeeze", "tight", "must be one of balanced, normals, file, got 'tight'"),
    ("approach", "open", "must be one of none, pregrasp, got 'open'"),
])
def test_params_of_the_wrong_type_are_one_input_error(field, value, message):
    """HoldParams built in Python are checked as ``--set`` values are (they were accepted, and the
    hold test then failed in MuJoCo or took the value for something else)."""
    from cxopt.sim.params import check_params

    with pytest.raises(InputError, match=f"{field}: {re.escape(message)}"):
        check_params(HoldParams(**{field: value}), "params")


def test_the_hold_test_checks_its_params(good):
    with pytest.raises(InputError, match="params: noslip_iterations: must be a whole number"):
        hold_test(good, HoldParams(noslip_iterations=2.5))


def test_validate_cli_bad_set_is_one_line_exit_2(good, tmp_path, run_cli):
    path = write_grasps(tmp_path / "g.jsonl", [good])
    code, out, err = run_cli("validate", path, "--set", "timestep=0")
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and "--set: timestep:" in err


def test_summary_rates():
    recs = [{"instance": "a", "verified": True, "passed": True, "status": "held", "wall_time": 1.0},
            {"instance": "a", "verified": False, "passed": False, "status": "dropped", "wall_time": 1.0},
            {"instance": "b", "verified": True, "passed": False, "status": "penetration", "wall_time": 1.0}]
    s = summarize(recs)
    assert s["instances"]["a"]["success_rate"] == 0.5 and s["instances"]["a"]["verified_success_rate"] == 1.0
    assert s["total"]["passed"] == 1 and s["instances"]["b"]["statuses"] == {"penetration": 1}


# ------------------------------------------------------------------------------ CLI
@pytest.fixture
def run_cli(monkeypatch, capsys):
    monkeypatch.setattr(cli, "SUBCOMMANDS", ("validate", "show"))   # independent of other subcommands

    def run(*argv):
        code = cli.main(list(map(str, argv)))
        out = capsys.readouterr()
        return code, out.out, out.err

    return run


def test_the_files_squeeze_pose_drives_the_test_when_asked(good, tmp_path, run_cli):
    """``squeeze=file`` presses with the file's ``squeeze.joints``: on cxopt's files the same test as
    the balanced squeeze; a file without the record, or missing a joint, is the file's error."""
    from cxopt.grasp import read_grasps

    g = read_grasps(REPO / "results" / "physics" / "solver_paper_utah_mit_sphere.jsonl")[0]
    mine, theirs = hold_test(g, HoldParams(squeeze="file")), hold_test(g)
    assert (mine.squeeze, theirs.squeeze) == ("file", "balanced")
    assert mine.status == theirs.status
    assert mine.settle_displacement == pytest.approx(theirs.settle_displacement, abs=1e-6)
    path = write_grasps(tmp_path / "g.jsonl", [good])                    # built by hand: no squeeze record
    code, _, err = run_cli("validate", path, "--set", "squeeze=file")
    assert code == 2 and "squeeze.joints" in err and len(err.strip().splitlines()) == 1
    bad = copy.deepcopy(g)
    del bad.squeeze["joints"]["index_roll"]
    code, _, err = run_cli("validate", write_grasps(tmp_path / "b.jsonl", [g, bad]), "--set", "squeeze=file")
    assert code == 2 and "grasp 1: squeeze.joints.index_roll" in err and "missing" in err
    assert "grasp 0" not in err.replace("grasp 1", "")            # refused before simulating grasp 0


def test_an_approach_from_the_pregrasp_closes_the_hand_first(good, tmp_path, run_cli):
    """``approach=pregrasp`` starts the hand at the file's open pregrasp pose and closes it to the
    grasp before the squeeze: an Allegro ball grasp still holds, having moved the ball no more
    than the squeeze does; ``cxopt validate`` skips and counts the grasps without a pregrasp, and
    a file with none is one line, exit 2."""
    from cxopt.grasp import read_grasps
    from cxopt.sim.hold import settle

    grasps = read_grasps(REPO / "results" / "physics" / "solver_allegro_sphere.jsonl")
    g = next(x for x in grasps if x.pregrasp.get("joints"))
    st, first = settle(g, HoldParams(approach="pregrasp"))
    q_open = np.array([g.pregrasp["joints"][j] for j in st.sm.joints])
    assert np.max(np.abs(q_open - st.sm.q0)) > 0.01                   # it did start open
    mine, theirs = hold_test(g, HoldParams(approach="pregrasp")), hold_test(g)
    assert mine.status == theirs.status == "held"
    assert mine.settle_displacement < 2e-3
    without = copy.deepcopy(g)
    without.pregrasp = {**g.pregrasp, "joints": None, "reason": "at a 2.5 mm retreat: test"}
    path = write_grasps(tmp_path / "g.jsonl", [without, g])
    code, out, _ = run_cli("validate", path, "--set", "approach=pregrasp", "--json")
    doc = json.loads(out)["files"][0]
    assert code == 0 and [r["index"] for r in doc["records"]] == [1] and doc["skipped"]["no_pregrasp"] == 1
    code, _, err = run_cli("validate", write_grasps(tmp_path / "none.jsonl", [without]), "--set", "approach=pregrasp")
    assert code == 2 and "pregrasp" in err and len(err.strip().splitlines()) == 1



def test_an_approach_moves_the_wrist_back_from_the_pregrasp(good):
    """A pregrasp ``wrist`` moves the hand root (a MuJoCo mocap body then) by it at the start of
    the approach and back to its place on the way: the hand 1 cm back from the ball, open, still
    closes to a grasp that holds, and the root ends where it is fixed without a wrist; moved
    so that a fingertip starts at the ball's centre instead, the hand knocks the ball away."""
    from cxopt.sim.hold import settle

    g = copy.deepcopy(good)
    ball = np.asarray(g.objects[0]["position"], float)
    g.pregrasp = {"joints": dict(g.joints), "wrist": (-0.01 * ball / np.linalg.norm(ball)).tolist()}
    st, _ = settle(g, HoldParams(approach="pregrasp"))
    assert st.sm.root_mocap >= 0 and np.allclose(st.data.mocap_pos[st.sm.root_mocap], 0.0)
    assert build_model(g).root_mocap == -1                      # fixed unless approaching with a wrist
    assert hold_test(g, HoldParams(approach="pregrasp")).passed
    tip = next(c.point for c in g.contacts if c.link == TIPS[0])
    g.pregrasp["wrist"] = (ball - np.asarray(tip)).tolist()
    knocked = hold_test(g, HoldParams(approach="pregrasp"))
    assert not knocked.passed and knocked.settle_displacement > 5e-3

def test_validate_cli(good, tmp_path, run_cli):
    path = write_grasps(tmp_path / "g.jsonl", [good])
    code, out, _ = run_cli("validate", path, "--json", "--out", tmp_path / "v.json", "--figure", tmp_path / "s.png")
    assert code == 0
    doc = json.loads(out)
    assert doc == json.loads((tmp_path / "v.json").read_text())
    assert doc["files"][0]["records"][0]["status"] == "held"
    assert doc["files"][0]["summary"]["instances"]["constructed"]["success_rate"] == 1.0
    assert doc["params"]["kp"] == HoldParams().kp and doc["mujoco"] == import_mujoco().__version__
    assert (tmp_path / "s.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_validate_skips_task_errors_of_a_batch_file(good, tmp_path, run_cli):
    """A batch file's placeholder lines (a task that errored; the older line of a task run again)
    are never simulated, and are counted."""
    from cxopt.batch.tasks import Task
    from cxopt.batch.work import failure_line, instance_of, task_section

    tasks = [Task("constructed", "constructed", "optimal", 3, 0, i) for i in range(3)]
    inst = instance_of("paper_utah_mit_sphere")                 # any instance makes a placeholder

    def solved(task):
        return {**good.to_dict(), "task": task_section(task, "done", 1.0, "w")}

    lines = [solved(tasks[0]), failure_line(inst, tasks[1], "error", "boom", 0.1, "w"),
             failure_line(inst, tasks[2], "timeout", "slow", 9.0, "w"), solved(tasks[2])]
    path = tmp_path / "batch.jsonl"
    path.write_text("".join(json.dumps(d) + "\n" for d in lines))
    code, out, err = run_cli("validate", path, "--json")
    assert code == 0
    (f,) = json.loads(out)["files"]
    assert [r["index"] for r in f["records"]] == [0, 3] and {r["status"] for r in f["records"]} == {"held"}
    assert f["skipped"] == {"task_errors": 1, "superseded": 1, "no_pregrasp": 0}
    assert f["summary"]["total"]["grasps"] == 2 and "dropped" not in f["summary"]["total"]["statuses"]
    assert "grasp 1 " not in err and "grasp 2 " not in err
    code, out, err = run_cli("validate", path, "--index", "1", "--quiet")   # as cxopt show: no grasp there
    assert code == 2 and out == "" and err.strip().splitlines() == [
        f"cxopt validate: error: {path}: no grasp left to test (1 task error skipped)"]
    errors_only = tmp_path / "errors.jsonl"
    errors_only.write_text("".join(json.dumps(d) + "\n" for d in lines[1:3]))
    code, out, err = run_cli("validate", errors_only, "--quiet")
    assert code == 2 and out == "" and err.strip().splitlines() == [
        f"cxopt validate: error: {errors_only}: no grasp left to test (2 task errors skipped)"]
    code, out, err = run_cli("validate", errors_only, path, "--quiet", "--json")   # with another file: a note
    assert code == 0 and [f["file"] for f in json.loads(out)["files"]] == [str(path)]
    assert err.strip().splitlines() == [f"cxopt validate: note: {errors_only}: no grasp left to test "
                                        "(2 task errors skipped): skipped"]


def test_show_and_trace_refuse_what_is_no_grasp(good, tmp_path, run_cli, capsys):
    """``cxopt show --index`` on a batch task's error line, and trace times outside the push."""
    from cxopt.batch.tasks import Task
    from cxopt.batch.work import failure_line, instance_of
    from cxopt.sim.trace import main as trace_main

    task = Task("constructed", "constructed", "optimal", 1, 0, 0)
    path = tmp_path / "batch.jsonl"
    path.write_text(json.dumps(failure_line(instance_of("paper_utah_mit_sphere"), task, "error", "boom", 0.1, "w")) + "\n")
    code, out, err = run_cli("show", path, "--index", "0", "--out", tmp_path / "s.png")
    assert code == 2 and "task" in err and len(err.strip().splitlines()) == 1
    code, out, err = run_cli("show", path, "--out", tmp_path / "s.png")
    assert code == 2 and "no grasps" in err
    grasp_file = write_grasps(tmp_path / "g.json", [good])
    for times in ("-5,80", "80,2500"):
        assert trace_main([str(grasp_file), f"--times={times}"]) == 2
        assert "must lie in the push" in capsys.readouterr().err
    assert trace_main([str(path), "--index", "0"]) == 2
    assert "not a grasp" in capsys.readouterr().err


def test_a_mesh_that_is_not_closed_is_the_grasp_files_error(good, tmp_path):
    import trimesh

    m = trimesh.creation.icosphere(2, 0.03)
    trimesh.Trimesh(m.vertices, m.faces[1:]).export(tmp_path / "open.obj")     # one face missing
    g = copy.deepcopy(good)
    g.objects[0].update(shape="mesh", mesh=str(tmp_path / "open.obj"), size=[], scale=1.0)
    with pytest.raises(ResultFileError) as err:
        build_model(g, source="g.json")
    assert err.value.path == "g.json" and err.value.key == "objects[0].mesh" and "open.obj" in err.value.problem


def test_hold_stats_of_a_validate_file(good, allegro, tmp_path, run_cli, capsys):
    """``python -m cxopt.sim.stats`` reads the validate file and the grasp files it names."""
    from cxopt.sim.stats import hold_stats, main as stats_main

    strong, weak = copy.deepcopy(good), copy.deepcopy(good)
    strong.quality = {**good.quality, "value": 0.3}
    weak.quality = {**good.quality, "value": 0.01}
    weak.joints = dict(zip(allegro.joint_names, map(float, allegro.neutral())))   # an open hand: drops
    for g in (strong, weak):
        g.verification = {**(good.verification or {}), "max_penetration": 0.0}
    path = write_grasps(tmp_path / "g.jsonl", [strong, weak])
    assert run_cli("validate", path, "--out", tmp_path / "v.json")[0] == 0
    s = hold_stats(tmp_path / "v.json")
    assert s.q_held == [0.3] and s.q_dropped == [0.01]
    assert s.best_held == {"constructed": (True, 0.3)}
    assert len(s.depth_gap) == 2 and abs(s.depth_gap[0]) < 1e-4   # contacts within 0.1 mm of the ball
    assert stats_main([str(tmp_path / "v.json")]) == 0
    assert "held 1 of 2" in capsys.readouterr().out
    doc = json.loads((tmp_path / "v.json").read_text())
    doc["files"][0]["file"] = "g.jsonl"                 # relative to the validate file's folder
    del doc["files"][0]["records"][1]["passed"]
    (tmp_path / "rel.json").write_text(json.dumps(doc))
    with pytest.raises(ResultFileError, match=r"records\[1\]\.passed"):
        hold_stats(tmp_path / "rel.json")
    (tmp_path / "bad.json").write_text("[1, 2]")
    for bad in (tmp_path / "bad.json", tmp_path / "missing.json"):
        assert stats_main([str(bad)]) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and str(bad) in err
    good_doc = json.loads((tmp_path / "v.json").read_text())
    for n, (mutate, key) in enumerate([
            (lambda d: d["files"][0].update(records=5), "files[0].records"),
            (lambda d: d["files"][0]["records"][1].update(directions={"+x": 5}), "files[0].records[1].directions.+x"),
            (lambda d: d["files"][0]["records"][1].update(directions=[1]), "files[0].records[1].directions"),
            (lambda d: d["files"][0]["records"][0].update(penetration="deep"), "files[0].records[0].penetration")]):
        doc = copy.deepcopy(good_doc)
        mutate(doc)
        bad = tmp_path / f"bad{n}.json"
        bad.write_text(json.dumps(doc))
        assert stats_main([str(bad)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"{bad}: {key}:" in err[0]
    (tmp_path / "bin.json").write_bytes(b'{"files": "\xff"}')
    assert stats_main([str(tmp_path / "bin.json")]) == 2
    assert "not UTF-8 text" in capsys.readouterr().err
    null_q = copy.deepcopy(strong)
    null_q.quality = {**strong.quality, "value": None}
    write_grasps(tmp_path / "g.jsonl", [null_q, weak])
    assert stats_main([str(tmp_path / "v.json")]) == 0           # another planner's grasp: no Q, left out
    assert "held 0 of 1 (1 tested grasps without a Q left out)" in capsys.readouterr().out


def test_validate_cli_errors(good, tmp_path, run_cli):
    path = write_grasps(tmp_path / "g.json", [good])
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    g = copy.deepcopy(good)
    g.quality = {**g.quality, "friction_edges": "eight"}
    edges = write_grasps(tmp_path / "edges.json", [g])
    for argv in (["validate", tmp_path / "missing.json"], ["validate", bad], ["validate", path, "--index", "3"],
                 ["validate", path, "--set", "kp=abc"], ["validate", path, "--set", "squeeze=sideways"],
                 ["validate", edges]):
        code, out, err = run_cli(*argv)
        assert code == 2 and out == ""
        assert len(err.strip().splitlines()) == 1 and err.startswith("cxopt validate: error:")


def test_hand_self_collision_option(good):
    """With hand–hand contacts on, URDF artefacts (palm box over the finger bases) are excluded."""
    assert hold_test(good, HoldParams(hand_self_collision=True)).passed


def test_contacts_detected_when_the_file_has_none(good):
    """Without contacts in the file the squeeze uses MuJoCo's: same links, same outward normals."""
    import mujoco

    from cxopt.sim.hold import _contacts

    g = copy.deepcopy(good)
    g.contacts = []
    sm = build_model(g)
    d = mujoco.MjData(sm.model)
    d.qpos[:] = sm.initial_qpos()
    mujoco.mj_forward(sm.model, d)
    found = {sm.model.body(b).name: n for b, _, n, _ in _contacts(mujoco, sm, d, g, HoldParams(), None)}
    for c in good.contacts:
        if c.link in TIPS:
            assert found[c.link] @ np.asarray(c.normal) > 0.99
    assert hold_test(g).passed


def test_validate_json_is_strict_for_rejected_grasps(good, tmp_path, run_cli):
    g = copy.deepcopy(good)
    g.objects[0]["size"] = [0.045]                                  # rejected: no displacements
    path = write_grasps(tmp_path / "g.json", [g])
    code, out, _ = run_cli("validate", path, "--json")
    rec = json.loads(out, parse_constant=lambda c: pytest.fail(f"non-standard JSON {c}"))["files"][0]["records"][0]
    assert code == 0 and rec["status"] == "penetration" and rec["worst_displacement"] is None


def test_verified_solver_grasp_holds():
    """A grasp that cxopt solve verifies on the shipped Allegro instance holds in physics."""
    from cxopt.pipeline import run

    report = run("allegro_sphere", "optimal", starts=4, seed=0)
    assert report.grasps, "the solver must return a verified grasp"
    result = hold_test(report.grasps[0], HoldParams())
    assert result.passed, result


def test_trace_of_a_push_is_the_hold_tests_push(good, tmp_path, capsys):
    """``python -m cxopt.sim.trace``: the traced push ends where the hold test's does; rows at
    the asked times; a grasp that holds never passes the limit; bad input is one line, code 2."""
    from cxopt.sim.trace import main, trace_push

    r = hold_test(good)
    t = trace_push(good, "-z", [0, 50, 2000])
    ref = next(d for d in r.directions if d.direction == "-z")
    assert t.displacement == pytest.approx(ref.displacement, abs=1e-12) and t.escape_ms is None
    assert [row.t_ms for row in t.rows] == [0, 50, 2000]
    assert any(k.startswith("link_3.0_tip|") for k in t.rows[-1].forces) and all(
        v >= 0 for v in t.rows[-1].forces.values())
    path = write_grasps(tmp_path / "g.jsonl", [good])
    assert main([str(path), "--direction=-z", "--times", "0,100"]) == 0
    assert "no payload passed the limit" in capsys.readouterr().out
    for argv in ([str(path), "--index", "1"], [str(tmp_path / "missing.jsonl")], [str(path), "--times", "a,b"],
                 [str(path), "--set", "impratio=0"], [str(path), "--set", "nope=1"],
                 [str(path), "--set", "force_time=0.5", "--times", "0,800"]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and err.startswith("cxopt:")


def test_trace_takes_the_hold_tests_overrides(good, tmp_path, capsys):
    """``--set`` traces the push the hold test runs with the same overrides (an older run's
    contact settings): the same final displacement as ``hold_test`` with those params."""
    from cxopt.sim.batch import params_with
    from cxopt.sim.trace import main, trace_push

    old = ["impratio=1", "noslip_iterations=0", "hand_solref=0.02,1", "hand_solimp=0.9,0.95,0.001", "squeeze=normals"]
    params = params_with(old)
    ref = next(d for d in hold_test(good, params).directions if d.direction == "+x")
    assert trace_push(good, "+x", [0], params).displacement == pytest.approx(ref.displacement, abs=1e-12)
    path = write_grasps(tmp_path / "g.jsonl", [good])
    assert main([str(path), "--direction=+x", "--times", "0", *(a for kv in old for a in ("--set", kv))]) == 0
    assert f"worst displacement {ref.displacement * 1e3:.1f} mm" in capsys.readouterr().out


PALM_BOX = '<box size="0.0408 0.1130 0.095"/>'


def test_a_dae_collision_mesh_is_simulated_as_the_solver_reads_it(good, tmp_path, run_cli, cube_dae):
    """MuJoCo decodes STL/OBJ/MSH only: a DAE link mesh is read with coal's loader (as the hand
    model reads it) and given to MuJoCo as an OBJ. The Allegro palm's box as a DAE cube scaled to
    it: MuJoCo's palm geom has the box's corners, and the grasp holds as with the box. An
    unreadable DAE is one line naming the link."""
    import mujoco

    text = Path(good.hand_urdf).read_text()
    assert text.count(PALM_BOX) == 1
    cube_dae(tmp_path / "cube.dae")
    urdf = tmp_path / "hand.urdf"
    urdf.write_text(text.replace(PALM_BOX, '<mesh filename="cube.dae" scale="0.0204 0.0565 0.0475"/>'))
    g = copy.deepcopy(good)
    g.hand_urdf = str(urdf)
    sm = build_model(g)
    d = mujoco.MjData(sm.model)
    d.qpos[:] = sm.initial_qpos()
    mujoco.mj_forward(sm.model, d)
    palm = mujoco.mj_name2id(sm.model, mujoco.mjtObj.mjOBJ_BODY, "palm_link")
    (geom,) = [k for k in range(sm.model.ngeom) if sm.model.geom_bodyid[k] == palm]
    assert sm.model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_MESH
    m = sm.model.geom_dataid[geom]
    verts = sm.model.mesh_vert[sm.model.mesh_vertadr[m]:sm.model.mesh_vertadr[m] + sm.model.mesh_vertnum[m]]
    world = d.geom_xpos[geom] + verts @ d.geom_xmat[geom].reshape(3, 3).T     # palm_link is the world
    corners = np.array([-0.0093, 0.0, -0.0475]) + np.array(np.meshgrid(*[[-1, 1]] * 3)).reshape(3, -1).T \
        * [0.0204, 0.0565, 0.0475]
    assert len(world) == 8 and max(np.min(np.linalg.norm(world - c, axis=1)) for c in corners) < 1e-6   # float32
    assert hold_test(g).passed == hold_test(good).passed

    (tmp_path / "cube.dae").write_text("<COLLADA>not a mesh")
    code, out, err = run_cli("validate", write_grasps(tmp_path / "g.jsonl", [g]))
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert str(urdf) in err and "link palm_link" in err and "cube.dae" in err


def test_a_files_pregrasp_and_squeeze_joints_are_limit_checked_by_validate_and_show(tmp_path, run_cli):
    """A pose a replay uses is held to the URDF limits as the grasp's joints are, by ``cxopt
    validate`` (before any simulation) and ``cxopt show --pose``, naming the pose's full key."""
    from cxopt.grasp import read_grasps

    g = next(x for x in read_grasps(REPO / "results" / "physics" / "solver_paper_utah_mit_sphere.jsonl")
             if x.pregrasp.get("joints"))
    g.pregrasp["joints"]["index_medial"] = 50.0
    g.squeeze["joints"]["index_medial"] = 50.0
    path = write_grasps(tmp_path / "g.json", [g])
    for pose, argv in (("pregrasp", ["validate", path, "--set", "approach=pregrasp"]),
                       ("squeeze", ["validate", path, "--set", "squeeze=file"]),
                       ("pregrasp", ["show", path, "--pose", "pregrasp", "--out", tmp_path / "p.png"]),
                       ("squeeze", ["show", path, "--pose", "squeeze", "--out", tmp_path / "s.png"])):
        code, out, err = run_cli(*argv)
        assert code == 2 and out == "" and err.strip().splitlines() == [
            f"cxopt {argv[0]}: error: {path}: {pose}.joints.index_medial: 50 rad is outside the URDF limits "
            "[0, 1.5708] rad"]


def test_stats_and_versus_refuse_a_grasp_tested_twice_and_another_schema(tmp_path, capsys):
    """A validate file's records of one file test each grasp once (stats counted a second record
    of a grasp twice, versus kept the last); its ``schema`` is cxopt validate's."""
    from cxopt.sim import stats, versus

    grasps = REPO / "results" / "physics" / "solver_paper_utah_mit_sphere.jsonl"
    record = {"index": 0, "passed": True, "directions": {}, "penetration": 0.0}
    doc = {"schema": "cxopt.validate/1", "files": [{"file": str(grasps), "records": [record, dict(record)]}]}
    dup = tmp_path / "dup.json"
    dup.write_text(json.dumps(doc))
    one = tmp_path / "one.json"
    one.write_text(json.dumps({**doc, "files": [{**doc["files"][0], "records": [record]}]}))
    other = tmp_path / "other.json"
    other.write_text(json.dumps({**json.loads(one.read_text()), "schema": "x"}))
    for tool, argv, bad, key in ((stats, [dup], dup, "files[0].records[1].index"),
                                 (versus, [one, dup], dup, "files[0].records[1].index"),
                                 (stats, [other], other, "schema"), (versus, [one, other], other, "schema")):
        assert tool.main(list(map(str, argv))) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"{bad}: {key}: " in err[0]
    assert stats.main([str(one)]) == 0 and "held 1 of 1" in capsys.readouterr().out


def test_hold_stats_finds_grasp_files_named_from_where_validate_ran(good, tmp_path, monkeypatch):
    """A validate file names its grasp files as ``cxopt validate`` was given them, from where it
    ran (``results/physics/x.jsonl`` from a repository's root): found from another folder too, by
    the validate file's parents (the stats of the committed pages failed outside the root)."""
    from cxopt.sim.stats import hold_stats

    root = tmp_path / "repo"
    (root / "results" / "physics").mkdir(parents=True)
    good = copy.deepcopy(good)
    good.quality = {**good.quality, "value": 0.3}
    write_grasps(root / "results" / "physics" / "g.jsonl", [good])
    record = {"index": 0, "instance": good.instance, "verified": True, "passed": True, "status": "held"}
    doc = {"schema": "cxopt.validate/1", "files": [{"file": "results/physics/g.jsonl", "records": [record]}]}
    (root / "results" / "physics" / "v.json").write_text(json.dumps(doc))
    monkeypatch.chdir(tmp_path)
    assert hold_stats(root / "results" / "physics" / "v.json").q_held == [0.3]
    doc["files"][0]["file"] = "results/physics/none.jsonl"
    (root / "results" / "physics" / "w.json").write_text(json.dumps(doc))
    with pytest.raises(ResultFileError, match=r"files\[0\]\.file: grasp file 'results/physics/none.jsonl' not found"):
        hold_stats(root / "results" / "physics" / "w.json")
