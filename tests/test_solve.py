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
from cxopt.nlp.formulation import load_formulation
from cxopt.pipeline import WarmStarter, run
from cxopt.pipeline.warmstart import WarmStartSettings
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


@pytest.mark.parametrize("name", ["paper_utah_mit_sphere", "allegro_sphere"])
def test_a_fingers_distances_are_reused_only_when_the_fingers_move_apart(name):
    """The warm starter reuses each finger sample's distances in every combination when no
    finger's joints move another finger's or the palm's links: the same starts, contacts and
    scores as with every combination's distances computed again; a link moved by another
    finger's joints turns the reuse off."""
    inst = load_instance(name)
    settings = WarmStartSettings(poses=4, samples_per_finger=64, combinations_per_pose=32)
    fast, slow = WarmStarter(inst, settings), WarmStarter(inst, settings)
    assert fast.fingers_apart
    slow.fingers_apart = False
    a, b = fast.starts(8, seed=2), slow.starts(8, seed=2)
    assert len(a) == len(b) > 0
    for u, v in zip(a, b):
        assert np.array_equal(u.x, v.x) and u.score == v.score
        assert [(c.link, c.distance, c.point.tolist(), c.normal.tolist()) for c in u.contacts] == \
               [(c.link, c.distance, c.point.tolist(), c.normal.tolist()) for c in v.contacts]
    f, g = fast.fingers[:2]
    fast.finger_links[g] = fast.finger_links[g] + fast.finger_links[f][-1:]   # g now carries a link of f
    assert not fast._fingers_move_their_own_links()


@pytest.mark.parametrize("name, settings", [
    ("paper_utah_mit_sphere", WarmStartSettings()),
    ("utah_mit_sphere", WarmStartSettings(poses=8, samples_per_finger=128, combinations_per_pose=64))])
def test_warm_start_ranking_equals_every_hull_computed(name, settings):
    """The bound-pruned ranking picks what ranking every candidate by its exact Q would."""
    inst = load_instance(name)
    ws = WarmStarter(inst, settings)
    captured = []
    best = ws._best
    ws._best = lambda cands, k: captured.append(cands) or best(cands, k)
    hulls = []
    exact = ws.quality.of_wrenches
    ws.quality.of_wrenches = lambda W: hulls.append(1) or exact(W)
    got = ws.starts(6, seed=1)
    ws.quality.of_wrenches = exact
    cands = captured[0]
    assert len(cands) > 20
    scores = [ws.quality.of_wrenches(W) for _, _, W in cands]
    order = sorted(range(len(cands)), key=lambda i: -scores[i])   # stable: ties in sampling order
    want = []
    for i in order:
        if all(np.max(np.abs(cands[i][0] - w)) > 1e-9 for w in want):
            want.append(cands[i][0])
        if len(want) == 6:
            break
    assert len(got) == len(want)
    assert all(np.array_equal(g.x, w) for g, w in zip(got, want))
    assert [g.score for g in got] == pytest.approx(sorted([g.score for g in got], reverse=True))
    if name == "utah_mit_sphere":
        assert len(hulls) < 0.8 * len(cands)        # the bound spared convex hulls


@pytest.mark.parametrize("name", ["utah_mit_sphere", "allegro_cylinder"])
def test_no_link_of_a_start_lies_deeper_than_the_band(name):
    """Not even a link of a finger none of whose samples was near the payload (it stays at its
    nominal joints). Before that check, start 1 of utah_mit_sphere had its idle index finger
    8.7 mm deep in the ball, and start 9 of allegro_cylinder its idle middle finger 37 mm deep
    in the can."""
    from cxopt.cxspace import CXSpace
    from cxopt.sets import ContactFinder

    inst = load_instance(name)
    inner = WarmStartSettings().inner
    finder, space = ContactFinder(inst), CXSpace(inst)
    starts = WarmStarter(inst).starts(16, seed=0)
    assert len(starts) == 16
    for w in starts:
        cfg = space.point(w.x)
        for link in finder.links:
            assert finder.link_distance(cfg, link, 0).distance >= -inner - 1e-12, link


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
    assert "is the payload within reach?" in rep.note and "overlap" not in rep.note


