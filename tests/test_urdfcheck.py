"""URDFs urdfdom would reject (or load with an element silently dropped) are one HandError naming
the file, the element and the problem, and nothing reaches the C-level stderr."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from cxopt.errors import HandError
from cxopt.hand.library import load_hand
from cxopt.hand.model import HandModel
from cxopt.hand.resources import allegro_urdf_path
from cxopt.hand.spec import HandSpec
from cxopt.hand.urdfcheck import check_urdf_xml, urdfdom_quiet

DATA = Path(__file__).resolve().parents[1] / "cxopt" / "hand" / "data"
LIMIT = '<limit lower="0" upper="1.5" effort="5" velocity="3"/>'
GOOD = f"""<robot name="h">
  <link name="palm"><collision><origin xyz="0 0 -0.01" rpy="0 0 0"/><geometry><box size="0.08 0.08 0.01"/></geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="palm"/><child link="prox"/><axis xyz="0 1 0"/>{LIMIT}</joint>
  <link name="prox"><inertial><mass value="0.01"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>
    <collision><origin xyz="0 0 0.02" rpy="0 0 0"/><geometry><cylinder radius="0.007" length="0.03"/></geometry></collision></link>
  <joint name="j2" type="revolute"><parent link="prox"/><child link="dist"/><origin xyz="0 0 0.04" rpy="0 0 0"/><axis xyz="0 1 0"/>{LIMIT}</joint>
  <link name="dist"><collision><geometry><sphere radius="0.008"/></geometry></collision></link>
