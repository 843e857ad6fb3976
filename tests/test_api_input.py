"""Bad arguments to the Python API are one CxoptError naming the argument, never a bare
TypeError, KeyError or AttributeError from inside the library (found by an outside audit of the
API on 2026-12-24)."""

from __future__ import annotations

import numpy as np
import pytest

import cxopt
from cxopt.configuration import Configuration
from cxopt.errors import InputError, InstanceError, ResultFileError
from cxopt.grasp import Grasp, read_grasps, write_grasps
from cxopt.instance import load_instance
from cxopt.nlp import build_nlp
from cxopt.pipeline.run import Pipeline
from cxopt.pipeline.warmstart import WarmStartSettings
from cxopt.quality.loads import gravity_wrench, solve_loads
from cxopt.sets.verify import verify


@pytest.fixture(scope="module")
def paper():
    return load_instance("paper_utah_mit_sphere")


@pytest.fixture(scope="module")
def nlp(paper):
    return build_nlp(paper, "optimal", contacts=["thumb_distal", "index_distal"])


@pytest.mark.parametrize("bad", [42, None, 1.5, ["paper_utah_mit_sphere"]])
def test_an_instance_that_is_none_is_an_instance_error(bad):
    for call in (lambda: cxopt.solve(bad, starts=1), lambda: build_nlp(bad), lambda: Pipeline(bad, "optimal", 1, 0)):
        with pytest.raises(InstanceError, match="instance: must be an Instance, a shipped instance name"):
            call()


def test_a_folder_is_no_instance_file(tmp_path):
    with pytest.raises(InstanceError, match="is a directory, not an instance file"):
        load_instance(tmp_path)


@pytest.mark.parametrize("kwargs, key", [
    ({"jit": "no"}, "jit"), ({"slots": "3"}, "slots"), ({"slots": 0}, "slots"),
    ({"contacts": 5}, "contacts"), ({"contacts": "thumb_distal"}, "contacts"),
])
def test_build_nlp_checks_its_arguments(paper, kwargs, key):
    with pytest.raises(InputError, match=f"<input>: {key}: "):
        build_nlp(paper, "optimal", **kwargs)


def test_a_single_pair_outside_a_list_says_so(paper):
    with pytest.raises(InputError, match=r"'ball' is not a contact link .*\(a \(link, payload\) pair goes inside the list\)"):
        build_nlp(paper, "optimal", contacts=("thumb_distal", "ball"))


@pytest.mark.parametrize("call, key", [
    (lambda n: n.block("nope"), "block"),
    (lambda n: n.variable_group("nope"), "variable group"),
    (lambda n: n.solve("abc"), "x0"),
    (lambda n: n.solve(None), "x0"),
    (lambda n: n.solve((np.zeros(3), [])), "x0 q"),
    (lambda n: n.solve((n.instance.q_nominal, [])), "x0 poses"),
    (lambda n: n.solve(np.full(4, np.nan)), "x0"),
    (lambda n: n.solve(np.zeros(4), ["max_iter"]), "options"),
    (lambda n: n.solve(np.zeros(4), x_ref="abc"), "x_ref"),
    (lambda n: n.solve(np.zeros(4), offsets={"thumb_distal": 1e-3}), "offsets"),
    (lambda n: n.solve(np.zeros(4), offsets={("nope", "ball"): 1e-3}), "offsets"),
    (lambda n: n.solve(np.zeros(4), offsets={("thumb_distal", "ball"): "x"}), "offsets"),
])
def test_nlp_methods_check_their_arguments(nlp, call, key):
    with pytest.raises(InputError, match=f"<input>: {key}: "):
        call(nlp)


