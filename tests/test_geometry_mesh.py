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


def test_a_mesh_without_volume_is_one_error_and_no_warning(tmp_path, recwarn):
    """Two faces of one triangle: closed and consistently wound, but no volume. The error, and no
    numpy warning before it (trimesh divided by the zero volume)."""
    (tmp_path / "flat.obj").write_text("v 0 0 0\nv 0.01 0 0\nv 0 0.01 0\nf 1 2 3\nf 1 3 2\n")
    with np.errstate(all="warn"), pytest.raises(GeometryError, match="encloses no volume") as e:
        make_shape("mesh", {"file": str(tmp_path / "flat.obj")}, "inst.toml")
    assert e.value.key == "file"
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]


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


# ------------------------------------------------------------------ penetration into the solid
# Two Allegro links of committed allegro_mesh grasps, each a box in the peanut's frame: coal's
# BVH distance read them 0.103 and 0.012 mm deep (the depth into one triangle), where an outside
# check measured 0.55 and 0.29 mm into the solid (and a normal 76° off the surface for the second).
PEANUT_LINKS = [
    ((0.0098, 0.01375, 0.01335),
     [[0.05142136886771642, 0.4122808937807155, -0.9096044785768949],
      [-0.9295973382566791, 0.35262014511465173, 0.10727451685008527],
      [0.36497209691956944, 0.8400496996503816, 0.4013874320247662]],
     [0.050130202717033154, 0.0077638093620314395, 0.011557688449130535]),
    ((0.0098, 0.01375, 0.0192),
     [[0.9065813084606894, -0.35897547143195724, 0.22191652047540078],
      [0.2202266005454623, 0.8509548573268836, 0.4768396745280038],
      [-0.36001468798077435, -0.38342201515039176, 0.8505157157490502]],
     [-0.002847063579087125, 0.01843042622417183, -0.03278134188326761])]


@pytest.mark.parametrize("half, R, t", PEANUT_LINKS)
def test_a_link_in_a_mesh_is_measured_into_the_solid(half, R, t):
    """The depth is bracketed by the deepest of 6·41² points of the box's faces inside the mesh
    (the mesh's exact point distance, a lower bound) and the translation that separates them (an
    upper bound, checked); coal's own depth lies below that lower bound."""
    m = TriangleMesh(PEANUT)
    box = coal.Box(*(2 * np.asarray(half)))
    R, t = np.asarray(R), np.asarray(t)
    T = coal.Transform3s(R, t)
    res = coal.DistanceResult()
    coal.distance(box, T, m.coal_geometry(), coal.Transform3s(), coal.DistanceRequest(), res)
    depth, on_mesh, on_link, normal = m.penetration(box, T, np.asarray(res.getNearestPoint1()), -np.asarray(res.normal))
    from cxopt.geometry.penetration import surface_samples

    dense = surface_samples(box, 41) @ R.T + t
    lower = -m.sd(dense).min()
    assert lower - 1e-9 <= depth <= lower + 2e-5
    assert -res.min_distance < lower - 1e-4                      # what coal alone reported
    moved = coal.Transform3s(R, t + (depth + 2e-6) * normal)     # the translation separates them (coal: 1 µm)
    assert not coal.collide(box, moved, m.coal_geometry(), coal.Transform3s(), coal.CollisionRequest(), coal.CollisionResult())
    assert m.sd(dense + (depth + 2e-6) * normal).min() > 0
    assert abs(m.sd(on_mesh[None])[0]) < 1e-6                  # the contact point is on the surface
    d_n = m.sd_normal(on_mesh[None] + 1e-5 * normal)[1][0]
    assert np.degrees(np.arccos(np.clip(d_n @ normal, -1, 1))) < 10.0   # the normal is the surface's
    assert np.linalg.norm(on_link - (on_mesh - depth * normal)) < 1e-6


def test_apart_or_convex_keeps_coal_s_distance(files):
    m = TriangleMesh(PEANUT)
    box = coal.Box(0.01, 0.01, 0.01)
    T = coal.Transform3s(np.eye(3), np.array([0.2, 0.0, 0.0]))
    assert m.penetration(box, T, np.array([0.195, 0, 0]), np.array([1.0, 0, 0])) is None
    ball = TriangleMesh(files / "ball.obj")
    if ball.mesh.is_convex:
        assert ball.penetration(box, coal.Transform3s(), np.zeros(3), np.array([1.0, 0, 0])) is None