@pytest.mark.parametrize("free", ["", 'free = ["x", "z"]\nposition_lower = [0.05, 0, -0.07]\n'
                                      'position_upper = [0.065, 0, -0.05]\n'])
def test_a_payload_inside_the_palm_is_named_not_called_out_of_reach(write_toml, free):
    """Every sampled pose has the palm deeper than the band inside the ball: the note names the
    palm and its depth at the nominal pose (the ball's centre 12 mm above the centre of the palm
    plate, whose half height is 8 mm: 30 + 8 - 12 = 26 mm deep)."""
    text = (load_instance("paper_utah_mit_sphere").path.read_text()
            .replace("position = [0.05, 0.0, 0.05]", "position = [0.058, 0.0, -0.06]\n" + free))
    inst = load_instance(write_toml(text))
    starter = WarmStarter(inst)
    assert starter.starts(3, seed=0) == []
    assert len(starter.blocked) == (1 if not free else WarmStartSettings().poses)
    assert all(b is not None and b.link == "palm" for b in starter.blocked)
    reason = starter.no_start_reason()
    assert "link palm lies 26.0 mm inside ball" in reason and "within reach" not in reason
    rep = run(inst, "optimal", starts=3, seed=0)
    assert rep.grasps == [] and rep.note == f"no warm start: {reason}"


def test_cli_solve_writes_grasps(tmp_path, capsys):
    out = tmp_path / "grasps.jsonl"
    code = main(["solve", "paper_utah_mit_sphere", "--starts", "4", "--seed", "1", "--out", str(out)])
    text = capsys.readouterr().out
    assert code == 0 and "verified grasps" in text and "pregrasp retreat [mm]" in text
    grasps = read_grasps(out)
    assert all(g.verified for g in grasps)
    assert all(set(g.pregrasp) >= {"joints", "retreat", "reason"} for g in grasps)   # written for every one


def test_cli_solve_json(capsys):
    assert main(["solve", "--starts", "2", "--json"]) in (0, 1)
    d = json.loads(capsys.readouterr().out)
    assert d["instance"] == "paper_utah_mit_sphere" and len(d["attempts"]) == 2


@pytest.mark.parametrize("argv", [["solve", "no_such_instance"], ["solve", "--starts", "0"],
                                  ["solve", "--formulation", "nope"], ["solve", "--seed", "-5"]])
def test_cli_solve_bad_input(argv, capsys):
    assert main(argv) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


@pytest.mark.parametrize("starts, seed, key", [(0, 0, "starts"), (-1, 0, "starts"), (2.5, 0, "starts"),
                                               (True, 0, "starts"), ("8", 0, "starts"), (2, -5, "seed"),
                                               (2, 1.0, "seed")])
def test_api_checks_starts_and_seed_before_any_work(starts, seed, key, monkeypatch):
    """``cxopt.pipeline.run``/``cxopt.solve`` take a whole number of starts >= 1 and a seed >= 0
    (an InputError naming the argument, as the CLI's --starts/--seed), and check them before
    loading the instance."""
    import sys

    import cxopt
    from cxopt.errors import InputError

    monkeypatch.setattr(sys.modules["cxopt.pipeline.run"], "as_instance", lambda *a: pytest.fail("work started"))
    for call in (run, cxopt.solve):
        with pytest.raises(InputError) as err:
            call("paper_utah_mit_sphere", "optimal", starts=starts, seed=seed)
        assert err.value.path == key


def test_cli_seed_error_names_the_flag(capsys):
    assert main(["solve", "--seed", "-5"]) == 2
    assert capsys.readouterr().err.strip() == "cxopt solve: error: --seed: must be >= 0, got -5"