def test_the_joint_limit_residual_is_the_returned_point_s(nlp):
    """``q_lim`` is the bounds' violation of the point Ipopt returned, before ``x`` is clipped
    onto the bounds (it was computed after, so always 0); a start beyond the limits is moved
    onto them before Ipopt runs."""
    import time

    upper = nlp.instance.hand.upper[[nlp.instance.hand.joint_index(j) for j in nlp.instance.free_joints]]
    res = nlp.solve(np.full(4, 10.0), {"max_iter": 0})
    assert np.all(res.x <= upper) and 0.0 <= res.residuals["q_lim"] <= 1e-7
    st = nlp._setting(nlp.contacts, False)
    z = res.z.copy()
    z[nlp.variable_group("x").cols] = upper + 0.25
    out = nlp._result(z, False, "test", 0.0, st, {}, [], None, time.perf_counter())
    assert out.residuals["q_lim"] == pytest.approx(0.25) and np.allclose(out.x, upper)


def test_pipeline_checks_its_arguments(paper):
    with pytest.raises(InputError, match="warm_start: must be a WarmStartSettings"):
        Pipeline(paper, "optimal", 1, 0, warm_start={"n": 3})
    # the settings check themselves, and so does a formulation object made in code
    for field, value, says in (("poses", 0, "must be >= 1"), ("samples_per_finger", 2.5, "whole number"),
                               ("fixed_pose_combinations", 2.5, "whole number"), ("inner", -1e-3, "length >= 0"),
                               ("outer", float("nan"), "length >= 0"), ("payload_factor", True, "whole number")):
        with pytest.raises(InputError, match=f"WarmStartSettings: {field}: .*{says}"):
            WarmStartSettings(**{field: value})
    import dataclasses

    from cxopt.nlp.formulation import load_formulation
    odd = dataclasses.replace(load_formulation("adequate"), fixed_pose_combinations=2.5)
    with pytest.raises(InputError, match="fixed_pose_combinations"):
        Pipeline(paper, odd, 1, 0)
    with pytest.raises(InputError, match="jit: must be True, False or None"):
        Pipeline(paper, "optimal", 1, 0, jit="no")
    pipe = Pipeline(paper, "optimal", 2, 0)
    for i in (2, -1, "0", 1.0, True):
        with pytest.raises(InputError, match=r"i: must be a start index, a whole number 0 ≤ i < 2"):
            pipe.attempt(i)


def test_a_grasp_of_another_instance_is_one_input_error(paper, tmp_path):
    allegro = load_instance("allegro_sphere")
    g = Grasp(instance="allegro_sphere", hand="allegro", hand_urdf=str(allegro.hand.spec.urdf),
              joints=dict(zip(allegro.hand.joint_names, allegro.q_nominal.tolist())),
              objects=[{"name": "ball", "position": [0.0, 0.0, 0.1], "quaternion": [1.0, 0.0, 0.0, 0.0]}],
              friction=0.5)
    with pytest.raises(InputError, match="grasp of allegro_sphere: joints: no value for joint"):
        Configuration.of_grasp(paper, g)
    two = Grasp(**{**g.__dict__, "objects": g.objects * 2})
    with pytest.raises(InputError, match=r"objects: \['ball', 'ball'\] are not the payloads \['ball'\]"):
        Configuration.of_grasp(allegro, two)
    with pytest.raises(InputError, match="cfg: must be a Configuration of instance paper_utah_mit_sphere"):
        verify(paper, {"q": 1})
    # a Configuration of another hand's instance (it was verified against the wrong geometry)
    with pytest.raises(InputError, match="cfg: is a Configuration of instance allegro_sphere .hand allegro., "
                                         "not of this verifier's paper_utah_mit_sphere"):
        verify(paper, Configuration.nominal(allegro))
    assert verify(paper, Configuration.nominal(load_instance("paper_utah_mit_sphere"))).reasons   # the same frame


