"""Bad shape parameters raise GeometryError naming the key; grasp-file dicts round-trip."""

from __future__ import annotations

import numpy as np
import pytest

from cxopt.errors import GeometryError, InputError
from cxopt.geometry import make_shape, shape_from_dict

NAN, INF = float("nan"), float("inf")
BAD = [
    ("sphere", {"radius": -0.01}, "radius"),
    ("sphere", {"radius": 0.0}, "radius"),
    ("sphere", {"radius": NAN}, "radius"),
    ("sphere", {"radius": INF}, "radius"),
    ("sphere", {"radius": "big"}, "radius"),
    ("sphere", {"radius": True}, "radius"),
    ("sphere", {}, "radius"),
    ("sphere", {"radius": 0.01, "size": 2}, "size"),
    ("box", {"half_extents": [0.01, 0.02]}, "half_extents"),
    ("box", {"half_extents": [0.01, 0.0, 0.02]}, "half_extents"),
    ("box", {"half_extents": [0.01, NAN, 0.02]}, "half_extents"),
    ("box", {"half_extents": [[0.01, 0.02, 0.03]]}, "half_extents"),
    ("box", {"half_extents": [0.01, 0.02, 0.03], "rounding": -1.0}, "rounding"),
    ("cylinder", {"radius": 0.01, "half_length": -0.02}, "half_length"),
    ("cylinder", {"radius": NAN, "half_length": 0.02}, "radius"),
    ("cylinder", {"radius": 0.01}, "half_length"),
    ("capsule", {"radius": 0.0, "half_length": 0.02}, "radius"),
    ("capsule", {"radius": 0.01, "half_length": INF}, "half_length"),
    ("ellipsoid", {"semi_axes": [0.01, 0.02]}, "semi_axes"),
    ("ellipsoid", {"semi_axes": [0.01, -0.02, 0.03]}, "semi_axes"),
    ("ellipsoid", {"semi_axes": [0.01, 0.02, NAN]}, "semi_axes"),
    ("polytope", {"vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0.5, 0.2, 0]]}, "vertices"),  # coplanar
    ("polytope", {"vertices": [[0, 0, 0], [1, 1, 1], [2, 2, 2], [3, 3, 3]]}, "vertices"),  # collinear
    ("polytope", {"vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0]]}, "vertices"),
    ("polytope", {"vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, NAN]]}, "vertices"),
    ("polytope", {"vertices": [[0, 0], [1, 0], [0, 1], [1, 1]]}, "vertices"),
    ("polytope", {}, "vertices"),
    ("polytope", {"A": [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]], "b": [1, 1, 1, 1]}, "A"),  # unbounded
    ("polytope", {"A": [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
                  "b": [1, -2, 1, 1, 1, 1]}, "A"),  # empty
    ("polytope", {"A": [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
                  "b": [1, 1, 1, 1, 0, 0]}, "A"),  # flat
    ("polytope", {"A": [[1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, -1, -1]], "b": [1, 1]}, "b"),
    ("polytope", {"A": [[1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, -1, -1]]}, "b"),
    ("polytope", {"vertices": np.eye(3).tolist() + [[0, 0, 0]], "A": [[1, 0, 0]], "b": [1]}, "vertices"),
    ("plane", {"normal": [0, 0, 0], "offset": 0.0}, "normal"),
    ("plane", {"normal": [0, 0, 1], "offset": NAN}, "offset"),
    ("plane", {"normal": [0, 1], "offset": 0.0}, "normal"),
    ("plane", {"normal": [0, 0, 1]}, "offset"),
    ("torus", {"radius": 1.0}, "shape"),
    # integers no float holds (valid TOML and JSON): GeometryError, not OverflowError
    ("sphere", {"radius": 10**400}, "radius"),
    ("box", {"half_extents": [0.01, 10**400, 0.02]}, "half_extents"),
    ("plane", {"normal": [0, 0, 1], "offset": -10**400}, "offset"),
    ("mesh", {"file": "x\x00.obj"}, "file"),
]


@pytest.mark.parametrize("kind,params,key", BAD, ids=[f"{b[0]}-{b[2]}-{i}" for i, b in enumerate(BAD)])
def test_bad_parameters_name_the_key(kind, params, key):
    with pytest.raises(GeometryError) as e:
        make_shape(kind, params, "inst.toml")
    assert isinstance(e.value, InputError)
    assert e.value.key == key and e.value.path == "inst.toml"
    assert e.value.problem and str(e.value).startswith("inst.toml: ")
    assert "0" * 30 not in str(e.value) and "\x00" not in str(e.value)       # digits counted, NUL escaped


GOOD = [
    ("sphere", {"radius": 0.03}),
    ("box", {"half_extents": [0.02, 0.03, 0.01]}),
    ("cylinder", {"radius": 0.02, "half_length": 0.04}),
    ("capsule", {"radius": 0.02, "half_length": 0.04}),
    ("ellipsoid", {"semi_axes": [0.03, 0.02, 0.01]}),
    ("polytope", {"vertices": [[0.03, 0, -0.01], [-0.02, 0.025, -0.01], [-0.02, -0.025, -0.01], [0, 0, 0.035]]}),
    ("polytope", {"A": [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
                  "b": [0.01, 0.02, 0.01, 0.01, 0.03, 0.01]}),
    ("plane", {"normal": [0, 0, 2.0], "offset": 0.1}),
]


@pytest.mark.parametrize("kind,params", GOOD, ids=[g[0] for g in GOOD])
def test_to_dict_round_trip(kind, params):
    s = make_shape(kind, params, "inst.toml")
    d = s.to_dict()
    assert d["shape"] == kind and isinstance(d["size"], list)
    back = shape_from_dict(d)
    p = np.random.default_rng(0).uniform(-0.05, 0.05, (200, 3))
    assert np.allclose(back.sd(p), s.sd(p), atol=1e-12)


def test_plane_normalises_with_offset():
    s = make_shape("plane", {"normal": [0, 0, 2.0], "offset": 0.1}, "x")
    assert np.allclose(s.normal, [0, 0, 1]) and np.isclose(s.offset, 0.05)


def test_hrep_polytope_keeps_both_representations():
    s = make_shape("polytope", {"A": [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1], [1, 1, 1]],
                                "b": [0.01, 0.02, 0.01, 0.01, 0.03, 0.01, 0.5]}, "x")  # one redundant row
    assert len(s.vertices) == 8 and len(s.A) == 6
    assert np.all(s.A @ s.vertices.T <= s.b[:, None] + 1e-12)


def test_shape_from_dict_errors():
    with pytest.raises(GeometryError) as e:
        shape_from_dict({"shape": "box", "size": [0.1, 0.2]}, "g.json")
    assert e.value.key == "size"
    with pytest.raises(GeometryError) as e:
        shape_from_dict({"shape": "blob", "size": []}, "g.json")
    assert e.value.key == "shape"