def test_cli_solve_attempt_table_keeps_reasons_apart():
    """A start rejected for several reasons shows the first in the attempt table (the table
    stays narrow) and all of them, wrapped, below it."""
    from types import SimpleNamespace as NS

    from cxopt.cli.solve import _attempt_rows, _reasons

    reasons = ["Ipopt: Maximum_Iterations_Exceeded", "penetration 2.26 mm > 1 mm (thumb_medial in ball)",
               "no force closure (q1_forces = 0)", "active contact index_proximal is 11.25 mm from ball"]
    report = NS(attempts=[NS(index=0, solver_status="Solve_Succeeded (SQP)", iterations=11, time=0.02,
                             verified=True, quality=0.27, reasons=[]),
                          NS(index=5, solver_status="Maximum_Iterations_Exceeded", iterations=250, time=0.5,
                             verified=False, quality=0.0, reasons=reasons)])
    rows = _attempt_rows(report)
    assert rows[0][1] == "Solve_Succeeded (SQP)" and rows[1][1] == "Maximum_Iterations_Exceeded"
    assert rows[0][-1] == "-" and rows[1][-1] == reasons[0] + " (+3 more)"
    text = _reasons(report, width=60)
    assert text.startswith("start 5: ") and all(len(line) <= 60 for line in text.splitlines())
    assert " ".join(text.split()) == "start 5: " + "; ".join(reasons)


def test_refinement_only_for_faults_of_the_sphere_sets(paper):
    """The exact-distance refinement runs when Ipopt converged (or hit its iteration limit) and
    every verifier fault follows from active contacts beyond the contact tolerance (their
    quality and penetration) or from links deeper than the tolerance that have a distance row,
    or when Ipopt stopped at its limit at a point without faults; never for another fault,
    another Ipopt failure, a contact within the tolerance or one whose smooth row is unmet."""
    from types import SimpleNamespace as NS

    from cxopt.pipeline.run import Pipeline

    pipe = Pipeline(paper, "optimal", 1, 0)
    held = [NS(link="index_distal", payload="ball", distance=0.0)]    # its smooth row holds
    ok = NS(success=True, status="Solve_Succeeded", contacts=held)
    far = {("index_distal", "ball"): 1.3e-3}
    deep = NS(link="index_distal", payload=0)
    assert pipe._refinable(ok, NS(kinds=[], touching=[], penetrating=[]), far)
    assert pipe._refinable(ok, NS(kinds=["quality", "penetration"], touching=[], penetrating=[deep]), far)
    assert pipe._refinable(NS(success=False, status="Maximum_Iterations_Exceeded", contacts=held, residuals={}),
                           NS(kinds=[], touching=[], penetrating=[]), far)
    assert not pipe._refinable(NS(success=False, status="Infeasible_Problem_Detected", contacts=held, residuals={}),
                               NS(kinds=[], touching=[], penetrating=[]), far)
    # a gap whose smooth row is unmet (Ipopt stopped short of it) is no sphere-set error
    tol = paper.thresholds.contact_tolerance
    err = pipe.nlp.problem.sym.sphere_errors["index_distal"]
    for smooth, refine in ((tol + 0.9 * err, True), (tol + err + 1e-4, False), (11e-3, False)):
        limit = NS(success=False, status="Maximum_Iterations_Exceeded", residuals={},
                   contacts=[NS(link="index_distal", payload="ball", distance=smooth)])
        assert pipe._refinable(limit, NS(kinds=[], touching=[], penetrating=[]), {("index_distal", "ball"): 11.2e-3}) == refine
    assert not pipe._refinable(ok, NS(kinds=["quality"], touching=[], penetrating=[]), {("index_distal", "ball"): 0.5e-3})
    assert not pipe._refinable(ok, NS(kinds=["self_collision"], touching=[], penetrating=[]), far)
    # a link deeper than the tolerance that is no active contact: held by its own distance row
    thumb = NS(link="thumb_distal", payload=0)
    assert pipe._refinable(ok, NS(kinds=["penetration"], touching=[], penetrating=[thumb]), far)
    assert pipe._refinable(ok, NS(kinds=["penetration"], touching=[], penetrating=[thumb]), {})
    assert not pipe._refinable(ok, NS(kinds=["quality", "penetration"], touching=[], penetrating=[thumb]), {})
    # Ipopt at its iteration limit at a point that passes every exact check: polished once more
    # (other rows may still be a little off: mesh starts converge from force_sum 0.006), but not
    # when its σ ≥ Q_min row is unmet (by 0.02, as adequate's starts on the paper instance end)
    from cxopt.pipeline.run import STALLED_QUALITY

    limit = NS(success=False, status="Maximum_Iterations_Exceeded", contacts=held,
               residuals={"quality": 0.5 * STALLED_QUALITY, "force_sum[ball]": 6e-3})
    assert pipe._refinable(limit, NS(kinds=[], touching=[], penetrating=[]), {})
    short = NS(success=False, status="Maximum_Iterations_Exceeded", contacts=held,
               residuals={"quality": 0.02, "cone": 1e-6})
    assert not pipe._refinable(short, NS(kinds=[], touching=[], penetrating=[]), {})
    assert pipe._refinable(short, NS(kinds=[], touching=[], penetrating=[]), far)   # a gap: refined
    assert not pipe._refinable(ok, NS(kinds=[], touching=[], penetrating=[]), {})                 # verified as it is
    assert not pipe._refinable(limit, NS(kinds=["self_collision"], touching=[], penetrating=[]), {})
    # ... but a link without one (frozen away from the ball: a constant row) is not
    assert not pipe._refinable(ok, NS(kinds=["penetration"], touching=[], penetrating=[NS(link="ring_distal", payload=0)]), {})


