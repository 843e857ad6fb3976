"""Triangle meshes: exact sd against brute force + winding numbers and coal, the B-spline
smooth sd, the grid cache, errors, the shipped peanut and (when present) a YCB mesh."""

from __future__ import annotations

import casadi as ca
import coal
import numpy as np
import pytest
import trimesh

from conftest import REPO, ycb_dir
from cxopt.errors import GeometryError
from cxopt.geometry import TriangleMesh, make_shape
from cxopt.geometry import mesh as mesh_mod
from cxopt.geometry._triangles import nearest_on_mesh_brute

PEANUT = REPO / "instances" / "meshes" / "peanut.obj"


@pytest.fixture(autouse=True)
def _no_disk_cache(monkeypatch):
    monkeypatch.setenv("CXOPT_CACHE_DIR", "")


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("meshes")
    trimesh.creation.icosphere(subdivisions=2, radius=0.03).export(d / "ball.obj")
    trimesh.creation.box(extents=[0.04, 0.03, 0.02]).export(d / "brick.stl")
    open_mesh = trimesh.creation.icosphere(subdivisions=1, radius=0.03)
    trimesh.Trimesh(open_mesh.vertices, open_mesh.faces[1:]).export(d / "open.obj")
    (d / "junk.obj").write_text("this is not a mesh\x00\x01")
    return d


def winding_inside(p, V, F):
    """Inside test by the generalised winding number (Van Oosterom–Strackee solid angles)."""
    a, b, c = (V[F[:, i]][None] - p[:, None] for i in range(3))
    la, lb, lc = (np.linalg.norm(x, axis=2) for x in (a, b, c))
    det = np.einsum("ijk,ijk->ij", a, np.cross(b, c))
    den = la * lb * lc + np.einsum("ijk,ijk->ij", a, b) * lc + np.einsum("ijk,ijk->ij", a, c) * lb \
        + np.einsum("ijk,ijk->ij", b, c) * la
    return np.sum(2 * np.arctan2(det, den), axis=1) / (4 * np.pi) > 0.5


@pytest.mark.parametrize("name", ["ball.obj", "brick.stl", "peanut"])
def test_exact_sd_matches_brute_force_winding_and_coal(files, name):
    m = TriangleMesh(PEANUT if name == "peanut" else files / name)
    lo, hi = m.aabb()
    p = np.random.default_rng(0).uniform(lo - 0.015, hi + 0.015, size=(400, 3))
    d = m.sd(p)
    ref, _, _, _ = nearest_on_mesh_brute(p, m.vertices, m.faces)
    assert np.max(np.abs(np.abs(d) - ref)) < 1e-12
    inside = winding_inside(p, m.vertices, m.faces)
    assert 30 < inside.sum() < len(p) - 30
    assert np.array_equal(d < 0, inside)
    # coal: unsigned distance from the BVH to a tiny sphere (coal has no inside for meshes)
    req, res, r = coal.DistanceRequest(), coal.DistanceResult(), 1e-6
    bvh, probe = m._bvh_model(), coal.Sphere(r)
    far = np.abs(d) > 1e-4
    for x, dd in zip(p[far][:150], d[far][:150]):
        res.clear()
        got = coal.distance(bvh, coal.Transform3s(), probe, coal.Transform3s(np.eye(3), x), req, res) + r
        assert abs(got - abs(dd)) < 1e-9


def test_normal_is_the_gradient(files):
    m = TriangleMesh(PEANUT)
    p = m.band_points(300, seed=1)
    d, n = m.sd_normal(p)
    h = 1e-7
    fwd = np.stack([(m.sd(p + h * e) - d) / h for e in np.eye(3)], axis=1)
    bwd = np.stack([(d - m.sd(p - h * e)) / h for e in np.eye(3)], axis=1)
    smooth = (np.max(np.abs(fwd - bwd), axis=1) < 1e-4) & (np.abs(d) > 1e-6)
    assert smooth.mean() > 0.7
    assert np.max(np.abs((fwd + bwd)[smooth] / 2 - n[smooth])) < 1e-5


