"""Pictures (cxopt.viz) and ``cxopt show``."""

from __future__ import annotations

import copy

import numpy as np
import pytest

pytest.importorskip("matplotlib")

import cxopt.cli as cli  # noqa: E402
from cxopt.grasp import write_grasps  # noqa: E402
from cxopt.hand.library import load_hand  # noqa: E402
from cxopt.sim.convex import mesh_volume  # noqa: E402
from cxopt.sim.fixture import ball_grasp  # noqa: E402
from cxopt.viz import meshes  # noqa: E402
from cxopt.viz.scene import grasp_scene, view_direction  # noqa: E402

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def grasps():
    hand = load_hand("allegro")
    tips = ["link_3.0_tip", "link_7.0_tip", "link_11.0_tip", "link_15.0_tip"]
    g = ball_grasp(hand, tips, 0.03, [0.11, 0.02, 0.03])
    box = copy.deepcopy(g)
    box.objects[0].update(shape="box", size=[0.02, 0.02, 0.02], quaternion=[0.92388, 0.0, 0.38268, 0.0])
    return [g, box]


@pytest.fixture
def run_cli(monkeypatch, capsys):
    monkeypatch.setattr(cli, "SUBCOMMANDS", ("validate", "show"))

    def run(*argv):
        code = cli.main(list(map(str, argv)))
        out = capsys.readouterr()
        return code, out.out, out.err

    return run


@pytest.mark.parametrize("mesh, volume", [
    (meshes.sphere(1.0, 32), 4 / 3 * np.pi), (meshes.box([1, 2, 3]), 48.0),
    (meshes.cylinder(1.0, 1.0, 64), 2 * np.pi), (meshes.capsule(1.0, 1.0, 32), 2 * np.pi + 4 / 3 * np.pi),
    (meshes.ellipsoid([1, 2, 3], 32), 8 * np.pi), (meshes.convex_hull(np.eye(3).tolist() + [[0, 0, 0]]), 1 / 6)])
def test_meshes_are_closed_outward_and_the_right_size(mesh, volume):
    assert mesh_volume(*mesh) == pytest.approx(volume, rel=0.02)


def test_scene_has_every_collision_shape(grasps):
    hand = load_hand("allegro")
    scene = grasp_scene(grasps[0])
    assert sum(p.kind == "hand" for p in scene.parts) == hand.collision_model.ngeoms
    assert [p.name for p in scene.parts if p.kind == "payload"] == ["ball"]
    assert scene.points.shape == scene.normals.shape == (len(grasps[0].contacts), 3)
    ball = next(p for p in scene.parts if p.kind == "payload")
    r = np.linalg.norm(ball.vertices - grasps[0].objects[0]["position"], axis=1)
    assert np.allclose(r, 0.03)
    d = view_direction(scene)
    assert np.linalg.norm(d) == pytest.approx(1.0)


def test_a_table_is_drawn_and_the_camera_stays_on_its_free_side(grasps, tmp_path, run_cli):
    """A plane obstacle is drawn as a patch of it through the payload's tangent point, and the
    view is taken from its free side (else the picture would show the table's underside)."""
    g = copy.deepcopy(grasps[0])
    c = np.array(g.objects[0]["position"])
    g.obstacles = [{"name": "table", "shape": "plane", "size": [], "normal": [-1.0, 0.0, 0.0], "offset": -0.03,
                    "frame": "ball", "position": c.tolist(), "quaternion": [1.0, 0.0, 0.0, 0.0]}]
    scene = grasp_scene(g)
    table = next(p for p in scene.parts if p.kind == "obstacle")
    assert np.allclose(table.vertices[:, 0], c[0] + 0.03)                       # on the plane x = c_x + r
    assert np.allclose(table.vertices.mean(axis=0), c + [0.03, 0.0, 0.0])       # around the tangent point
    lo, hi = scene.bounds()
    camera = c + 2.0 * np.max(hi - lo) * view_direction(scene)
    assert camera[0] < c[0] + 0.03                                               # the free side
    path = write_grasps(tmp_path / "t.json", [g])
    for renderer in ("matplotlib", "auto"):
        code, out, _ = run_cli("show", path, "--renderer", renderer, "--out", tmp_path / f"{renderer}.png")
        assert code == 0 and (tmp_path / f"{renderer}.png").read_bytes()[:8] == PNG


def test_show_writes_png(grasps, tmp_path, run_cli):
    path = write_grasps(tmp_path / "g.jsonl", grasps)
    code, out, _ = run_cli("show", path, "--index", 0, "--renderer", "matplotlib", "--out", tmp_path / "one.png")
    assert code == 0 and "matplotlib" in out
    assert (tmp_path / "one.png").read_bytes()[:8] == PNG
    code, out, _ = run_cli("show", path, "--renderer", "matplotlib", "--view", 30, 20, "--out", tmp_path / "grid.png")
    assert code == 0 and "2 grasps" in out
    assert (tmp_path / "grid.png").stat().st_size > (tmp_path / "one.png").stat().st_size / 2