def test_a_stalled_point_is_solved_once_more_only_once(paper):
    """A point at Ipopt's iteration limit without faults is solved once more from itself, but a
    re-solve that stalls again is not solved a third time (allegro_two_spheres' start 4 ran
    three times to the limit, 750 iterations, and never verified)."""
    import dataclasses

    from cxopt.pipeline.run import Pipeline

    pipe = Pipeline(paper, "optimal", 1, 0)
    solve, calls = pipe.nlp.solve, []

    def stalling(*args, **kwargs):          # the real solve, reported as stopped at the limit
        calls.append(kwargs.get("offsets"))
        return dataclasses.replace(solve(*args, **kwargs), success=False, status="Maximum_Iterations_Exceeded")

    pipe.nlp.solve = stalling
    a = pipe.attempt(0, loads=False)
    assert len(calls) == 2 and calls[0] is None and calls[1] is not None
    assert not a.verified and a.reasons == ["Ipopt: Maximum_Iterations_Exceeded"]
    assert a.grasp.solver["refinements"] == 1


def test_refinement_offsets_hold_penetrating_links(paper):
    """Offsets: exact − smooth for every active contact; for a penetrating (or earlier held)
    link that is no active contact the same difference, never positive (its row is never
    loosened); links without a distance row are left out."""
    from types import SimpleNamespace as NS

    from cxopt.configuration import Configuration
    from cxopt.pipeline.run import Pipeline

    pipe = Pipeline(paper, "optimal", 1, 0)
    res = pipe.nlp.solve(pipe.space.point(pipe.starts[0].x), contacts=pipe.starts[0].contacts)
    cfg, ver, reasons, exact = pipe._check(res)
    fake = NS(touching=[], penetrating=[NS(link="thumb_medial", payload=0), NS(link="ring_distal", payload=0)])
    off = pipe._offsets(res, cfg, fake, exact, {("index_medial", "ball"): -1e-3})
    for c in res.contacts:
        assert off[(c.link, "ball")] == exact[(c.link, "ball")] - c.distance
    for link in ("thumb_medial", "index_medial"):
        if (link, "ball") in exact:
            continue
        d = pipe.verifier.finder.link_distance(Configuration(paper, res.q, res.poses), link, 0).distance
        assert off[(link, "ball")] == min(d - res.link_distances[link, "ball"], 0.0)
    assert ("ring_distal", "ball") not in off