@pytest.fixture(scope="module")
def coarse_peanut():
    return TriangleMesh(PEANUT, max_cells=32)


def test_smooth_within_tolerance(coarse_peanut):
    m = coarse_peanut
    p = m.band_points(1500, seed=5)
    dev = np.abs(m.smooth_sd_eval(p) - m.sd(p))
    assert dev.max() <= m.smooth_tolerance <= 3e-3  # 4.6 mm grid here; 2 mm grid: 0.5 mm


@pytest.mark.parametrize("sym", [ca.SX, ca.MX], ids=["SX", "MX"])
def test_smooth_gradient_and_far_field(coarse_peanut, sym):
    m = coarse_peanut
    x = sym.sym("x", 3)
    e = m.smooth_sd(x)
    H, g = ca.hessian(e, x)
    f = ca.Function("f", [x], [e, g, H])
    lo, hi = m.aabb()
    pts = np.concatenate([m.band_points(30, seed=6), [[0, 0, 0], hi + 0.03, lo - 0.05, [0.3, -0.2, 0.1]]])
    glo, ghi, hh = m.__dict__["_grid_box"]
    pts = np.concatenate([pts, [ghi - 2 * hh, glo + 2.5 * hh, [0, 0, ghi[2] - 1.5 * hh],   # the grid's edge
                                ghi + 0.01, [0, 0, glo[2] - 0.02]]])                           # beyond it
    h = 1e-7
    for p in pts:
        v, gv, Hv = (np.asarray(o) for o in f(p))
        assert np.all(np.isfinite(gv)) and np.all(np.isfinite(Hv))
        fd = [(float(f(p + h * k)[0]) - float(f(p - h * k)[0])) / (2 * h) for k in np.eye(3)]
        assert np.allclose(gv.ravel(), fd, atol=1e-5)
    # outside the object the smooth sd stays positive, and grows beyond the grid
    assert float(f(hi + 0.03)[0]) > 0.02 and float(f([0.3, -0.2, 0.1])[0]) > 0.2


def test_far_field_follows_the_exact_distance(coarse_peanut):
    """Outside the fine band the grid coarsens geometrically, and beyond it the spline at the
    nearest grid point plus the distance to it: within 1 % of the exact sd out to 0.35 m."""
    m = coarse_peanut
    lo, hi = m.aabb()
    p = np.random.default_rng(7).uniform(lo - 0.35, hi + 0.35, size=(1500, 3))
    d = m.sd(p)
    far = d > m.smooth_band
    assert far.sum() > 1000
    assert np.max(np.abs(m.smooth_sd_eval(p[far]) - d[far]) / d[far]) < 0.01


def test_spline_is_the_casadi_bspline_interpolant(files):
    m = TriangleMesh(files / "ball.obj", max_cells=12)
    axes, values = m.grid()
    ref = ca.interpolant("ref", "bspline", axes, values.ravel(order="F"))
    ours = m._spline()
    p = np.random.default_rng(2).uniform([a[2] for a in axes], [a[-3] for a in axes], size=(20, 3))
    assert np.allclose([float(ours(x)) for x in p], [float(ref(x)) for x in p], atol=1e-12)