def test_grasp_files_take_paths_and_grasp_lists(tmp_path):
    for bad in (5, None):
        with pytest.raises(ResultFileError, match="path: must be a file path"):
            read_grasps(bad)
    with pytest.raises(InputError, match="grasps: must be a list of Grasp records"):
        write_grasps(tmp_path / "g.jsonl", [{"instance": "x"}])
    (tmp_path / "a.jsonl").write_text("[1, 2]\n")
    with pytest.raises(ResultFileError, match=r"a\.jsonl: line 1: a grasp must be a JSON object"):
        read_grasps(tmp_path / "a.jsonl")


@pytest.mark.parametrize("kwargs, key", [
    ({"f_min": "x"}, "f_min"), ({"tol": "x"}, "tol"), ({"tol": -1.0}, "tol"), ({"max_iter": 0}, "max_iter"),
])
def test_the_load_qp_checks_its_numbers(kwargs, key):
    p = np.array([[0.03, 0.0, 0.0], [-0.03, 0.0, 0.0]])
    n = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    with pytest.raises(InputError, match=f"<input>: {key}: "):
        solve_loads(p, n, 0.5, np.zeros(3), np.zeros(6), **kwargs)
    with pytest.raises(InputError, match="mass: must be a number"):
        gravity_wrench("a")


def test_grasp_loads_take_contact_records(paper):
    from cxopt.pipeline.loads import grasp_loads

    with pytest.raises(InputError, match=r"contacts: \('thumb_distal', 'ball'\): give the grasp's Contact records"):
        grasp_loads(paper, Configuration.nominal(paper), [("thumb_distal", "ball")])


def test_a_json_key_given_twice_is_one_result_file_error(tmp_path):
    """JSON readers keep the last of two equal keys silently; cxopt's grasp files refuse them."""
    f = tmp_path / "g.jsonl"
    f.write_text('{"schema": "a", "schema": "b"}\n')
    with pytest.raises(ResultFileError, match=r"g\.jsonl: line 1: an object has the key 'schema' twice"):
        read_grasps(f)


def test_a_status_decided_before_ipopt_says_why(paper):
    """A contact on a link frozen away from the ball: the solve ends before Ipopt runs, and the
    attempt's reason says which row (not just "Ipopt: Infeasible_Constant_Constraint")."""
    pipe = Pipeline(paper, "optimal", 1, 0)
    res = pipe.nlp.solve(pipe.space.point(pipe.starts[0].x), contacts=["palm", "thumb_distal"])
    assert res.status == "Infeasible_Constant_Constraint" and res.iterations == 0
    reasons = pipe._check(res)[2]
    assert reasons[0].startswith("Infeasible_Constant_Constraint (before Ipopt ran): payload[palm|ball] palm: "
                                 "active contact at constant distance")


@pytest.mark.parametrize("q, poses, key", [
    (np.zeros(3), [(np.zeros(3), [1.0, 0.0, 0.0, 0.0])], "q"),
    (None, [], "poses"),
    (None, [([0.0, 0.0], [1.0, 0.0, 0.0, 0.0])], "poses"),
    (None, [([0.0, 0.0, 0.1], [0.0, 0.0, 0.0, 0.0])], "poses"),
    (np.nan, [([0.0, 0.0, 0.1], [1.0, 0.0, 0.0, 0.0])], "q"),
    (None, 5, "poses"),
])
def test_a_configuration_checks_its_joints_and_poses(paper, q, poses, key):
    """A Configuration (read by every exact set test) of wrong shapes, NaN joints or a zero
    quaternion is one InputError, not Pinocchio's ValueError or ArgumentError or an SVD that
    does not converge."""
    q = paper.q_nominal if q is None else (np.full(paper.hand.nq, q) if np.isscalar(q) else q)
    with pytest.raises(InputError, match=f"<input>: {key}: "):
        Configuration(paper, q, poses)


def test_an_unknown_payload_name_is_one_instance_error(paper):
    from cxopt.errors import InstanceError

    assert paper.payload("ball").name == "ball"
    with pytest.raises(InstanceError, match="no payload 'cube'; payloads: ball"):
        paper.payload("cube")