def test_refinement_holds_a_link_that_may_not_touch(paper, monkeypatch):
    """A link that may not touch but lies within the contact tolerance on exact geometry (a
    base link kept at its clearance in the smooth model, e.g. allegro_box's link_8.0) is a
    sphere-set fault too: the verifier names it, and the start is refinable when the link has a
    distance row, the link held by exact − smooth (never loosened) like a penetrating link."""
    from types import SimpleNamespace as NS

    from cxopt.configuration import Configuration
    from cxopt.pipeline.run import Pipeline

    pipe = Pipeline(paper, "optimal", 1, 0)
    held = [NS(link="index_distal", payload="ball", distance=0.0)]
    ok = NS(success=True, status="Solve_Succeeded", contacts=held)
    touch = [NS(link="thumb_medial", payload=0, distance=0.4e-3)]
    assert pipe._refinable(ok, NS(kinds=["contact_link"], penetrating=[], touching=touch), {})
    assert not pipe._refinable(ok, NS(kinds=["contact_link", "self_collision"], penetrating=[], touching=touch), {})
    assert not pipe._refinable(NS(success=False, status="Infeasible_Problem_Detected", contacts=held),
                               NS(kinds=["contact_link"], penetrating=[], touching=touch), {})
    frozen = [NS(link="ring_distal", payload=0, distance=0.4e-3)]     # no distance row: frozen away
    assert not pipe._refinable(ok, NS(kinds=["contact_link"], penetrating=[], touching=frozen), {})
    res = pipe.nlp.solve(pipe.space.point(pipe.starts[0].x), contacts=pipe.starts[0].contacts)
    cfg, ver, reasons, exact = pipe._check(res)
    assert ver.touching == []
    link = next(lk for lk, _ in sorted(res.link_distances) if (lk, "ball") not in exact)   # no active contact
    off = pipe._offsets(res, cfg, NS(touching=[NS(link=link, payload=0)], penetrating=[]), exact, {})
    d = pipe.verifier.finder.link_distance(Configuration(paper, res.q, res.poses), link, 0).distance
    assert off[(link, "ball")] == min(d - res.link_distances[link, "ball"], 0.0)
    # with a contact's link no longer among the hand's contact links, the verifier names it
    first = ver.contacts[0].link
    monkeypatch.setattr(paper.hand, "contact_links", [lk for lk in paper.hand.contact_links if lk != first])
    again = pipe.verifier.verify(cfg)
    assert [d.link for d in again.touching] == [first] and "contact_link" in again.kinds


def test_refinement_rounds_are_bounded(paper):
    """However often the result stays refinable, a start is refined at most REFINE_ROUNDS times
    and the grasp record says how often."""
    from cxopt.pipeline.run import REFINE_ROUNDS, Pipeline

    pipe = Pipeline(paper, "optimal", 1, 0)
    calls = []
    solve = pipe.nlp.solve
    pipe.nlp.solve = lambda *a, **k: calls.append(k.get("offsets")) or solve(*a, **k)
    pipe._refinable = lambda res, ver, exact, restart=True: bool(res.contacts)
    a = pipe.attempt(0)
    assert len(calls) == 1 + REFINE_ROUNDS
    assert calls[0] is None and all(c is not None for c in calls[1:])
    assert a.grasp.solver["refinements"] == REFINE_ROUNDS


def test_a_formulation_sets_the_draws_at_a_fixed_pose():
    """``adequate``'s ``[warm_start] fixed_pose_combinations`` (2048): on the paper instance (the
    ball's pose fixed) its pipeline's starts are the best of 2048 draws, every one in force
    closure (those of ``optimal``, of 128 draws: 12 of 16 not); a free pose keeps its draws."""
    from cxopt.pipeline import Pipeline

    assert load_formulation("optimal").fixed_pose_combinations is None
    assert load_formulation("adequate").fixed_pose_combinations == 2048
    s = WarmStartSettings(fixed_pose_combinations=2048)
    assert s.combinations(1, fixed=True) == 2048 and s.combinations(1) == s.combinations_per_pose == 128
    assert s.combinations(2, fixed=True) == 4 * 2048
    paper = load_instance("paper_utah_mit_sphere")
    adequate, optimal = Pipeline(paper, "adequate", 16, 0), Pipeline(paper, "optimal", 16, 0)
    assert adequate.warm_start_settings.fixed_pose_combinations == 2048
    assert all(w.score > 0.0 for w in adequate.starts)
    assert sum(w.score > 0.0 for w in optimal.starts) == 4
    given = Pipeline(paper, "adequate", 16, 0, warm_start=WarmStartSettings())
    assert given.warm_start_settings.fixed_pose_combinations is None          # given settings replace it


