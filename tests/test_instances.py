"""Instance files: every shipped one loads with the documented dimensions; every error path
gives an InstanceError naming the file and the key."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cxopt.errors import HandError, InputError, InstanceError
from cxopt.instance import load_instance, shipped_instances

REQUIRED = ["paper_utah_mit_sphere", "utah_mit_sphere", "utah_mit_box", "allegro_sphere", "allegro_box",
            "allegro_cylinder", "allegro_mesh", "allegro_sphere_table", "allegro_two_spheres"]


def test_required_instances_are_shipped():
    assert set(REQUIRED) <= set(shipped_instances())


@pytest.mark.parametrize("name", sorted(shipped_instances()))
def test_shipped_instance_loads(name):
    inst = load_instance(name)
    assert inst.name == name
    assert inst.cx_dim == len(inst.free_joints) + sum(p.pose_dim for p in inst.payloads)
    hand = inst.hand
    assert np.all(inst.q_nominal >= hand.lower - 1e-12) and np.all(inst.q_nominal <= hand.upper + 1e-12)


def test_paper_dimensions():
    box = load_instance("utah_mit_box")
    assert box.cx_dim == 22 and box.largest_subspace_dim == 10          # the paper's sec. IV
    paper = load_instance("paper_utah_mit_sphere")
    assert paper.cx_dim == 4 and paper.largest_subspace_dim == 4
    assert paper.active_fingers == ["thumb", "index"] or set(paper.active_fingers) == {"thumb", "index"}
    i = paper.hand.joint_index("thumb_roll")
    assert math.isclose(paper.q_nominal[i], math.radians(-13.0))
    assert load_instance("utah_mit_sphere").cx_dim == 19
    assert load_instance("allegro_two_spheres").cx_dim == 22


BASE = """
name = "t"
hand = "allegro"
[joints]
free = ["joint_1.0", "joint_13.0"]
[[payloads]]
name = "ball"
shape = "sphere"
radius = 0.03
position = [0.06, 0.0, 0.07]
"""


def test_base_is_valid(write_toml):
    inst = load_instance(write_toml(BASE))
    assert inst.cx_dim == 2


@pytest.mark.parametrize("edit, key", [
    (lambda s: "colour = 3\n" + s, "colour"),                                        # unknown key
    (lambda s: s.replace("radius = 0.03", "radius = -0.03"), "payloads[0].radius"),   # negative size
    (lambda s: s.replace("radius = 0.03", "radius = nan"), "payloads[0].radius"),     # NaN
    (lambda s: s.replace("radius = 0.03", 'radius = "big"'), "payloads[0].radius"),   # wrong type
    (lambda s: s.replace('"joint_13.0"]', '"joint_99"]'), "joints.free"),             # unknown joint
    (lambda s: s.replace('shape = "sphere"', 'shape = "torus"'), "payloads[0].shape"),
    (lambda s: s.replace("position = [0.06, 0.0, 0.07]", "position = [0.06, 0.0]"), "payloads[0].position"),
    (lambda s: s.split("[[payloads]]")[0], "payloads"),                               # empty payload list
    (lambda s: s.replace('hand = "allegro"', 'hand = "nohand"'), "hand"),
    (lambda s: s.replace('hand = "allegro"', 'hand = "missing.urdf"'), "hand"),
    (lambda s: s + 'free = ["x"]\nposition_lower = [0.1, 0, 0]\nposition_upper = [0.0, 0, 0]\n',
     "payloads[0].position_lower"),                                                    # lower > upper
    (lambda s: s + 'free = ["x"]\n', "payloads[0].position_lower"),                    # bounds missing
    (lambda s: s + 'free = ["rotation"]\n', "payloads[0].free"),                       # sphere rotation
    (lambda s: s + 'free = ["x", "x"]\nposition_lower = [0, 0, 0]\nposition_upper = [0.1, 0, 0]\n',
     "payloads[0].free"),                                                                # listed twice
    (lambda s: s + 'quaternion = [1.0, 1.0, 0.0, 0.0]\n', "payloads[0].quaternion"),   # not unit
    (lambda s: s + "[contact]\nfriction = 0\n", "contact.friction"),
    (lambda s: s + '[quality]\nmeasure = "q9"\n', "quality.measure"),
    (lambda s: s + "[joints]\n", ""),                                                  # invalid TOML
    (lambda s: s.replace("[joints]", "[joints]\nvalues = { \"joint_1.0\" = 500.0 }"), "joints.values.joint_1.0"),
    (lambda s: s + '[[obstacles]]\nshape = "plane"\nnormal = [0, 0, 1]\noffset = 0\nframe = "cup"\n',
     "obstacles[0].frame"),
])
def test_instance_errors_name_the_key(write_toml, edit, key):
    path = write_toml(edit(BASE))
    with pytest.raises(InstanceError) as err:
        load_instance(path)
    assert err.value.path == str(path)
    assert err.value.key == key
    assert str(path) in str(err.value)


def test_missing_mesh_file(write_toml):
    text = BASE.replace('shape = "sphere"\nradius = 0.03', 'shape = "mesh"\nfile = "nothere.obj"')
    path = write_toml(text)
    with pytest.raises(InstanceError) as err:
        load_instance(path)
    assert err.value.key.startswith("payloads[0]")


def test_missing_instance_file(tmp_path):
    with pytest.raises(InstanceError):
        load_instance(tmp_path / "nope.toml")
    with pytest.raises(InstanceError):
        load_instance("no_such_instance")


def test_bad_urdf_is_a_hand_error(write_toml, tmp_path):
    (tmp_path / "bad.urdf").write_text("<robot name='x'><link name='a'/><joint")
    path = write_toml(BASE.replace('hand = "allegro"', 'hand = "bad.urdf"'))
    with pytest.raises(InputError) as err:
        load_instance(path)
    assert isinstance(err.value, HandError) and "bad.urdf" in err.value.path


def test_ycb_instance_centres_the_mesh(tmp_path):
    """The YCB benchmark's instances: the mesh re-centred on its bounding box, a 22-D Allegro
    instance that loads; a missing object is one line and exit code 2."""
    import trimesh

    from cxopt.pipeline.ycb import main, ycb_instance

    src = tmp_path / "src"
    src.mkdir()
    trimesh.creation.box(extents=[0.04, 0.03, 0.02]).apply_translation([0.1, -0.05, 0.01]).export(src / "brick.obj")
    inst = load_instance(ycb_instance(src / "brick.obj", tmp_path / "out"))
    assert inst.name == "allegro_ycb_brick" and inst.cx_dim == 22
    shape = inst.payloads[0].shape
    assert np.allclose(shape.vertices.min(axis=0), [-0.02, -0.015, -0.01])
    assert np.allclose(shape.vertices.max(axis=0), [0.02, 0.015, 0.01])
    odd = src / 'a "quoted" \\ name.obj'  # quotes and a backslash stay escaped in the TOML
    trimesh.creation.box(extents=[0.04, 0.03, 0.02]).export(odd)
    assert load_instance(ycb_instance(odd, tmp_path / "out")).name == 'allegro_ycb_a "quoted" \\ name'
    assert main(["--dir", str(src), "--out", str(tmp_path / "x.md"), "nope"]) == 2


@pytest.mark.parametrize("body, message", [
    ("<link name='palm'/><link name='tip'/>"                                   # a rigid URDF
     "<joint name='fix' type='fixed'><parent link='palm'/><child link='tip'/></joint>", "no movable joint"),
    ("<link name='palm'/><joint name='j' type='revolute'><parent link='palm'/>"  # caught before urdfdom,
     "<child link='nosuch'/><limit lower='0' upper='1'/></joint>", "child link 'nosuch'"),  # which prints
])
def test_a_urdf_cxopt_cannot_use_is_one_hand_error(write_toml, tmp_path, capfd, body, message):
    (tmp_path / "hand.urdf").write_text(f"<robot name='h'>{body}</robot>")
    path = write_toml(BASE.replace('hand = "allegro"', 'hand = "hand.urdf"'))
    with pytest.raises(HandError, match=message):
        load_instance(path)
    assert capfd.readouterr().err == ""