</robot>"""


def _hand(tmp_path, text: str) -> HandModel:
    urdf = tmp_path / "h.urdf"
    urdf.write_text(text)
    return HandModel(HandSpec(name="h", urdf=urdf))


def test_the_base_urdf_loads(tmp_path, capfd):
    hand = _hand(tmp_path, GOOD)
    assert hand.joint_names == ["j1", "j2"] and hand.collision_model.ngeoms == 3
    assert capfd.readouterr().err == ""


@pytest.mark.parametrize("old, new, key, problem", [
    (f'<axis xyz="0 1 0"/>{LIMIT}</joint>\n  <link name="dist">', '<axis xyz="0 1 0"/></joint>\n  <link name="dist">',
     "joint j2", "has no <limit>: a revolute joint needs"),
    ('effort="5" velocity="3"/></joint>\n  <link name="dist">', 'velocity="3"/></joint>\n  <link name="dist">',
     "joint j2", "<limit> needs the attribute 'effort'"),
    ('<parent link="prox"/>', "", "joint j2", "needs <parent link=...>"),
    ('<child link="dist"/>', '<child link="distal"/>', "joint j2", "child link 'distal' is not a <link>"),
    ('type="revolute"><parent link="prox"/>', 'type="hinge"><parent link="prox"/>', "joint j2", "'hinge' is not a URDF joint type"),
    ('<origin xyz="0 0 0.04" rpy="0 0 0"/>', '<origin xyz="0 0.04" rpy="0 0 0"/>', "joint j2", "<origin xyz='0 0.04'> must be 3 numbers"),
    ('name="j2"', 'name="j1"', "joint j1", "defined twice"),
    ('<parent link="palm"/>', '<parent link="dist"/>', "link dist", "not connected to the root link 'palm'"),
    # urdfdom would load these with the element dropped (and print to stderr): a palm without collision
    ('<box size="0.08 0.08 0.01"/>', '<box size="0.08 0.08"/>', "link palm", "<collision>: <box size='0.08 0.08'> must be 3 numbers"),
    ('<sphere radius="0.008"/>', '<capsule radius="0.008" length="0.01"/>', "link dist", "<capsule> is not a URDF shape"),
    ('<cylinder radius="0.007" length="0.03"/>', '<cylinder radius="0.007"/>', "link prox", "<cylinder> needs the attribute 'length'"),
    ('<mass value="0.01"/>', '<mass value="light"/>', "link prox", "<inertial>: needs <mass value=...>"),
    ('<sphere radius="0.008"/>', '<mesh/>', "link dist", "<mesh> needs the attribute 'filename'"),
    ('<sphere radius="0.008"/>', '<mesh filename="no_such.stl"/>', "link dist", "mesh file 'no_such.stl' not found"),
    # urdfdom takes these, the solve cannot use them (NaN axis, a hang, errors naming nothing)
    ('<axis xyz="0 1 0"/>', '<axis xyz="0 0 0"/>', "joint j1", "<axis xyz='0 0 0'> is zero"),
    # its square overflows (Pinocchio's axis becomes 0) or underflows (it stays 1e-300 long)
    ('<axis xyz="0 1 0"/>', '<axis xyz="1e300 0 0"/>', "joint j1", "<axis xyz='1e300 0 0'> is too long to normalise"),
    ('<axis xyz="0 1 0"/>', '<axis xyz="1e-300 0 0"/>', "joint j1", "<axis xyz='1e-300 0 0'> is too short to normalise"),
    # lengths no hand has (coal and the sphere sets lose every millimetre there)
    ('xyz="0 0 0.04"', 'xyz="0 0 1e300"', "joint j2", "<origin xyz='0 0 1e300'> must be within ±100 m"),
    ('<box size="0.08 0.08 0.01"/>', '<box size="1e3 0.08 0.01"/>', "link palm", "<box size='1e3 0.08 0.01'> must be within ±100 m"),
    ('<sphere radius="0.008"/>', '<sphere radius="1e300"/>', "link dist", "<sphere radius='1e300'> must be within ±100 m"),
    ('<origin xyz="0 0 0.02" rpy="0 0 0"/><geometry><cylinder', '<origin xyz="0 0 -200" rpy="0 0 0"/><geometry><cylinder',
     "link prox", "<collision>: <origin xyz='0 0 -200'> must be within ±100 m"),
    ('<sphere radius="0.008"/>', '<sphere radius="0"/>', "link dist", "<collision>: <sphere radius='0'> must be positive"),
    ('<cylinder radius="0.007"', '<cylinder radius="-0.007"', "link prox", "<cylinder radius='-0.007'> must be positive"),
    ('length="0.03"', 'length="0"', "link prox", "<cylinder length='0'> must be positive"),
    ('<box size="0.08 0.08 0.01"/>', '<box size="0.08 0 0.01"/>', "link palm", "<box size='0.08 0 0.01'> must be 3 positive"),
    ('<mass value="0.01"/>', '<mass value="-1"/>', "link prox", "<mass value='-1'> is negative"),
    ('<inertia ixx="1e-6"', '<inertia ixx="-1e-6"', "link prox", "<inertia ixx='-1e-6'>: a moment of inertia cannot be negative"),
    ('<inertia ixx="1e-6"', '<inertia ixx="inf"', "link prox", "<inertia> needs finite numbers for ixx"),
    ('<sphere radius="0.008"/>', '<mesh filename="meshes/empty.stl"/>', "link dist", "(TMP/meshes/empty.stl) is empty"),
    ('<sphere radius="0.008"/>', '<mesh filename="meshes/dir.stl"/>', "link dist", "is a directory, not a mesh file"),
    ('<sphere radius="0.008"/>', '<mesh filename="meshes/text.stl"/>', "link dist", "is not an STL mesh"),
    ('<sphere radius="0.008"/>', '<mesh filename="meshes/cut.stl"/>', "link dist", "a binary STL of 12 triangles needs 684 bytes, it has 184"),
    ('<sphere radius="0.008"/>', '<mesh filename="meshes/text.txt"/>', "link dist", "has an unknown mesh format '.txt'"),
    ('<sphere radius="0.008"/>', '<mesh filename="meshes/text.obj"/>', "link dist", "mesh file 'meshes/text.obj' is not a mesh assimp can read"),
    ('<sphere radius="0.008"/>', '<mesh filename="meshes/box.stl" scale="1 0 1"/>', "link dist", "<mesh scale='1 0 1'> has a zero component"),
    ('<sphere radius="0.008"/>', '<mesh filename="meshes/box.stl" scale="1 nan 1"/>', "link dist", "<mesh scale='1 nan 1'> must be 3 numbers"),
])
def test_a_urdf_urdfdom_rejects_is_one_hand_error(tmp_path, capfd, old, new, key, problem):
    import trimesh

    assert old in GOOD
    meshes = tmp_path / "meshes"
    meshes.mkdir()
    (meshes / "empty.stl").write_bytes(b"")
    (meshes / "dir.stl").mkdir()
    for name in ("text.stl", "text.txt", "text.obj"):
        (meshes / name).write_text("not a mesh\n")
    (meshes / "cut.stl").write_bytes(bytes(80) + (12).to_bytes(4, "little") + bytes(100))   # 12 triangles: 684 bytes
    trimesh.creation.box(extents=[0.01, 0.01, 0.01]).export(meshes / "box.stl")
    with pytest.raises(HandError) as err:
        _hand(tmp_path, GOOD.replace(old, new, 1))
    assert err.value.path == str(tmp_path / "h.urdf") and err.value.key == key
    assert problem.replace("TMP", str(tmp_path)) in err.value.problem and "\n" not in err.value.problem
    assert capfd.readouterr().err == ""            # urdfdom (and assimp) never printed


def test_a_visual_is_checked_for_syntax_only(tmp_path, capfd):
    """cxopt never reads a visual: a zero-size visual shape or a mirrored visual mesh loads."""
    visual = '<visual><geometry><sphere radius="0"/></geometry></visual><visual><geometry><mesh filename="x.stl" scale="-1 1 1"/></geometry></visual>'
    hand = _hand(tmp_path, GOOD.replace('<link name="dist">', f'<link name="dist">{visual}'))
    assert hand.collision_model.ngeoms == 3
    assert capfd.readouterr().err == ""


def test_a_massless_link_loads(tmp_path):
    """A mass of 0 (a dummy link) is no error; a negative one is (the parameter table)."""
    _hand(tmp_path, GOOD.replace('<mass value="0.01"/>', '<mass value="0"/>'))


def test_a_urdf_that_is_not_utf8_is_one_hand_error(tmp_path):
    urdf = tmp_path / "h.urdf"
    urdf.write_bytes(GOOD.replace("<robot", "<!-- \xff --><robot", 1).encode("latin-1"))
    with pytest.raises(HandError, match="not valid XML"):
        HandModel(HandSpec(name="h", urdf=urdf))


def test_urdfdom_output_is_folded_into_one_error(tmp_path, capfd):
    """What urdfdom still prints (here: the XML check bypassed) becomes the HandError's text,
    also when Pinocchio's load succeeds with an element dropped."""
    urdf = tmp_path / "h.urdf"
    for text, said in [(GOOD.replace(LIMIT, "", 1), "does not specify limits"),
                       (GOOD.replace('<box size="0.08 0.08 0.01"/>', '<box size="0.08 0.08"/>'),
                        "Could not parse collision element for Link [palm]")]:
        urdf.write_text(text)
        with pytest.raises(HandError, match=r"urdfdom rejects it: .*" + said.replace("[", r"\[")):
            with urdfdom_quiet(urdf):
                pin.buildModelsFromUrdf(str(urdf), geometry_types=[pin.GeometryType.COLLISION])
        assert capfd.readouterr().err == ""