def test_two_payload_starts_give_each_payload_three_contacts():
    """A finger may bring a contact to each of two balls: the best starts of two balls held at
    once have ≥ 3 contacts on each (two point contacts never resist the torque about their line)."""
    inst = load_instance("allegro_two_spheres")
    assert WarmStartSettings().combinations(2) == 4 * WarmStartSettings().combinations(1)
    best = WarmStarter(inst).starts(2, seed=0)[0]
    assert best.score > 0.0
    assert all(sum(d.payload == j for d in best.contacts) >= 3 for j in range(2))
    assert len(best.contacts) > len(inst.active_fingers) + 1    # some finger or the palm touches both


def test_reported_grasps_are_distinct(report):
    # starts 1 and 2 of the paper instance converge to the same four contacts and Q, with 3.9° of
    # the thumb's distal joint between them (that link touches nothing): one grasp, reported once
    from cxopt.pipeline import grasp_point, same_grasp

    points = [grasp_point(g) for g in report.grasps]
    for i, a in enumerate(points):
        for b in points[:i]:
            assert not same_grasp(a, b)
            assert a.contacts.keys() != b.contacts.keys() or any(
                np.linalg.norm(a.contacts[k] - b.contacts[k]) > 1e-3 for k in a.contacts)
    dup = [a for a in report.attempts if a.duplicate_of is not None]
    assert dup, "starts 1 and 2 repeat one grasp"
    kept = {g.solver["start"]: p for g, p in zip(report.grasps, points)}
    for a in dup:
        assert a.passed and not a.verified and f"(start {a.duplicate_of})" in a.reasons[-1]
        assert same_grasp(grasp_point(a.grasp), kept[a.duplicate_of])


def test_a_failed_palm_start_is_solved_once_more_without_the_palm(paper):
    """A start that fails with a palm contact is solved once more without it (when every payload
    keeps two contacts); the attempt reports the second solve with both solves' time and
    iterations, and the grasp record the first. A verified start, one without a palm contact
    and one left with a single contact are solved once."""
    from dataclasses import replace
    from types import SimpleNamespace as NS

    from cxopt.pipeline.run import Attempt, Pipeline
    from cxopt.sets import hand_parts
    from cxopt.sets.parts import PALM

    palm = hand_parts(paper.hand)[PALM][0]
    pipe = Pipeline(paper, "optimal", 1, 0)
    start = pipe.starts[0]
    fingers = tuple(NS(link=lk, payload=0) for lk in ("thumb_distal", "index_distal"))
    calls = []

    def fake(i, contacts, verified_first=False):
        calls.append(tuple(c.link for c in contacts))
        ok = len(calls) > 1 or verified_first
        solver = {"active_contacts": [c.link for c in contacts], "iterations": 10 * len(calls), "time": 0.5}
        return Attempt(i, "Solve_Succeeded" if ok else "Maximum_Iterations_Exceeded", ok, 10 * len(calls), 0.5,
                       ok, [] if ok else ["Ipopt: Maximum_Iterations_Exceeded"], 0.2 if ok else 0.0, 1.0,
                       NS(solver=solver), 0.1)

    pipe._attempt = fake
    pipe.starts[0] = replace(start, contacts=(NS(link=palm, payload=0), *fingers))
    a = pipe.attempt(0, loads=False)
    assert calls == [(palm, "thumb_distal", "index_distal"), ("thumb_distal", "index_distal")]
    assert a.verified and (a.iterations, a.time, a.verify_time) == (30, 1.0, 0.2)
    assert a.grasp.solver["first_try"] == {"active_contacts": [palm, "thumb_distal", "index_distal"],
                                           "status": "Maximum_Iterations_Exceeded", "iterations": 10,
                                           "time": 0.5, "reasons": ["Ipopt: Maximum_Iterations_Exceeded"]}
    assert (a.grasp.solver["iterations"], a.grasp.solver["time"]) == (30, 1.0)
    for contacts, first_ok in (((NS(link=palm, payload=0), *fingers), True),       # verified: once
                               (fingers, False),                                    # no palm contact
                               ((NS(link=palm, payload=0), fingers[0]), False)):    # one contact left
        calls.clear()
        pipe._attempt = lambda i, c, ok=first_ok: fake(i, c, verified_first=ok)
        pipe.starts[0] = replace(start, contacts=contacts)
        pipe.attempt(0, loads=False)
        assert len(calls) == 1


