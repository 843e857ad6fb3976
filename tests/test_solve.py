"""The solve pipeline: reproducible warm starts, every reported grasp re-checked independently on
exact geometry, infeasible instances reported (not crashed), the CLI."""

from __future__ import annotations

import json

import coal
import numpy as np
import pinocchio as pin
import pytest

from cxopt.cli import main
from cxopt.grasp import read_grasps, write_grasps
from cxopt.instance import load_instance
from cxopt.pipeline import WarmStarter, run
from cxopt.quality import q1


@pytest.fixture(scope="module")
def paper():
    return load_instance("paper_utah_mit_sphere")


@pytest.fixture(scope="module")
def report(paper):
    return run(paper, "optimal", starts=6, seed=0)


def test_warm_starts_are_reproducible(paper):
    a = WarmStarter(paper).starts(5, seed=3)
    b = WarmStarter(paper).starts(5, seed=3)
    assert len(a) == 5
    assert all(np.array_equal(x.x, y.x) for x, y in zip(a, b))
    assert [s.score for s in a] == sorted((s.score for s in a), reverse=True)


def test_report_has_every_attempt(report):
    assert len(report.attempts) == 6
    for a in report.attempts:
        assert a.status                      # Ipopt's own status string
        assert a.verified == (not a.reasons)
        assert a.grasp.verification["passed"] == a.verified


def _independent_check(grasp, tmp_path):
    """Re-check a grasp from its file alone: URDF collision shapes and the payload, with coal."""
    path = write_grasps(tmp_path / "g.json", [grasp])
    g = read_grasps(path)[0]
    model, geom = pin.buildModelsFromUrdf(g.hand_urdf, geometry_types=[pin.GeometryType.COLLISION])
    q = np.array([g.joints[model.names[j]] for j in range(1, model.njoints)])
    assert np.all(q >= model.lowerPositionLimit - 1e-9) and np.all(q <= model.upperPositionLimit + 1e-9)
    data, gdata = model.createData(), geom.createData()
    pin.framesForwardKinematics(model, data, q)
    pin.updateGeometryPlacements(model, data, geom, gdata)
    obj = g.objects[0]
    assert obj["shape"] == "sphere"
    ball = coal.Sphere(obj["size"][0])
    w, x, y, z = obj["quaternion"]
    M = pin.SE3(pin.Quaternion(w, x, y, z).toRotationMatrix(), np.array(obj["position"]))
    req = coal.DistanceRequest()
    worst = np.inf
    for k, go in enumerate(geom.geometryObjects):
        res = coal.DistanceResult()
        coal.distance(go.geometry, coal.Transform3s(gdata.oMg[k].rotation, gdata.oMg[k].translation),
                      ball, coal.Transform3s(M.rotation, M.translation), req, res)
        worst = min(worst, res.min_distance)
    assert worst >= -1e-3                                      # penetration ≤ 1 mm
    assert len(g.contacts) >= 2
    pts = np.array([c.point for c in g.contacts])
    nrm = np.array([c.normal for c in g.contacts])
    r = obj["size"][0]
    assert np.allclose(np.linalg.norm(pts - M.translation, axis=1), r, atol=1e-3)   # on the surface
    assert q1(pts, -nrm, g.friction, M.translation, forces_only=True) > 0.0


def test_every_reported_grasp_rechecked_independently(report, tmp_path):
    assert report.grasps, "the paper instance must yield verified grasps"
    for g in report.grasps:
        _independent_check(g, tmp_path)


def test_unreachable_payload_is_reported_not_crashed(write_toml):
    text = (load_instance("paper_utah_mit_sphere").path.read_text()
            .replace("position = [0.05, 0.0, 0.05]", "position = [0.5, 0.0, 0.5]"))
    path = write_toml(text)
    rep = run(load_instance(path), "optimal", starts=3, seed=0)
    assert rep.grasps == []
    assert rep.note


def test_cli_solve_writes_grasps(tmp_path, capsys):
    out = tmp_path / "grasps.jsonl"
    code = main(["solve", "paper_utah_mit_sphere", "--starts", "4", "--seed", "1", "--out", str(out)])
    text = capsys.readouterr().out
    assert code == 0 and "verified grasps" in text
    assert all(g.verified for g in read_grasps(out))


def test_cli_solve_json(capsys):
    assert main(["solve", "--starts", "2", "--json"]) in (0, 1)
    d = json.loads(capsys.readouterr().out)
    assert d["instance"] == "paper_utah_mit_sphere" and len(d["attempts"]) == 2


@pytest.mark.parametrize("argv", [["solve", "no_such_instance"], ["solve", "--starts", "0"],
                                  ["solve", "--formulation", "nope"]])
def test_cli_solve_bad_input(argv, capsys):
    assert main(argv) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_refinement_only_for_faults_of_off_surface_contacts(paper):
    """The exact-distance refinement runs when Ipopt converged (or hit its iteration limit) and
    every verifier fault follows from active contacts beyond the contact tolerance (their
    quality and penetration), never for another fault, another Ipopt failure or a contact
    within the tolerance."""
    from types import SimpleNamespace as NS

    from cxopt.pipeline.run import Pipeline

    pipe = Pipeline(paper, "optimal", 1, 0)
    ok = NS(success=True, status="Solve_Succeeded")
    far = {("index_distal", "ball"): 1.3e-3}
    deep = NS(link="index_distal", payload=0)
    assert pipe._refinable(ok, NS(kinds=[], penetrating=[]), far)
    assert pipe._refinable(ok, NS(kinds=["quality", "penetration"], penetrating=[deep]), far)
    assert pipe._refinable(NS(success=False, status="Maximum_Iterations_Exceeded"), NS(kinds=[], penetrating=[]), far)
    assert not pipe._refinable(NS(success=False, status="Infeasible_Problem_Detected"), NS(kinds=[], penetrating=[]),
                               far)
    assert not pipe._refinable(ok, NS(kinds=["quality"], penetrating=[]), {("index_distal", "ball"): 0.5e-3})
    assert not pipe._refinable(ok, NS(kinds=["self_collision"], penetrating=[]), far)
    assert not pipe._refinable(ok, NS(kinds=["penetration"], penetrating=[NS(link="thumb_distal", payload=0)]), far)