def test_the_check_accepts_every_shipped_urdf(capfd):
    urdfs = [*DATA.glob("*/*.urdf"), allegro_urdf_path()]
    assert len(urdfs) >= 3
    for urdf in urdfs:
        check_urdf_xml(urdf, ET.parse(urdf).getroot())
    for name in ("utah_mit", "allegro"):
        load_hand(name)
    assert capfd.readouterr().err == ""


def test_a_link_mesh_is_its_convex_hull_to_the_nlp_and_to_coal(tmp_path):
    """README "Hands": a relative mesh path resolves beside the URDF; the NLP's exact link shape,
    its collision spheres and coal's geometry (warm starter, grid, verifier) all cover the gap
    between two blocks of one mesh: its convex hull."""
    import coal
    import numpy as np
    import trimesh

    from cxopt.hand.spheres import sphere_sets
    from cxopt.nlp.linkshapes import link_primitives

    (tmp_path / "meshes").mkdir()
    blocks = [trimesh.creation.box(extents=[0.008, 0.016, 0.03]).apply_translation([x, 0, 0.02]) for x in (-0.012, 0.012)]
    trimesh.util.concatenate(blocks).export(tmp_path / "meshes" / "fork.stl")
    hand = _hand(tmp_path, GOOD.replace('<sphere radius="0.008"/>', '<mesh filename="meshes/fork.stl"/>'))
    gap = np.array([0.0, 0.0, 0.02])                        # between the blocks, in the link frame
    (prim,) = link_primitives(hand)["dist"]
    assert prim.shape.sd((prim.R.T @ (gap - prim.t))[None])[0] < -0.003      # inside the hull
    spheres = sphere_sets(hand.model, hand.collision_model, max_error=0.002, cache=False)["dist"]
    assert np.any(np.linalg.norm(spheres.centers - gap, axis=1) < spheres.radii)
    (gid,) = hand.link_geometries["dist"]
    obj = hand.collision_model.geometryObjects[gid]
    M = obj.placement.actInv(pin.SE3(np.eye(3), gap))          # the gap point in the mesh frame
    d = coal.distance(obj.geometry, coal.Transform3s(), coal.Sphere(0.001),
                      coal.Transform3s(np.eye(3), M.translation), coal.DistanceRequest(), coal.DistanceResult())
    assert isinstance(obj.geometry, coal.ConvexBase)
    assert d == pytest.approx(-0.008 - 0.001, abs=1e-6)      # 8 mm inside the hull's nearest face (y = -8 mm)