def test_show_draws_the_pregrasp_and_squeeze_poses(tmp_path, run_cli):
    """``--pose pregrasp`` / ``squeeze`` draw the hand at the file's pose: a picture unlike the
    grasp's; a grasp without that pose is one line naming it, exit 2."""
    from pathlib import Path

    from cxopt.cli.show import posed
    from cxopt.grasp import read_grasps

    src = Path(__file__).resolve().parents[1] / "results" / "physics" / "solver_allegro_sphere.jsonl"
    g = next(x for x in read_grasps(src) if x.pregrasp.get("joints"))
    assert posed(g, "pregrasp", src).joints == {**g.joints, **g.pregrasp["joints"]} != g.joints
    assert posed(g, "grasp", src) is g
    moved = copy.deepcopy(g)                     # the wrist 1 cm back: payloads and contacts move by −wrist
    moved.pregrasp["wrist"] = [0.0, 0.0, -0.01]
    at = posed(moved, "pregrasp", src)
    np.testing.assert_allclose(np.subtract(at.objects[0]["position"], g.objects[0]["position"]), [0, 0, 0.01])
    np.testing.assert_allclose(np.subtract(at.contacts[0].point, g.contacts[0].point), [0, 0, 0.01])
    assert posed(moved, "squeeze", src).objects == g.objects
    from cxopt.viz.picture import _title
    assert _title(0, at, "pregrasp").endswith("pregrasp pose, wrist moved 10 mm")
    moved.pregrasp["wrist"] = [0.0, 0.0, 0.0]
    assert _title(0, moved, "pregrasp").endswith("· pregrasp pose")
    path = write_grasps(tmp_path / "g.json", [g])
    sizes = {}
    for pose in ("grasp", "pregrasp", "squeeze"):
        code, out, _ = run_cli("show", path, "--pose", pose, "--renderer", "matplotlib", "--view", 30, 20,
                               "--out", tmp_path / f"{pose}.png")
        assert code == 0 and (pose == "grasp" or f"(1 grasp at its {pose} pose," in out)
        sizes[pose] = (tmp_path / f"{pose}.png").read_bytes()
    assert sizes["pregrasp"] != sizes["grasp"]
    closed = copy.deepcopy(g)
    closed.pregrasp = {**g.pregrasp, "joints": None, "reason": "at a 2.5 mm retreat: test"}
    code, _, err = run_cli("show", write_grasps(tmp_path / "c.json", [closed]), "--pose", "pregrasp",
                           "--out", tmp_path / "x.png")
    assert code == 2 and "pregrasp.joints" in err and "test" in err and len(err.strip().splitlines()) == 1


def test_show_auto_renderer(grasps, tmp_path, run_cli):
    """MuJoCo's offscreen renderer where OpenGL works, else the Matplotlib fallback: a PNG either way."""
    path = write_grasps(tmp_path / "g.json", grasps[:1])
    code, out, _ = run_cli("show", path, "--out", tmp_path / "auto.png")
    assert code == 0 and ("mujoco" in out or "matplotlib" in out)
    assert (tmp_path / "auto.png").read_bytes()[:8] == PNG


def test_show_errors(grasps, tmp_path, run_cli):
    path = write_grasps(tmp_path / "g.json", grasps[:1])
    for argv in (["show", tmp_path / "missing.json", "--out", tmp_path / "x.png"],
                 ["show", path, "--index", 5, "--out", tmp_path / "x.png"],
                 ["show", path, "--out", tmp_path / "x.jpg"]):
        code, out, err = run_cli(*argv)
        assert code == 2 and len(err.strip().splitlines()) == 1 and err.startswith("cxopt show: error:")


@pytest.mark.parametrize("view", [("inf", "0"), ("nan", "nan")])
def test_show_needs_finite_view_angles(grasps, tmp_path, run_cli, view):
    path = write_grasps(tmp_path / "g.json", grasps[:1])
    code, out, err = run_cli("show", path, "--out", tmp_path / "x.png", "--view", *view)
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and "--view" in err
    assert not (tmp_path / "x.png").exists()


@pytest.mark.parametrize("mutate, key", [
    (lambda g: g.objects[0].update(size=["big"]), "objects[0].size"),
    (lambda g: g.objects[0].update(shape="polytope", size=[0.03] * 3), "objects[0].vertices"),
    (lambda g: setattr(g, "friction", -0.5), "friction"),
    (lambda g: g.quality.update(value="high"), "quality.value"),
    (lambda g: setattr(g.contacts[0], "normal", [0.0, 0.0, 0.0]), "contacts[0].normal"),
    (lambda g: setattr(g.contacts[0], "link", "nolink"), "contacts[0].link"),
])
def test_show_rejects_what_validate_rejects(grasps, tmp_path, run_cli, mutate, key):
    """The grasp reader's checks (and the URDF's links) hold for cxopt show as for validate:
    one line naming the file and the key, exit code 2, no picture."""
    g = copy.deepcopy(grasps[0])
    mutate(g)
    path = write_grasps(tmp_path / "g.json", [g])
    code, out, err = run_cli("show", path, "--out", tmp_path / "x.png")
    assert code == 2 and out == "" and err.strip().splitlines()[0].startswith(f"cxopt show: error: {path}: {key}:")
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "x.png").exists()