def test_pipeline_takes_an_instance_path():
    from cxopt.pipeline import Pipeline

    inst = load_instance("paper_utah_mit_sphere")
    assert Pipeline(inst.path, "optimal", starts=1).instance.name == inst.name


def test_solver_bench_writes_a_page_only_when_asked(tmp_path, monkeypatch, capsys):
    """``python -m cxopt.pipeline.bench`` prints its table; only ``--out`` writes it (and the
    command it records says so), so a run of a few instances never overwrites a committed page."""
    import cxopt.pipeline.bench as bench

    row = {"instance": "paper_utah_mit_sphere", "formulation": "optimal", "cx_dim": 4, "starts": 1, "median_ms": 1.0, "p90_ms": 1.0,
           "median_iter": 3, "verified": 1, "distinct": 1, "build_s": 0.1, "warm_start_s": 0.1, "pipeline_s": 1.0,
           "grasps_per_s": 1.0, "best_q": 0.2, "measure": "q1", "statuses": ["Solve_Succeeded"]}
    monkeypatch.setattr(bench, "bench", lambda names, starts, seed, formulations: [
        dict(row, instance=n, formulation=f) for n in names for f in formulations])
    monkeypatch.chdir(tmp_path)
    assert bench.main(["--starts", "1", "paper_utah_mit_sphere"]) == 0
    assert "| paper_utah_mit_sphere | optimal | 4 | 1 |" in capsys.readouterr().out and not list(tmp_path.rglob("*"))
    args = ["--starts", "1", "--formulation", "optimal", "--formulation", "adequate", "--out", "page.md"]
    assert bench.main([*args, "paper_utah_mit_sphere"]) == 0
    page = (tmp_path / "page.md").read_text()
    assert "--formulation optimal --formulation adequate --out page.md paper_utah_mit_sphere`" in page
    assert "| paper_utah_mit_sphere | adequate |" in page
    assert bench.main(["--formulation", "nope", "paper_utah_mit_sphere"]) == 2       # one line, no solve
    assert bench.main(["no_such_instance"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 2 and "nope" in err and "no_such_instance" in err


def test_free_contacts_choose_then_polish_and_verify():
    """``free_contacts`` (contacts.choose = "both"): a complementarity solve picks the contacts,
    then a fixed-contact solve polishes them; the chosen links touch and carry force, and a
    point verifies on exact geometry — among the paper instance's first six starts, those where
    the solver moves a contact to another link. (Which of them get there varies with the rounding
    of the complementarity phase, which ends at its iteration limit on all six.)"""
    from cxopt.configuration import Configuration
    from cxopt.pipeline.run import Pipeline
    from cxopt.sets.verify import Verifier

    p = Pipeline("paper_utah_mit_sphere", "free_contacts", 6, 0)
    moved = []
    for w in p.starts:
        r = p.nlp.solve(p.space.point(w.x), contacts=w.contacts)
        assert r.phases[0]["phase"] == "complementarity" and r.iterations == sum(ph["iterations"] for ph in r.phases)
        if r.success and [ph["phase"] for ph in r.phases] == ["complementarity", "fixed"] \
                and {c.link for c in r.contacts} != {d.link for d in w.contacts}:
            moved.append(r)
    for r in moved:
        assert r.contacts and all(abs(c.distance) < 1e-6 and c.normal_force > 0 for c in r.contacts)
    verified = [Verifier(p.instance).verify(Configuration(p.instance, r.q, r.poses)).passed for r in moved]
    assert any(verified), verified