def test_a_dae_link_mesh_loads_as_its_hull(tmp_path, cube_dae):
    """A COLLADA link mesh (README "Hands": any format assimp reads) with a scale: the hand
    model's geometry of the link is the convex hull of the scaled cube's 8 corners."""
    import coal
    import numpy as np

    cube_dae(tmp_path / "meshes" / "cube.dae")
    hand = _hand(tmp_path, GOOD.replace('<sphere radius="0.008"/>',
                                        '<mesh filename="meshes/cube.dae" scale="0.004 0.005 0.006"/>'))
    (gid,) = hand.link_geometries["dist"]
    geo = hand.collision_model.geometryObjects[gid].geometry
    assert isinstance(geo, coal.ConvexBase)
    corners = np.array(np.meshgrid(*[[-1, 1]] * 3)).reshape(3, -1).T * [0.004, 0.005, 0.006]
    v = np.array([np.asarray(p, float) for p in geo.points()])
    assert len(v) == 8 and max(np.min(np.linalg.norm(v - c, axis=1)) for c in corners) < 1e-12

def test_a_flat_link_mesh_is_one_hand_error(tmp_path):
    """A mesh without volume has no convex hull (coal's hull builder would crash on it)."""
    import trimesh

    (tmp_path / "meshes").mkdir()
    square = trimesh.Trimesh([[0, 0, 0], [0.01, 0, 0], [0.01, 0.01, 0], [0, 0.01, 0]], [[0, 1, 2], [0, 2, 3]])
    square.export(tmp_path / "meshes" / "flat.stl")
    with pytest.raises(HandError) as err:
        _hand(tmp_path, GOOD.replace('<sphere radius="0.008"/>', '<mesh filename="meshes/flat.stl"/>'))
    assert err.value.key == "link dist" and "no convex hull" in err.value.problem


def test_stderr_is_captured_only_in_the_main_thread(tmp_path):
    """fd 2 is the process's: another thread's load runs uncaptured, fd 2 untouched."""
    import os
    import threading

    urdf = tmp_path / "h.urdf"
    urdf.write_text(GOOD)
    before = os.fstat(2).st_ino
    seen = []

    def load():
        with urdfdom_quiet(urdf):
            seen.append(os.fstat(2).st_ino)

    t = threading.Thread(target=load)
    t.start()
    t.join()
    assert seen == [before] and os.fstat(2).st_ino == before
    with urdfdom_quiet(urdf):
        assert os.fstat(2).st_ino != before                # the main thread captures
    assert os.fstat(2).st_ino == before


def test_a_mirrored_collision_mesh_loads(tmp_path):
    """A negative mesh scale mirrors the mesh (a left hand from a right hand's meshes): no error,
    and the link's hull is the mirror image."""
    import trimesh

    (tmp_path / "meshes").mkdir()
    trimesh.creation.box(extents=[0.01, 0.02, 0.03]).apply_translation([0.01, 0, 0]).export(tmp_path / "meshes" / "b.stl")
    for scale, sign in (("1 1 1", 1), ("-1 1 1", -1)):
        hand = _hand(tmp_path, GOOD.replace('<sphere radius="0.008"/>', f'<mesh filename="meshes/b.stl" scale="{scale}"/>'))
        gid = next(i for i, g in enumerate(hand.collision_model.geometryObjects) if hand.link_of_geometry(i) == "dist")
        g = hand.collision_model.geometryObjects[gid].geometry
        g.computeLocalAABB()
        assert np.asarray(g.aabb_center)[0] == pytest.approx(sign * 0.01, abs=1e-6)


def test_what_exporters_write_and_urdfdom_ignores_loads(tmp_path):
    """A zero axis on a fixed joint (SolidWorks exporter, xacro) and a moment of inertia of
    -5e-20 (float noise for 0) load; a zero axis on a revolute joint is refused (the table)."""
    text = GOOD.replace('<link name="dist"><collision>',
                        '<link name="dist"><inertial><mass value="0.01"/><inertia ixx="-5.42101e-20" ixy="0" '
                        'ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial><collision>')
    text = text.replace("</robot>", '<joint name="tipj" type="fixed"><parent link="dist"/><child link="tip"/>'
                                    '<axis xyz="0 0 0"/></joint><link name="tip"/></robot>')
    assert _hand(tmp_path, text).joint_names == ["j1", "j2"]


def test_a_urdf_of_more_links_than_any_hand_is_one_hand_error(tmp_path):
    """A 3000-link chain ran out of memory building its models (MemoryError, a traceback)."""
    from cxopt.hand.urdfcheck import MAX_LINKS

    links = "".join(f'<link name="l{i}"/>' for i in range(MAX_LINKS + 1))
    urdf = tmp_path / "big.urdf"
    with pytest.raises(HandError) as err:
        check_urdf_xml(urdf, ET.fromstring(f'<robot name="big">{links}</robot>'))
    assert err.value.key == "link" and f"{MAX_LINKS + 1} links" in err.value.problem
