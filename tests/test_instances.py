"""Instance files: every shipped one loads with the documented dimensions; every error path
gives an InstanceError naming the file and the key."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from cxopt.errors import HandError, InputError, InstanceError
from cxopt.instance import load_instance, shipped_instances
from cxopt.pipeline.overlap import fixed_links, overlaps
from cxopt.pipeline.reach import out_of_reach
from cxopt.pipeline.sizes import implausible_sizes

DATA = Path(__file__).resolve().parents[1] / "cxopt" / "hand" / "data"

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


PLANE = '[[obstacles]]\nshape = "plane"\nnormal = [0, 0, 1]\noffset = -0.1\n'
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
    # out of range: solve's OverflowError (μ = 1e300), grid's 7 GiB cone (10⁹ edges)
    (lambda s: s + "[contact]\nfriction = 1e300\n", "contact.friction"),
    (lambda s: s + "[contact]\nfriction = 10.5\n", "contact.friction"),
    (lambda s: s + "[quality]\nfriction_edges = 1000000000\n", "quality.friction_edges"),
    (lambda s: s + "[quality]\nfriction_edges = 257\n", "quality.friction_edges"),
    (lambda s: s + "mass = 1e300\n", "payloads[0].mass"),                                # loads overflow
    (lambda s: s + "mass = 1001\n", "payloads[0].mass"),
    # names that would write files outside --out (cxopt grid, cxopt compare)
    (lambda s: s.replace('name = "t"', 'name = "../../escaped"'), "name"),
    (lambda s: s.replace('name = "t"', 'name = "sub/evil"'), "name"),
    (lambda s: s.replace('name = "t"', 'name = ".hidden"'), "name"),
    (lambda s: s.replace('name = "t"', 'name = ""'), "name"),
    # bounds with nothing freed, lower > upper on a frozen component
    (lambda s: s + "position_lower = [0, 0, 0]\n", "payloads[0].position_lower"),
    (lambda s: s + "position_upper = [0.1, 0.1, 0.1]\n", "payloads[0].position_upper"),
    (lambda s: s + 'free = ["x"]\nposition_lower = [0.0, 0.1, 0]\nposition_upper = [0.1, 0.0, 0.1]\n',
     "payloads[0].position_lower"),
    # payload and obstacle names
    (lambda s: s.replace('name = "ball"', 'name = ""'), "payloads[0].name"),
    (lambda s: s.replace('name = "ball"', 'name = "hand"'), "payloads[0].name"),
    (lambda s: s + PLANE + 'name = "ball"\n', "obstacles[0].name"),
    (lambda s: s + PLANE + 'name = "wall"\n' + PLANE + 'name = "wall"\n', "obstacles[1].name"),
    (lambda s: s + PLANE + 'name = ""\n', "obstacles[0].name"),
    # coordinates beyond any hand (MAX_LENGTH): a payload at 1e20 m "held" in the hold test
    (lambda s: s.replace("position = [0.06, 0.0, 0.07]", "position = [1e20, 0.0, 0.07]"), "payloads[0].position[0]"),
    (lambda s: s + 'free = ["z"]\nposition_lower = [0, 0, -1000]\nposition_upper = [0, 0, 0.1]\n',
     "payloads[0].position_lower[2]"),
    (lambda s: s + '[[obstacles]]\nshape = "sphere"\nradius = 0.01\nposition = [0, 500, 0]\n', "obstacles[0].position[1]"),
    (lambda s: s + '[[obstacles]]\nshape = "plane"\nnormal = [0, 0, 1]\noffset = -1e20\n', "obstacles[0].offset"),
    (lambda s: s.replace('shape = "sphere"\nradius = 0.03', 'shape = "polytope"\n'
                         'vertices = [[0, 0, 0], [1e9, 0, 0], [0, 0.03, 0], [0, 0, 0.03]]'), "payloads[0].vertices"),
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
    odd_inst = load_instance(ycb_instance(odd, tmp_path / "out"))   # the instance's name names files: made safe
    assert (odd_inst.name, odd_inst.payloads[0].name) == ("allegro_ycb_a__quoted____name", 'a "quoted" \\ name')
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


PAPER_PALM = ("position = [0.05, 0.0, 0.05]", "position = [0.058, 0.0, -0.06]")   # 26 mm into the palm plate


@pytest.mark.parametrize("name", sorted(shipped_instances()))
def test_no_shipped_payload_overlaps_the_fixed_hand(name):
    assert overlaps(load_instance(name)) == ([], [])


def test_a_frozen_payload_in_the_palm_or_a_frozen_finger_is_an_instance_error(write_toml):
    """The palm, and the paper instance's frozen middle and ring fingers, never move: a frozen
    ball deeper than the penetration tolerance inside them is an error naming the link (the
    middle fingertip: a 9 mm sphere 22 mm from the ball's centre, 30 + 9 - 22 = 17 mm deep)."""
    text = load_instance("paper_utah_mit_sphere").path.read_text()
    inst = load_instance(write_toml(text))
    assert "palm" in fixed_links(inst) and "middle_distal" in fixed_links(inst)
    assert "index_distal" not in fixed_links(inst)
    for position, link, depth in [("[0.058, 0.0, -0.06]", "palm", 26.0),
                                  ("[0.0, -0.025, 0.12]", "middle_distal", 17.0)]:
        path = write_toml(text.replace("position = [0.05, 0.0, 0.05]", f"position = {position}"))
        errors, warnings = overlaps(load_instance(path))
        assert len(errors) == 1 and warnings == []
        err = errors[0]
        assert err.path == str(path) and err.key == "payloads[0].position"
        assert f"{depth:.1f} mm inside link {link}" in err.problem


def test_a_free_payload_in_the_palm_everywhere_in_its_bounds_is_a_warning(write_toml):
    text = load_instance("paper_utah_mit_sphere").path.read_text()
    bounds = '\nfree = ["x", "z"]\nposition_lower = [0.05, 0, -0.07]\nposition_upper = [0.065, 0, {z}]'
    inside = load_instance(write_toml(text.replace(PAPER_PALM[0], PAPER_PALM[1] + bounds.format(z=-0.05))))
    errors, warnings = overlaps(inside)
    assert errors == [] and len(warnings) == 1
    assert "payloads[0].position" in warnings[0] and "every corner of its position bounds" in warnings[0]
    # bounds that reach out of the palm (z up to 0.1): no warning, the solver can move the ball out
    out = load_instance(write_toml(text.replace(PAPER_PALM[0], PAPER_PALM[1] + bounds.format(z=0.1)), "out.toml"))
    assert overlaps(out) == ([], [])


def test_a_mesh_payload_is_placed_by_its_file_origin_not_its_centroid(write_toml, tmp_path):
    """instances/README.md: ``position`` places the mesh file's origin; the box written 40 mm
    off its file's origin sits 40 mm from ``position``, and the origin itself lies outside it."""
    import trimesh

    from cxopt.cxspace import CXSpace

    trimesh.creation.box(extents=[0.02, 0.02, 0.02]).apply_translation([0.04, 0, 0]).export(tmp_path / "off.obj")
    inst = load_instance(write_toml(BASE.replace('shape = "sphere"\nradius = 0.03', 'shape = "mesh"\nfile = "off.obj"')))
    shape = inst.payloads[0].shape
    assert np.allclose(shape.vertices.mean(axis=0), [0.04, 0, 0], atol=1e-9)   # not re-centred
    cfg = CXSpace(inst).point(CXSpace(inst).nominal())
    M = cfg.payload_placement(0)
    assert np.allclose(M.translation, [0.06, 0.0, 0.07])                     # = position
    box_centre = M.act(np.array([0.04, 0.0, 0.0]))
    assert shape.sd(M.actInv(box_centre)[None])[0] == pytest.approx(-0.01, abs=1e-6)
    assert shape.sd(M.actInv(M.translation)[None])[0] == pytest.approx(0.03, abs=1e-6)  # origin outside


BALL = 'shape = "sphere"\nradius = 0.03'
BOX_OBSTACLE = ('[[obstacles]]\nname = "wall"\nshape = "box"\nhalf_extents = {h}\nframe = "hand"\n'
                'position = [0, 0, -1]\n')


@pytest.mark.parametrize("payload, obstacle, key, says", [
    ('shape = "sphere"\nradius = 25', "", "payloads[0].radius", "reaches 25 m from its centre"),   # mm as m
    ('shape = "sphere"\nradius = 0.0005', "", "payloads[0].radius", "only 0.5 mm"),
    ('shape = "box"\nhalf_extents = [0.0005, 0.0005, 0.0005]', "", "payloads[0].half_extents", "only 0.866 mm"),
    ('shape = "cylinder"\nradius = 0.02\nhalf_length = 40', "", "payloads[0].half_length", "40 m"),
    ('shape = "ellipsoid"\nsemi_axes = [30, 20, 10]', "", "payloads[0].semi_axes", "30 m"),
    (BALL, BOX_OBSTACLE.format(h="[500, 500, 10]"), "obstacles[0].half_extents", "50 × the hand's reach"),
    (BALL, BOX_OBSTACLE.format(h="[0.0004, 0.0004, 0.0004]"), "obstacles[0].half_extents", "only 0.693 mm"),
])
def test_a_size_in_another_unit_is_a_warning_naming_its_key(write_toml, payload, obstacle, key, says):
    path = write_toml(BASE.replace(BALL, payload) + obstacle)
    (w,) = implausible_sizes(load_instance(path))
    assert w.startswith(f"{path}: {key}: ") and says in w and w.endswith("sizes are in metres")


def test_plausible_sizes_are_silent(write_toml):
    """Up to 5 × the Allegro's reach (0.196 m) for a payload, 50 × for an obstacle, down to
    1 mm; a thin plate and a plane have no implausible size."""
    plate = 'shape = "box"\nhalf_extents = [0.05, 0.05, 0.0004]'
    table = '[[obstacles]]\nshape = "plane"\nnormal = [0, 0, 1]\noffset = -0.1\nframe = "hand"\n'
    for payload, obstacle in [('shape = "sphere"\nradius = 0.0011', ""), ('shape = "sphere"\nradius = 0.95', ""),
                              (plate, table), (BALL, BOX_OBSTACLE.format(h="[5, 5, 5]"))]:
        assert implausible_sizes(load_instance(write_toml(BASE.replace(BALL, payload) + obstacle))) == []


def test_a_mesh_in_millimetres_names_its_scale_and_is_sized_about_its_centroid(write_toml, tmp_path):
    import trimesh

    trimesh.creation.box(extents=[20, 20, 20]).export(tmp_path / "mm.obj")              # 20 mm written as 20
    trimesh.creation.box(extents=[0.02] * 3).apply_translation([3.0, 0, 0]).export(tmp_path / "far.obj")
    mesh = BASE.replace(BALL, 'shape = "mesh"\nfile = "{f}"')
    (w,) = implausible_sizes(load_instance(write_toml(mesh.format(f="mm.obj"))))
    assert "payloads[0].scale" in w and "17.32 m" in w
    assert implausible_sizes(load_instance(write_toml(mesh.format(f="mm.obj") + "scale = 0.001\n"))) == []
    assert implausible_sizes(load_instance(write_toml(mesh.format(f="far.obj")))) == []    # 3 m off its origin


@pytest.mark.parametrize("name", sorted(shipped_instances()))
def test_no_shipped_size_is_implausible(name):
    inst = load_instance(name)
    assert implausible_sizes(inst) == [] and out_of_reach(inst) == []


def test_a_mass_in_grams_is_a_warning_naming_its_key(write_toml):
    path = write_toml(BASE + "mass = 150\n")                              # 150 g written as 150
    (w,) = implausible_sizes(load_instance(path))
    assert w == (f"{path}: payloads[0].mass: payload ball weighs 150 kg, more than 20 kg: "
                 "masses are in kilograms")
    assert implausible_sizes(load_instance(write_toml(BASE + "mass = 19.5\n"))) == []


def test_a_hand_in_millimetres_is_a_warning_naming_its_urdf(write_toml, tmp_path):
    """A URDF whose lengths are millimetres written as metres: the hand reaches ~100 m."""
    from cxopt.hand.library import load_hand

    text = (DATA / "utah_mit" / "utah_mit.urdf").read_text()
    scaled = re.sub(r'(xyz|size)="([^"]+)"', lambda m: f'{m[1]}="' + " ".join(
        f"{1000 * float(v):g}" for v in m[2].split()) + '"', text)
    scaled = re.sub(r'(radius|length)="([^"]+)"', lambda m: f'{m[1]}="{1000 * float(m[2]):g}"', scaled)
    (tmp_path / "mm.urdf").write_text(scaled)
    spec = (DATA / "utah_mit" / "utah_mit.toml").read_text()
    spec = re.sub(r'^urdf = .*$', 'urdf = "mm.urdf"', spec, flags=re.M)
    (tmp_path / "mm.toml").write_text(spec)
    assert load_hand(tmp_path / "mm.toml").extent > 100
    path = write_toml(BASE.replace('hand = "allegro"', f'hand = "{tmp_path / "mm.toml"}"')
                      .replace('free = ["joint_1.0", "joint_13.0"]', 'free = ["index_medial"]')
                      .replace("[0.06, 0.0, 0.07]", "[60, 0, 70]"))
    warnings = implausible_sizes(load_instance(path))
    assert any(w.startswith(f"{tmp_path / 'mm.urdf'}: hand ") and "more than 2 m: URDF lengths are in metres" in w
               for w in warnings)


@pytest.mark.parametrize("position, free, says", [
    ("[0.5, 0.0, 0.07]", "", "stays at least 0.4749 m from the hand's root and"),
    ("[0.5, 0.0, 0.07]", 'free = ["x"]\nposition_lower = [0.4, -0.1, 0]\nposition_upper = [0.6, 0.1, 0.1]',
     "stays at least 0.3761 m from the hand's root within its position bounds"),
])
def test_a_payload_out_of_reach_is_a_warning_naming_its_position(write_toml, position, free, says):
    path = write_toml(BASE.replace("[0.06, 0.0, 0.07]", position) + free + "\n")
    (w,) = out_of_reach(load_instance(path))
    assert w.startswith(f"{path}: payloads[0].position: payload ball ") and says in w
    assert "no link of hand allegro reaches beyond 0.2249 m: no contact is possible" in w


def test_a_payload_within_reach_of_its_bounds_is_silent(write_toml):
    """Out of reach at its nominal position, but its x bounds come back to the hand."""
    free = 'free = ["x"]\nposition_lower = [0.0, -0.1, 0]\nposition_upper = [0.6, 0.1, 0.1]\n'
    assert out_of_reach(load_instance(write_toml(BASE.replace("[0.06, 0.0, 0.07]", "[0.5, 0.0, 0.07]") + free))) == []


def test_an_instance_by_relative_path_finds_its_relative_mesh(monkeypatch):
    """``cxopt check instances/allegro_mesh.toml`` from the repository root: the mesh path is
    relative to the instance's folder once, not twice."""
    root = Path(__file__).resolve().parents[1]
    monkeypatch.chdir(root)
    inst = load_instance("instances/allegro_mesh.toml")
    assert Path(inst.payloads[0].shape.to_dict()["mesh"]) == root / "instances" / "meshes" / "peanut.obj"


def test_default_payload_and_obstacle_names_count_past_nine(write_toml):
    extra = "".join(f'[[payloads]]\nshape = "sphere"\nradius = 0.005\nposition = [0.05, {0.02 * k - 0.1:.2f}, 0.3]\n'
                    for k in range(11))
    inst = load_instance(write_toml(BASE + extra + PLANE * 11))
    assert [p.name for p in inst.payloads] == ["ball"] + [f"payload{k}" for k in range(1, 12)]
    assert [o.name for o in inst.obstacles] == [f"obstacle{k}" for k in range(11)]


def test_a_safe_name_and_the_documented_friction_range_load(write_toml):
    inst = load_instance(write_toml(BASE.replace('name = "t"', 'name = "a-b_c.2"')
                                    + "[contact]\nfriction = 10\n[quality]\nfriction_edges = 64\n"))
    assert (inst.name, inst.friction, inst.friction_edges) == ("a-b_c.2", 10.0, 64)


def test_an_instance_file_that_is_not_utf8_names_the_byte_and_line(tmp_path):
    path = tmp_path / "bin.toml"
    path.write_bytes(b'name = "t"\n# \xff\n')
    with pytest.raises(InstanceError) as err:
        load_instance(path)
    assert err.value.key == "" and "not UTF-8 text (byte 0xff on line 2)" in err.value.problem


BIG = "1" + "0" * 400                   # valid TOML, beyond any float


@pytest.mark.parametrize("edit, key", [
    (lambda s: s.replace("radius = 0.03", f"radius = {BIG}"), "payloads[0].radius"),
    (lambda s: s.replace("position = [0.06, 0.0, 0.07]", f"position = [{BIG}, 0.0, 0.07]"), "payloads[0].position[0]"),
    (lambda s: s + f"[contact]\nfriction = {BIG}\n", "contact.friction"),
    (lambda s: s + f"[quality]\nfriction_edges = {BIG}\n", "quality.friction_edges"),
    (lambda s: s.replace("[joints]", f'[joints]\nvalues = {{ "joint_1.0" = {BIG} }}'), "joints.values.joint_1.0"),
    (lambda s: s + PLANE.replace("[0, 0, 1]", f"[0, 0, {BIG}]"), "obstacles[0].normal"),
])
def test_an_integer_too_large_for_a_float_names_its_key_not_its_digits(write_toml, edit, key):
    path = write_toml(edit(BASE))
    with pytest.raises(InstanceError) as err:
        load_instance(path)
    assert (err.value.path, err.value.key) == (str(path), key)
    assert "finite" in err.value.problem and "0" * 30 not in str(err.value)


def test_a_toml_file_nested_too_deeply_is_its_error(write_toml):
    path = write_toml(BASE + "deep = " + "[" * 50_000 + "]" * 50_000 + "\n")
    with pytest.raises(InstanceError) as err:
        load_instance(path)
    assert (err.value.path, err.value.key) == (str(path), "") and "nested too deeply" in err.value.problem


@pytest.mark.parametrize("edit, key", [
    (lambda s: s.replace('hand = "allegro"', f'hand = "{"a" * 300}.urdf"'), "hand"),
    (lambda s: s.replace('hand = "allegro"', 'hand = "x\\u0000.urdf"'), "hand"),
    (lambda s: s.replace('shape = "sphere"\nradius = 0.03', f'shape = "mesh"\nfile = "{"a" * 300}.obj"'),
     "payloads[0].file"),
    (lambda s: s.replace('shape = "sphere"\nradius = 0.03', 'shape = "mesh"\nfile = "pea\\u0000nut.obj"'),
     "payloads[0].file"),
])
def test_a_path_no_file_can_have_is_the_error_of_its_key(write_toml, edit, key):
    """A name too long for the system, a NUL byte: the key's error (not ``OSError`` or
    ``ValueError``), its message one printable line (the NUL escaped)."""
    path = write_toml(edit(BASE))
    with pytest.raises(InstanceError) as err:
        load_instance(path)
    assert (err.value.path, err.value.key) == (str(path), key)
    assert "\x00" not in str(err.value) and ("File name too long" in str(err.value) or "\\x00" in str(err.value))


@pytest.mark.parametrize("name", ["a\x7fb", "a\u202eb", "a\u2028b", "a\x85b", "a" * 101, " "])
def test_an_instance_name_without_control_characters_and_at_most_100_characters(write_toml, name):
    path = write_toml(BASE.replace('name = "t"', f"name = {json.dumps(name)}"))
    with pytest.raises(InstanceError) as err:
        load_instance(path)
    assert err.value.key == "name" and "\x7f" not in str(err.value) and "\u202e" not in str(err.value)
    assert load_instance(write_toml(BASE.replace('name = "t"', f'name = "{"a" * 100}"'))).name == "a" * 100


@pytest.mark.parametrize("table, key", [("payloads", "payloads[0].name"), ("obstacles", "obstacles[0].name")])
def test_payload_and_obstacle_names_hold_no_control_characters(write_toml, table, key):
    text = BASE.replace('name = "ball"', 'name = "a\\nb"') if table == "payloads" else BASE + PLANE + 'name = "a\\tb"\n'
    with pytest.raises(InstanceError) as err:
        load_instance(write_toml(text))
    assert err.value.key == key and "\n" not in str(err.value) and "\t" not in str(err.value)