def test_grid_disk_cache(files, tmp_path, monkeypatch):
    monkeypatch.setenv("CXOPT_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(mesh_mod, "_GRIDS", {})
    a = TriangleMesh(files / "ball.obj", max_cells=16)
    _, va = a.grid()
    cached = list((tmp_path / "cache" / "sdf").glob("*.npz"))
    assert len(cached) == 1
    monkeypatch.setattr(mesh_mod, "_GRIDS", {})
    monkeypatch.setattr(TriangleMesh, "sd", lambda self, p: pytest.fail("grid recomputed"))
    _, vb = TriangleMesh(files / "ball.obj", max_cells=16).grid()
    assert np.array_equal(va, vb)


def test_coal_geometry_and_dict(files):
    brick = TriangleMesh(files / "brick.stl", scale=[1.0, 2.0, 1.0])
    assert isinstance(brick.coal_geometry(), coal.Convex)
    assert np.allclose(brick.to_dict()["size"], [0.02, 0.03, 0.01])
    peanut = make_shape("mesh", {"file": "meshes/peanut.obj", "scale": 1.0}, str(REPO / "instances" / "x.toml"))
    assert isinstance(peanut.coal_geometry(), coal.BVHModelOBBRSS)
    d = peanut.to_dict()
    assert d["shape"] == "mesh" and d["mesh"] == str(PEANUT) and d["scale"] == 1.0
    assert 0.06 <= 2 * max(d["size"]) <= 0.08 and 1000 <= len(peanut.faces) <= 3000
    assert np.isclose(TriangleMesh(files / "ball.obj", scale=2.0).bounding_radius, 0.06)


@pytest.mark.parametrize("name,params,key", [
    ("missing", {"file": "nope.obj"}, "file"),
    ("open", {"file": "open.obj"}, "file"),
    ("junk", {"file": "junk.obj"}, "file"),
    ("scale", {"file": "ball.obj", "scale": -1.0}, "scale"),
    ("scale_nan", {"file": "ball.obj", "scale": float("nan")}, "scale"),
    ("scale_len", {"file": "ball.obj", "scale": [1.0, 2.0]}, "scale"),
    ("unknown", {"file": "ball.obj", "colour": "red"}, "colour"),
    ("nofile", {"scale": 1.0}, "file"),
])
def test_mesh_errors_name_the_key(files, name, params, key):
    p = dict(params)
    if "file" in p:
        p["file"] = str(files / p["file"])
    with pytest.raises(GeometryError) as e:
        make_shape("mesh", p, "inst.toml")
    assert e.value.key == key and e.value.path == "inst.toml"


def test_ycb_mesh():
    d = ycb_dir()
    if d is None or not (d / "014_lemon.obj").is_file():
        pytest.skip("YCB meshes not present (../shared/objects/ycb or $CXOPT_YCB_DIR)")
    m = TriangleMesh(d / "014_lemon.obj", max_cells=32)
    assert len(m.faces) > 1000
    lo, hi = m.aabb()
    p = np.random.default_rng(3).uniform(lo - 0.01, hi + 0.01, size=(150, 3))
    dd = m.sd(p)
    ref, _, _, _ = nearest_on_mesh_brute(p, m.vertices, m.faces)
    assert np.max(np.abs(np.abs(dd) - ref)) < 1e-12
    assert np.array_equal(dd < 0, winding_inside(p, m.vertices, m.faces))
    q = m.band_points(800, seed=4)
    assert np.max(np.abs(m.smooth_sd_eval(q) - m.sd(q))) <= m.smooth_tolerance < 5e-3


@pytest.mark.parametrize("name", ["ball.obj", "brick.stl", "peanut"])
def test_sd_lower_bound_is_below_the_exact_sd(files, name):
    """The broad phase's bound (the nearest grid node's exact sd less the distance to it) never
    exceeds the exact sd, inside, near, far and beyond the grid, and is within √3·h/2 of it
    near the surface."""
    m = TriangleMesh(PEANUT if name == "peanut" else files / name)
    rng = np.random.default_rng(0)
    lo, hi = m.aabb()
    near = m.band_points(600, seed=1)
    wide = rng.uniform(lo - 0.1, hi + 0.1, size=(600, 3))
    beyond = rng.uniform(lo - 1.0, hi + 1.0, size=(100, 3))
    for p in (near, wide, beyond):
        assert np.all(m.sd_lower_bound(p) <= m.sd(p) + 1e-12)
    h = m.resolution
    assert np.all(m.sd(near) - m.sd_lower_bound(near) <= 2 * np.sqrt(3) * h / 2 + 1e-12)
