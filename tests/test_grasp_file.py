"""The grasp file format cxopt.grasp/1 round-trips, and bad files give ResultFileError."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cxopt.configuration import Configuration
from cxopt.errors import ResultFileError
from cxopt.grasp import SCHEMA, Contact, make_grasp, read_grasps, write_grasps
from cxopt.instance import load_instance


def _grasp(name="allegro_mesh"):
    inst = load_instance(name)
    cfg = Configuration.nominal(inst)
    c = Contact(link=inst.hand.fingers[0].tip, object=inst.payloads[0].name, point=[0.01, 0.02, 0.03],
                normal=[0.0, 0.0, 1.0], signed_distance=-1e-4)
    return make_grasp(cfg, [c], {"measure": "q1", "value": 0.1}, {"passed": True, "reasons": []},
                      {"method": "test"})


@pytest.mark.parametrize("suffix", [".json", ".jsonl"])
def test_round_trip(tmp_path, suffix):
    g = _grasp()
    path = write_grasps(tmp_path / "sub" / f"g{suffix}", [g, g])
    back = read_grasps(path)
    assert len(back) == 2 and back[0] == g
    d = json.loads(path.read_text().splitlines()[0]) if suffix == ".jsonl" else json.loads(path.read_text())[0]
    assert d["schema"] == SCHEMA
    assert not d["hand_urdf"].startswith("/") or d["hand_urdf"] == g.hand_urdf   # relative when possible
    inst = load_instance("allegro_mesh")
    assert set(d["joints"]) == set(inst.hand.joint_names)
    assert d["objects"][0]["shape"] == "mesh" and "scale" in d["objects"][0]


def test_single_grasp_is_one_object(tmp_path):
    path = write_grasps(tmp_path / "one.json", [_grasp("paper_utah_mit_sphere")])
    d = json.loads(path.read_text())
    assert isinstance(d, dict) and d["objects"][0]["size"] == [0.03]
    assert np.allclose(read_grasps(path)[0].objects[0]["position"], [0.05, 0.0, 0.05])


def _mutated_error(tmp_path, mutate, name: str = "bad.json") -> ResultFileError:
    """The error of reading a good grasp file changed by ``mutate`` (a function of its dict)."""
    d = _grasp("allegro_sphere_table").to_dict()
    mutate(d)
    p = tmp_path / name
    p.write_text(json.dumps(d) + ("\n" if name.endswith(".jsonl") else ""))
    with pytest.raises(ResultFileError) as err:
        read_grasps(p)
    return err.value


@pytest.mark.parametrize("mutate, key", [
    (lambda d: d.pop("joints"), "joints"),
    (lambda d: d.update(schema="other"), "schema"),
    (lambda d: d["objects"][0].update(shape="blob"), "objects[0].shape"),
    (lambda d: d["contacts"][0].update(point=[0, 0]), "contacts[0].point"),
    (lambda d: d["joints"].update({"joint_1.0": "x"}), "joints.joint_1.0"),
    (lambda d: d["obstacles"][0].pop("offset"), "obstacles[0].offset"),
    (lambda d: d["obstacles"][0].update(normal=[1, 0]), "obstacles[0].normal"),
    (lambda d: d["obstacles"][0].update(shape="table"), "obstacles[0].shape"),
    (lambda d: d.update(obstacles={}), "obstacles"),
    (lambda d: d["objects"][0].update(quaternion=[0, 0, 0, 0]), "objects[0].quaternion"),
    (lambda d: d["objects"][0].update(quaternion=[2, 0, 0, 0]), "objects[0].quaternion"),
    (lambda d: d["obstacles"][0].update(quaternion=[0.9, 0, 0, 0]), "obstacles[0].quaternion"),
    (lambda d: d["contacts"][0].update(object="nosuch_obj"), "contacts[0].object"),
    (lambda d: d["obstacles"][0].pop("normal"), "obstacles[0].normal"),
    (lambda d: [d["obstacles"][0].pop(k) for k in ("normal", "offset", "size")], "obstacles[0].normal"),
    (lambda d: d["obstacles"][0].update(normal=[0, 0, 0]), "obstacles[0].normal"),
    (lambda d: d["verification"].update(passed="false"), "verification.passed"),
    (lambda d: d["verification"].update(max_penetration="none"), "verification.max_penetration"),
    (lambda d: d["objects"].append(dict(d["objects"][0])), "objects[1].name"),
    (lambda d: d["obstacles"][0].update(name=d["objects"][0]["name"]), "obstacles[0].name"),
    (lambda d: d["objects"][0].update(size=["big"]), "objects[0].size"),
    (lambda d: d["objects"][0].update(size=[0.03, 0.03]), "objects[0].size"),
    (lambda d: d["objects"][0].update(size=[-0.03]), "objects[0].size"),
    (lambda d: d["objects"][0].update(shape="polytope", size=[0.03] * 3), "objects[0].vertices"),
    (lambda d: d["objects"][0].update(shape="polytope", vertices=[[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]),
     "objects[0].vertices"),
    (lambda d: d["objects"][0].update(mass=0), "objects[0].mass"),
    (lambda d: d["contacts"][0].update(normal=[0, 0, 0]), "contacts[0].normal"),
    (lambda d: d["contacts"][0].update(normal=[5, 0, 0]), "contacts[0].normal"),
    (lambda d: d["contacts"][0].update(signed_distance=float("nan")), "contacts[0].signed_distance"),
    (lambda d: d.update(friction=-0.5), "friction"),
    (lambda d: d.update(friction=float("nan")), "friction"),
    (lambda d: d["quality"].update(value="high"), "quality.value"),
    (lambda d: d["quality"].update(friction_edges=10**6), "quality.friction_edges"),
    (lambda d: d["quality"].update(friction_edges=2), "quality.friction_edges"),
    (lambda d: d.update(squeeze=[]), "squeeze"),
    (lambda d: d.update(pregrasp=[]), "pregrasp"),
    (lambda d: d.update(pregrasp={"joints": [0.1]}), "pregrasp.joints"),
    (lambda d: d.update(pregrasp={"joints": {"joint_0.0": "open"}}), "pregrasp.joints.joint_0.0"),
    (lambda d: d.update(hand_urdf_sha256="abc"), "hand_urdf_sha256"),
    (lambda d: d.update(hand_urdf_sha256=7), "hand_urdf_sha256"),
])
def test_bad_grasp_file(tmp_path, mutate, key):
    assert _mutated_error(tmp_path, mutate).key == key


def test_a_file_error_names_the_file_and_the_key(tmp_path):
    """One clear line: the file, the key and what is wrong (the CLI prints it and exits with 2)."""
    d = _grasp("allegro_sphere_table").to_dict()
    d["contacts"][0]["normal"] = [0, 0, 0]
    p = tmp_path / "bad.jsonl"
    p.write_text(json.dumps(d) + "\n")
    with pytest.raises(ResultFileError) as err:
        read_grasps(p)
    assert str(err.value).startswith(f"{p}: line 1: contacts[0].normal: norm 0 is not 1") and "\n" not in str(err.value)


def test_a_nearly_unit_normal_is_normalised_and_a_null_quality_reads(tmp_path):
    d = _grasp("allegro_sphere_table").to_dict()
    d["contacts"][0]["normal"] = [0.0, 0.0, 1.0004]
    d["quality"]["value"] = None                       # a Q that could not be computed (NaN written as null)
    p = tmp_path / "g.json"
    p.write_text(json.dumps(d))
    (g,) = read_grasps(p)
    assert g.contacts[0].normal == pytest.approx([0.0, 0.0, 1.0], abs=1e-15) and g.quality["value"] is None


def test_bad_jsonl_line(tmp_path):
    p = tmp_path / "bad.jsonl"
    p.write_text(json.dumps(_grasp().to_dict()) + "\n{not json\n")
    with pytest.raises(ResultFileError) as err:
        read_grasps(p)
    assert err.value.key == "line 2"


def test_file_from_another_machine_finds_a_shipped_hand_by_name(tmp_path):
    """A ``hand_urdf`` that does not exist here (another machine's venv) falls back to the
    shipped hand named by ``hand``; an unknown hand keeps its path (and fails where it is used)."""
    d = _grasp("allegro_sphere").to_dict()
    here = d["hand_urdf"]
    d["hand_urdf"] = "../../elsewhere/venv/allegro_right_hand.urdf"
    p = tmp_path / "moved.json"
    p.write_text(json.dumps(d))
    assert read_grasps(p)[0].hand_urdf == str(load_instance("allegro_sphere").hand.urdf_path) == here
    d["hand"] = "my_hand"
    p.write_text(json.dumps(d))
    assert read_grasps(p)[0].hand_urdf.endswith("elsewhere/venv/allegro_right_hand.urdf")


def test_obstacles_are_placed_in_the_file_as_the_verifier_places_them(tmp_path):
    """A table fixed to the ball is written in the hand root frame at each grasp's ball pose: from
    the file alone, its plane is tangent to the ball and its coal distance to every hand link is
    the one of the instance's own placement."""
    import coal
    import pinocchio as pin

    inst = load_instance("allegro_sphere_table")
    rng = np.random.default_rng(0)
    for _ in range(5):
        t = rng.uniform(inst.payloads[0].position_lower, inst.payloads[0].position_upper)
        cfg = Configuration(inst, rng.uniform(inst.hand.lower, inst.hand.upper), [(t, np.array([1.0, 0, 0, 0]))])
        g = make_grasp(cfg, [], {"measure": "q1", "value": 0.0}, {"passed": False}, {"method": "test"})
        o = read_grasps(write_grasps(tmp_path / "t.json", [g]))[0].obstacles[0]
        assert o["shape"] == "plane" and o["frame"] == "ball"
        w, x, y, z = o["quaternion"]
        M = pin.SE3(pin.Quaternion(w, x, y, z).toRotationMatrix(), np.array(o["position"]))
        n = M.rotation @ np.array(o["normal"])
        assert abs(n @ (t - M.translation) - o["offset"] - inst.payloads[0].shape.radius) < 1e-12   # tangent
        plane = coal.Halfspace(np.array(o["normal"], float), o["offset"])
        ref = inst.obstacles[0].shape.coal_geometry()
        for gid, go in enumerate(inst.hand.collision_model.geometryObjects):
            d = [coal.distance(go.geometry, cfg.geometry_placement(gid), geo, P, coal.DistanceRequest(),
                               coal.DistanceResult()) for geo, P in ((plane, M), (ref, cfg.obstacle_placement(0)))]
            assert d[0] == pytest.approx(d[1], abs=1e-12)


def test_a_file_without_obstacles_reads_as_none(tmp_path):
    d = _grasp().to_dict()
    assert d["obstacles"] == []
    del d["obstacles"]                     # files written before obstacles were recorded
    p = tmp_path / "old.json"
    p.write_text(json.dumps(d))
    assert read_grasps(p)[0].obstacles == []


def test_the_file_says_how_it_was_checked(tmp_path):
    """The root link the poses are in, Q1's conventions (cone edges, torque scale per payload)
    and the tolerances of the verification travel with each grasp."""
    inst = load_instance("allegro_two_spheres")
    d = json.loads(write_grasps(tmp_path / "g.json", [_grasp("allegro_two_spheres")]).read_text())
    assert d["frame"] == inst.hand.root == inst.hand.model.frames[1].name
    assert d["quality"]["friction_edges"] == inst.friction_edges
    assert d["quality"]["torque_scale"] == [p.shape.radius for p in inst.payloads]
    assert d["verification"]["tolerances"]["penetration"] == inst.thresholds.penetration_tolerance
    assert read_grasps(tmp_path / "g.json")[0].frame == inst.hand.root


def test_a_failed_write_leaves_no_temp_file(tmp_path):
    """Writing over a folder fails (OSError) and removes its ``.tmp`` file; the folder stays."""
    (tmp_path / "g.json").mkdir()
    with pytest.raises(OSError):
        write_grasps(tmp_path / "g.json", [_grasp("paper_utah_mit_sphere")])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.json"] and (tmp_path / "g.json").is_dir()


@pytest.mark.parametrize("name", ["bin.json", "bin.jsonl"])
def test_a_binary_file_is_a_result_file_error(tmp_path, name):
    p = tmp_path / name
    p.write_bytes(b'{"schema": "\xa6\xff\x00"}')
    with pytest.raises(ResultFileError) as err:
        read_grasps(p)
    assert err.value.key == "" and "not UTF-8 text (byte 0x" in err.value.problem and "on line 1)" in err.value.problem


def test_a_nearly_unit_quaternion_is_normalised(tmp_path):
    """Within QUATERNION_NORM_TOL of norm 1 (numbers rounded by hand) a quaternion is read as
    the unit quaternion of its direction; an exact one is read as written."""
    from cxopt.grasp import QUATERNION_NORM_TOL

    d = _grasp("allegro_sphere_table").to_dict()
    exact = list(d["obstacles"][0]["quaternion"])
    d["objects"][0]["quaternion"] = [0.7071, 0.0, 0.7071, 0.0]
    p = tmp_path / "rounded.json"
    p.write_text(json.dumps(d))
    g = read_grasps(p)[0]
    assert np.allclose(g.objects[0]["quaternion"], [2 ** -0.5, 0, 2 ** -0.5, 0], atol=1e-15)
    assert g.obstacles[0]["quaternion"] == exact
    assert abs(np.linalg.norm([0.7071, 0.7071]) - 1) < QUATERNION_NORM_TOL


def test_a_plane_needs_no_size(tmp_path):
    d = _grasp("allegro_sphere_table").to_dict()
    del d["obstacles"][0]["size"]
    p = tmp_path / "plane.json"
    p.write_text(json.dumps(d))
    assert read_grasps(p)[0].obstacles[0]["size"] == []


@pytest.mark.parametrize("text, name", [("", "e.jsonl"), ("\n\n", "e.jsonl"), ("[]", "e.json")])
def test_a_file_without_grasps_reads_empty_or_fails_when_grasps_are_needed(tmp_path, text, name):
    p = tmp_path / name
    p.write_text(text)
    assert read_grasps(p) == []
    with pytest.raises(ResultFileError, match="no grasps in the file"):
        read_grasps(p, allow_empty=False)


def test_the_file_names_its_urdfs_hash_and_the_cli_warns_when_the_urdf_differs(tmp_path, capsys):
    """``hand_urdf_sha256`` is the SHA-256 of the URDF's bytes; ``cxopt show`` (as ``cxopt
    validate``) says in one line when the file at ``hand_urdf`` is another, and goes on."""
    import hashlib
    from pathlib import Path

    from cxopt.cli import main
    from cxopt.grasp_hand import urdf_differs, urdf_warning

    g = _grasp("allegro_sphere")
    assert g.hand_urdf_sha256 == hashlib.sha256(Path(g.hand_urdf).read_bytes()).hexdigest()
    assert not urdf_differs(g) and urdf_warning([g], [0], "f.json") == ""
    path = write_grasps(tmp_path / "g.json", [g])
    assert read_grasps(path)[0].hand_urdf_sha256 == g.hand_urdf_sha256
    d = g.to_dict()
    d["hand_urdf_sha256"] = "0" * 64
    path.write_text(json.dumps(d))
    other = read_grasps(path)
    assert urdf_differs(other[0])
    pytest.importorskip("matplotlib")
    assert main(["show", str(path), "--out", str(tmp_path / "g.png")]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "hand_urdf_sha256: its grasp was made with another URDF" in err[0]
    d.pop("hand_urdf_sha256")
    path.write_text(json.dumps(d))
    assert read_grasps(path)[0].hand_urdf_sha256 == "" and not urdf_differs(read_grasps(path)[0])


def test_readme_lists_every_field_a_file_has():
    """The README's format table names every top-level field written (and a batch line's task)."""
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    section = text.split("## Grasp file format (`cxopt.grasp/1`)", 1)[1].split("\n## ", 1)[0]
    listed = {name for row in section.splitlines() if row.startswith("| `")
              for name in re.findall(r"`(\w+)`", row.split("|")[1])}
    assert set(_grasp("allegro_sphere_table").to_dict()) | {"task"} <= listed


BIG = 10 ** 400                         # a JSON integer beyond any float


@pytest.mark.parametrize("mutate, key", [
    (lambda d: d.update(friction=BIG), "friction"),
    (lambda d: d["joints"].update({"joint_1.0": BIG}), "joints.joint_1.0"),
    (lambda d: d["objects"][0].update(size=[BIG]), "objects[0].size"),
    (lambda d: d["objects"][0].update(mass=BIG), "objects[0].mass"),
    (lambda d: d["objects"][0].update(position=[BIG, 0, 0]), "objects[0].position"),
    (lambda d: d["contacts"][0].update(signed_distance=BIG), "contacts[0].signed_distance"),
    (lambda d: d["quality"].update(value=BIG), "quality.value"),
])
def test_an_integer_too_large_for_a_float_names_its_key_not_its_digits(tmp_path, mutate, key):
    err = _mutated_error(tmp_path, mutate, "big.jsonl")
    assert err.key == f"line 1: {key}" and "0" * 30 not in str(err)


@pytest.mark.parametrize("name, text, key", [
    ("deep.jsonl", "[" * 100_000 + "]" * 100_000 + "\n", "line 1"),
    ("deep.json", '{"a": ' + "[" * 100_000 + "]" * 100_000 + "}", ""),
])
def test_a_json_file_nested_too_deeply_is_its_error(tmp_path, name, text, key):
    p = tmp_path / name
    p.write_text(text)
    with pytest.raises(ResultFileError) as err:
        read_grasps(p)
    assert (err.value.path, err.value.key) == (str(p), key) and "nested too deeply" in err.value.problem


@pytest.mark.parametrize("mutate, key", [
    (lambda d: d.update(instance="\ud800"), "instance"),
    (lambda d: d["contacts"][0].update(link="\ud800"), "contacts[0].link"),
    (lambda d: (d["objects"][0].update(name="\udcff"), d["contacts"][0].update(object="\udcff")), "objects[0].name"),
    (lambda d: d["joints"].update({"\udcff": 0.0}), "joints.\udcff"),
])
def test_a_lone_surrogate_is_not_text(tmp_path, mutate, key):
    """``"\\ud800"`` is valid JSON but no Unicode text (it cannot be printed or given to MuJoCo)."""
    err = _mutated_error(tmp_path, mutate)      # json.dumps' ensure_ascii: written as the escape \ud800
    assert err.key == key and "not valid Unicode text" in err.problem
    str(err).encode()                           # the message prints (the surrogate escaped)


@pytest.mark.parametrize("mutate, key", [
    (lambda d: d["objects"][0].update(name=""), "objects[0].name"),
    (lambda d: d["objects"][0].update(name="hand"), "objects[0].name"),
    (lambda d: d["objects"][0].update(name="a\nb"), "objects[0].name"),
    (lambda d: d["obstacles"][0].update(name=" "), "obstacles[0].name"),
    (lambda d: d.update(hand_urdf="a" * 300 + ".urdf"), "hand_urdf"),
    (lambda d: d.update(hand_urdf="/tmp/x\x00.urdf"), "hand_urdf"),
    (lambda d: d["objects"][0].update(shape="mesh", mesh="a" * 300 + ".obj", scale=1.0), "objects[0].mesh"),
    (lambda d: d["objects"][0].update(shape="mesh", mesh="x\x00.obj", scale=1.0), "objects[0].mesh"),
])
def test_names_as_an_instances_and_paths_no_file_can_have(tmp_path, mutate, key):
    """Payload names as an instance file allows them; a path too long or with a NUL byte is
    its key's error (not ``OSError``, ``ValueError``), the NUL escaped in the message."""
    err = _mutated_error(tmp_path, mutate)
    assert err.key == key and "\x00" not in str(err) and "\n" not in str(err)


@pytest.mark.parametrize("mutate, key", [
    (lambda d: d["objects"][0].update(position=[1e20, 0.0, 0.05]), "objects[0].position"),
    (lambda d: d["objects"][0].update(position=[0.0, -101.0, 0.0]), "objects[0].position"),
    (lambda d: d["obstacles"][0].update(offset=1e6), "obstacles[0].offset"),
    (lambda d: d["objects"][0].update(shape="polytope", size=[0.0], vertices=[[0, 0, 0], [1e9, 0, 0], [0, 1, 0], [0, 0, 1]]),
     "objects[0].vertices"),
])
def test_coordinates_beyond_any_hand_are_refused(tmp_path, mutate, key):
    """A payload 1e20 m away "held" in the hold test (a double there moves by nothing): positions,
    a plane's offset and vertices beyond ±MAX_LENGTH are the key's error."""
    from cxopt.values import MAX_LENGTH

    err = _mutated_error(tmp_path, mutate)
    assert err.key == key and f"±{MAX_LENGTH:g} m" in err.problem