# ------------------------------------------------------------------------------ CX-space slices
@pytest.fixture(scope="module")
def utah_sphere_grasp():
    try:
        from cxopt.instance import load_instance

        load_instance("utah_mit_sphere")
    except ImportError as exc:                       # a colleague's module not there yet
        pytest.skip(f"instances cannot be loaded yet ({exc})")
    hand = load_hand("utah_mit")
    g = ball_grasp(hand, ["thumb_distal", "index_distal", "middle_distal", "ring_distal"], 0.03,
                   [0.06, 0.0, 0.06], instance="utah_mit_sphere")
    end = np.r_[g.q(hand.joint_names), g.objects[0]["position"]]
    start = np.r_[(hand.lower + hand.upper) / 2, [0.05, 0.0, 0.05]]
    g.solver["path"] = [list(start + t * (end - start)) for t in np.linspace(0, 1, 5)]
    return g


def test_slice_data(utah_sphere_grasp):
    from cxopt.viz.slice_data import boundary, compute_slice

    d = compute_slice(utah_sphere_grasp, "thumb_proximal", "thumb_medial", resolution=9)
    assert d.u.shape == d.v.shape == (9,)
    pay = d.sets["payload[thumb|ball]"]
    assert pay.shape == (9, 9) and pay.any() and not pay.all()
    assert boundary(pay).any() and not (boundary(pay) & ~pay).any()
    assert "self[thumb]" in d.sets and "payload[index|ball]" not in d.sets   # index does not move here
    assert d.quality.shape == (9, 9) and d.path.shape == (5, 2)
    np.testing.assert_allclose(d.path[-1], d.point)


def test_show_slice_cli(utah_sphere_grasp, tmp_path, run_cli):
    path = write_grasps(tmp_path / "g.json", [utah_sphere_grasp])
    code, out, _ = run_cli("show", path, "--slice", "ball.x", "ball.z", "--resolution", 7,
                           "--out", tmp_path / "slice.png")
    assert code == 0 and (tmp_path / "slice.png").read_bytes()[:8] == PNG
    code, _, err = run_cli("show", path, "--slice", "ball.x", "nope", "--out", tmp_path / "s.png")
    assert code == 2 and "unknown CX coordinate 'nope'" in err


def test_boundary_of_a_disc():
    from cxopt.viz.slice_data import boundary

    y, x = np.mgrid[-5:6, -5:6]
    disc = x ** 2 + y ** 2 <= 9
    b = boundary(disc)
    assert b[5, 2] and b[5, 8] and not b[5, 5] and b.sum() < disc.sum()
    assert not boundary(np.ones((4, 4), bool)).any()           # the slice's edge is no boundary


def test_success_chart_has_one_bar_per_file_and_instance(tmp_path):
    """A group per instance with a bar for each file that has it (no empty slots), the verified
    grasps' rate where a file has any, else all grasps' (marked *)."""
    from cxopt.viz.success import bar_layout, success_figure

    def summary(grasps, passed, verified, verified_passed):
        return {"grasps": grasps, "passed": passed, "success_rate": passed / grasps, "verified": verified,
                "verified_passed": verified_passed,
                "verified_success_rate": verified_passed / verified if verified else None}

    doc = {"files": [
        {"file": "a.jsonl", "summary": {"instances": {"ball": summary(4, 3, 4, 3)}}},
        {"file": "b.jsonl", "summary": {"instances": {"cube": summary(2, 0, 2, 0)}}},
        {"file": "grid.json", "summary": {"instances": {"ball": summary(10, 1, 0, 0)}}},
    ]}
    instances, bars = bar_layout(doc)
    assert instances == ["ball", "cube"]
    assert [(b.file, b.group, b.text) for b in bars] == [(0, 0, "3/4"), (2, 0, "1/10*"), (1, 1, "0/2")]
    assert [b.rate for b in bars] == [0.75, 0.1, 0.0]
    ball = [b for b in bars if b.group == 0]
    assert ball[0].x < 0 < ball[1].x and ball[0].width == ball[1].width == 0.4
    cube = next(b for b in bars if b.group == 1)
    assert (cube.x, cube.width) == (1.0, 0.8)                 # alone in its group: centred, full width
    success_figure(doc, tmp_path / "s.png")
    assert (tmp_path / "s.png").read_bytes()[:8] == PNG
