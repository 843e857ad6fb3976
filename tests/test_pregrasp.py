"""The pregrasp pose (cxopt.sim.pregrasp): open, clear of the payload, collision-free on the way."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cxopt.configuration import Configuration
from cxopt.errors import ResultFileError
from cxopt.grasp import Contact, read_grasps
from cxopt.instance import load_instance
from cxopt.sets.verify import Verifier
from cxopt.sim.pregrasp import PATH, PATH_SLACK, RETREAT, PregraspChecker, pregrasp_record

REPO = Path(__file__).resolve().parents[1]
FILES = ["solver_allegro_sphere.jsonl", "solver_paper_utah_mit_sphere.jsonl", "solver_utah_mit_box.jsonl"]


def _exact_faults(inst, q, poses, retreating, clearance, at_grasp):
    """An independent check of a pose with the verifier's own sets: self-collision, obstacles,
    joint limits, a link deeper in a payload than at the grasp (``at_grasp``: (link, payload)
    -> depth [m]) by more than PATH_SLACK, and how far the retreating links are (None: not
    asked)."""
    cfg = Configuration(inst, q, poses)
    verifier = Verifier(inst)
    bad = [k for k in verifier.verify(cfg).kinds if k in ("self_collision", "collision", "joint_limits")]
    dists = verifier.finder.distances(cfg)
    if any(-d.distance > at_grasp.get((d.link, d.payload), 0.0) + PATH_SLACK for d in dists):
        bad.append("deeper than at the grasp")
    if clearance is not None and min(d.distance for d in dists if d.link in retreating) < clearance:
        bad.append("clearance")
    return bad


@pytest.mark.parametrize("name", FILES)
def test_the_committed_pregrasps_are_open_and_collision_free(name):
    """Each committed grasp's pregrasp, re-checked on exact geometry by the verifier: its
    retreating contact links at least retreat/2 from the payload, frozen joints unmoved, and
    there and on the path to the grasp no link deeper in a payload than at the grasp, no
    self-collision or obstacle contact; the record is what the code computes now."""
    grasps = read_grasps(REPO / "results" / "physics" / name)
    inst = load_instance(grasps[0].instance)
    assert not inst.obstacles               # the wrist moves the payloads alone in the hand's frame
    checker = PregraspChecker(inst)
    opened = 0
    for g in grasps:
        rec = g.pregrasp
        assert set(rec) == {"joints", "wrist", "retreat", "clearance", "staying", "path_checked", "reason"}
        cfg = Configuration.of_grasp(inst, g)
        again = pregrasp_record(cfg, g.contacts, checker)
        assert again["reason"] == rec["reason"] and again["retreat"] == rec["retreat"]
        if rec["joints"] is None:
            assert rec["reason"] and rec["retreat"] == 0.0
            continue
        opened += 1
        q1 = np.array([rec["joints"][j] for j in inst.hand.joint_names])
        np.testing.assert_allclose(q1, [again["joints"][j] for j in inst.hand.joint_names], atol=1e-9)
        np.testing.assert_allclose(rec["wrist"], again["wrist"], atol=1e-12)
        assert np.all(q1 >= inst.hand.lower) and np.all(q1 <= inst.hand.upper)
        frozen = np.setdiff1d(np.arange(len(q1)), inst.free_indices)
        np.testing.assert_array_equal(q1[frozen], cfg.q[frozen])          # frozen joints keep their values
        wrist = np.array(rec["wrist"])
        assert np.linalg.norm(wrist) in (0.0, pytest.approx(rec["retreat"], abs=1e-12))
        assert not (wrist.any() and rec["staying"])                      # the wrist leaves no contact behind
        moved = lambda w: [(t - w, quat) for t, quat in cfg.poses]      # noqa: E731  the hand moved by w
        retreating = {c.link for c in g.contacts} - set(rec["staying"])
        assert rec["retreat"] in (RETREAT, RETREAT / 2, RETREAT / 4) and rec["clearance"] >= rec["retreat"] / 2
        at_grasp = {(d.link, d.payload): max(-d.distance, 0.0) for d in Verifier(inst).finder.distances(cfg)}
        assert not _exact_faults(inst, q1, moved(wrist), retreating, rec["retreat"] / 2, at_grasp)
        assert rec["path_checked"] == [0.0, *PATH] and len(PATH) >= 15
        for t in PATH:
            assert not _exact_faults(inst, q1 + t * (cfg.q - q1), moved((1 - t) * wrist), retreating, None, at_grasp)
    assert opened >= len(grasps) // 2


def test_a_palm_contact_is_left_by_the_wrist(monkeypatch):
    """A contact on a link no joint moves (the palm): the wrist moves the hand back along its
    normal by the retreat, so no contact stays, and the fingertips open; the palm alone too. A
    palm contact that the wrist cannot leave stays in ``staying`` when the fingers alone open."""
    import cxopt.sim.pregrasp as P

    g = read_grasps(REPO / "results" / "physics" / "solver_allegro_sphere.jsonl")[1]
    inst = load_instance(g.instance)
    cfg = Configuration.of_grasp(inst, g)
    n = np.asarray(g.contacts[0].normal)
    palm = Contact(link=inst.hand.root, object=g.contacts[0].object, point=list(g.contacts[0].point),
                   normal=list(n), signed_distance=0.0)
    for contacts in ([*g.contacts, palm], [palm]):
        rec = pregrasp_record(cfg, contacts)
        assert rec["joints"] is not None and rec["staying"] == [] and rec["reason"] == ""
        np.testing.assert_allclose(rec["wrist"], rec["retreat"] * n / np.linalg.norm(n), atol=1e-12)
    real = P._tries

    def no_wrist(checker, cfg, links, free, direction, at_grasp, want_short=False):
        if np.any(direction):
            return None, None, 0.0, None, "at a 2.5 mm retreat: (the wrist cannot move here)", []
        return real(checker, cfg, links, free, direction, at_grasp, want_short)

    monkeypatch.setattr(P, "_tries", no_wrist)
    rec = pregrasp_record(cfg, [*g.contacts, palm])
    assert rec["joints"] is not None and rec["staying"] == [inst.hand.root] and not np.any(rec["wrist"])
    rec = pregrasp_record(cfg, [palm])
    assert rec["joints"] is None and rec["reason"] == ("no contact is one that the free joints move along its "
                                                      "normal; with the wrist, at a 2.5 mm retreat: (the wrist cannot move here)")
    assert P.reason_kind(rec["reason"]) == "none retreats"
    assert pregrasp_record(cfg, []) == {}


def test_the_reader_checks_the_pregrasp_joints(tmp_path):
    src = REPO / "results" / "physics" / "solver_allegro_sphere.jsonl"
    d = json.loads(src.read_text().splitlines()[0])
    d["hand_urdf"] = str(Path(read_grasps(src)[0].hand_urdf))
    for bad, key in ((["a"], "pregrasp"), ({"joints": [1.0]}, "pregrasp.joints"),
                     ({"joints": {"joint_0.0": "x"}}, "pregrasp.joints.joint_0.0"),
                     ({"joints": None, "wrist": [0.0, "x", 0.0]}, "pregrasp.wrist"),
                     ({"joints": None, "wrist": [0.0, 0.0, 10.0]}, "pregrasp.wrist")):
        f = tmp_path / "g.json"
        f.write_text(json.dumps({**d, "pregrasp": bad}))
        with pytest.raises(ResultFileError, match=key.replace(".", r"\.")):
            read_grasps(f)
    f.write_text(json.dumps({k: v for k, v in d.items() if k != "pregrasp"}))
    assert read_grasps(f)[0].pregrasp == {}


def test_an_obstacle_in_the_way_of_the_opening_is_steered_around(write_toml):
    """A small box where a fingertip would open to: the plain opening hits it; the pregrasp
    pushes the link clear of it too (the links-apart pass) and passes every exact check."""
    import cxopt.sim.pregrasp as P

    g = read_grasps(REPO / "results" / "physics" / "solver_allegro_sphere.jsonl")[1]
    base = load_instance("allegro_sphere")
    cfg = Configuration.of_grasp(base, g)
    links = {c.link for c in g.contacts}
    free = np.zeros(base.hand.nq, bool)
    free[base.free_indices] = True
    q_open = P._opened(PregraspChecker(base), cfg, links, RETREAT, free)
    opened = Configuration(base, q_open, cfg.poses)
    moves = {lk: opened.link_placement(lk).translation - cfg.link_placement(lk).translation for lk in links}
    lk = max(moves, key=lambda k: np.linalg.norm(moves[k]))
    c = cfg.link_placement(lk).translation + 1.7 * moves[lk]
    text = (REPO / "instances" / "allegro_sphere.toml").read_text().replace('name = "allegro_sphere"', 'name = "post"')
    inst = load_instance(write_toml(text + '\n[[obstacles]]\nname = "post"\nshape = "box"\nframe = "hand"\n'
                                    f'half_extents = [0.004, 0.004, 0.004]\nposition = [{c[0]}, {c[1]}, {c[2]}]\n'))
    checker = PregraspChecker(inst)
    at = Configuration.of_grasp(inst, g)
    assert not any(s.contains(at) for s in checker.obstacles)                                  # clear at the grasp
    assert any(s.contains(Configuration(inst, q_open, cfg.poses)) for s in checker.obstacles)  # in the way
    rec = pregrasp_record(at, g.contacts, checker)
    assert rec["joints"] is not None, rec["reason"]
    q1 = np.array([rec["joints"][j] for j in inst.hand.joint_names])
    for t in (0.0, *PATH):
        assert not any(s.contains(Configuration(inst, q1 + t * (at.q - q1), cfg.poses)) for s in checker.obstacles)
    w = np.array([0.003, -0.002, 0.01])                 # the hand moved by w: payload and obstacle at −w
    moved = P.WristConfiguration(inst, at.q, at.poses, w)
    np.testing.assert_allclose(moved.obstacle_placement(0).translation, c - w, atol=1e-15)
    np.testing.assert_allclose(moved.payload_placement(0).translation, at.payload_placement(0).translation - w,
                               atol=1e-15)
    np.testing.assert_allclose(at.obstacle_placement(0).translation, c, atol=1e-15)   # not changed in place


def test_the_tools_recount_the_committed_files_and_refuse_bad_input(tmp_path, capsys):
    """``python -m cxopt.sim.pregrasp`` counts the pregrasps found again as the files have them;
    ``python -m cxopt.sim.versus`` sets two validate files side by side; bad input is one line, 2."""
    from cxopt.sim import pregrasp, versus

    src = REPO / "results" / "physics" / "solver_paper_utah_mit_sphere.jsonl"
    found = sum(g.pregrasp.get("joints") is not None for g in read_grasps(src))
    assert pregrasp.main([str(src)]) == 0
    assert f"pregrasp for {found} of 4 verified grasps" in capsys.readouterr().out
    physics = REPO / "results" / "physics"
    lines = versus.versus(physics / "validate.json", physics / "validate_pregrasp.json")
    n = sum(g.pregrasp.get("joints") is not None for f in physics.glob("solver_*.jsonl") for g in read_grasps(f))
    assert lines[-1].startswith(f"all: {n} in both") and lines[-1].endswith(f"the same outcome {n}")
    bad = tmp_path / "x.json"
    bad.write_text("{}")
    for tool, argv in ((versus, [str(bad), str(bad)]), (pregrasp, [str(bad)])):
        assert tool.main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "error:" in err[0]
