"""Each payload's centre of mass is the torque reference of Q and the loads: a mesh file's origin
does not matter, only where its solid is."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from cxopt.configuration import Configuration
from cxopt.geometry.mesh import TriangleMesh
from cxopt.geometry.polytope import ConvexPolytope
from cxopt.instance import load_instance
from cxopt.nlp.rows import surface_samples
from cxopt.paths import instances_dir
from cxopt.sets import ContactFinder, LinkDistance, QualityAtLeast


def test_polytope_centroid():
    tet = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    np.testing.assert_allclose(ConvexPolytope(tet).center_of_mass, [0.25, 0.25, 0.25], atol=1e-12)
    box = np.array(list(itertools.product([0, 2], [0, 1], [0, 3])), float)
    np.testing.assert_allclose(ConvexPolytope(box).center_of_mass, [1.0, 0.5, 1.5], atol=1e-12)


def _shifted_peanut(tmp_path, offset):
    """allegro_mesh with its peanut's vertices moved by ``offset`` [m] and its pose by −offset:
    the same solid at the same place, the file's origin elsewhere."""
    import trimesh

    src = instances_dir() / "allegro_mesh.toml"
    mesh = trimesh.load(src.parent / "meshes" / "peanut.obj", force="mesh")
    mesh.apply_translation(offset)
    (tmp_path / "meshes").mkdir()
    mesh.export(tmp_path / "meshes" / "peanut.obj")
    text = src.read_text()
    p = np.array([0.06, 0.0, 0.07]) - offset
    text = text.replace("position = [0.06, 0.0, 0.07]", f"position = {p.tolist()!r}")
    lo, hi = np.array([0.03, -0.04, 0.03]) - offset, np.array([0.10, 0.04, 0.11]) - offset
    text = text.replace("position_lower = [0.03, -0.04, 0.03]", f"position_lower = {lo.tolist()!r}")
    text = text.replace("position_upper = [0.10, 0.04, 0.11]", f"position_upper = {hi.tolist()!r}")
    (tmp_path / "allegro_mesh.toml").write_text(text)
    return load_instance(tmp_path / "allegro_mesh.toml")


def test_q_does_not_depend_on_where_the_mesh_file_has_its_origin(tmp_path):
    offset = np.array([0.02, -0.01, 0.015])
    base = load_instance(instances_dir() / "allegro_mesh.toml")
    moved = _shifted_peanut(tmp_path, offset)
    shape_a, shape_b = base.payloads[0].shape, moved.payloads[0].shape
    np.testing.assert_allclose(shape_b.center_of_mass, shape_a.center_of_mass + offset, atol=1e-9)
    assert TriangleMesh(tmp_path / "meshes" / "peanut.obj").center_of_mass == pytest.approx(offset, abs=1e-9)
    quat = np.array([0.9, 0.1, -0.3, 0.2]) / np.linalg.norm([0.9, 0.1, -0.3, 0.2])
    t = np.array([0.07, 0.01, 0.08])
    cfg_a = Configuration(base, base.q_nominal, [(t, quat)])
    M = cfg_a.payload_placement(0)
    cfg_b = Configuration(moved, moved.q_nominal, [(t - M.rotation @ offset, quat)])   # the same solid
    np.testing.assert_allclose(cfg_a.payload_center(0), cfg_b.payload_center(0), atol=1e-9)
    # six contacts on the solid, in the hand frame: the same for both files
    local = surface_samples(shape_a, 6)
    _, n_local = shape_a.sd_normal(local)
    found = [LinkDistance(f"l{i}", 0, 0.0, M.act(p), M.act(p), M.rotation @ n)
             for i, (p, n) in enumerate(zip(local, n_local))]
    qa = QualityAtLeast(base, finder=ContactFinder(base)).of_contacts(found, [cfg_a.payload_center(0)])
    qb = QualityAtLeast(moved, finder=ContactFinder(moved)).of_contacts(found, [cfg_b.payload_center(0)])
    assert qa > 0 and qa == pytest.approx(qb, abs=1e-12)
    # about the file's origin instead (the reference before), Q would differ
    about_origin = QualityAtLeast(moved, finder=ContactFinder(moved)).of_contacts(
        found, [cfg_b.payload_placement(0).translation])
    assert abs(about_origin - qa) > 1e-4
