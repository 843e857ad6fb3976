"""The field checks of a grasp file being read (``cxopt.grasp/1``): each raises
:class:`~cxopt.errors.ResultFileError` naming the file and the key. :mod:`cxopt.grasp` reads a
grasp with them; the hold test and the pictures check their payload shapes with
:func:`solid_fields`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ResultFileError
from .textfile import usable_path
from .values import is_finite, reach_problem, shown, solid_name_problem

# a quaternion read is normalised if its norm is within this of 1 (values rounded to 3-4
# decimals by hand or another tool), else rejected: a zero or garbled quaternion is no rotation
QUATERNION_NORM_TOL = 1e-3
# a contact normal read is normalised likewise (norm 1 within this), else rejected
NORMAL_NORM_TOL = QUATERNION_NORM_TOL
SHAPES = ("sphere", "box", "cylinder", "capsule", "ellipsoid", "polytope", "mesh")
OBSTACLE_SHAPES = (*SHAPES, "plane")
# number of ``size`` entries of each primitive shape: radii, half extents, half lengths along
# local z [m] (a polytope's and a mesh's size is their bounding box's half extents, for information)
SIZE_COUNTS = {"sphere": 1, "box": 3, "cylinder": 2, "capsule": 2, "ellipsoid": 3}


def need(d: dict, key: str, types, source: Path, where: str):
    if key not in d:
        raise ResultFileError(source, f"{where}{key}", "missing")
    value = d[key]
    if not isinstance(value, types) or (isinstance(value, bool) and types == (int, float)):
        raise ResultFileError(source, f"{where}{key}", f"wrong type {type(value).__name__}")
    return value


is_number = is_finite      # a finite JSON number (not a boolean): the grasp format's name for it


def number(d: dict, key: str, source: Path, where: str, unit: str, minimum: float | None = None) -> float:
    """``d[key]`` as a finite float [``unit``; "" if none], ``>= minimum`` when given;
    ResultFileError otherwise."""
    value = need(d, key, (int, float), source, where)
    unit = f" [{unit}]" if unit else ""
    if not is_finite(value):
        raise ResultFileError(source, f"{where}{key}", f"must be a finite number{unit}, got {shown(value)}")
    if minimum is not None and value < minimum:
        raise ResultFileError(source, f"{where}{key}", f"must be >= {minimum:g}{unit}, got {value:g}")
    return float(value)


def vector(d: dict, key: str, n: int, source: Path, where: str, reach: bool = False) -> list[float]:
    """``d[key]`` as ``n`` finite floats (each a coordinate within
    :data:`~cxopt.values.MAX_LENGTH` [m] if ``reach``)."""
    v = need(d, key, list, source, where)
    if len(v) != n or not all(is_number(x) for x in v):
        raise ResultFileError(source, f"{where}{key}", f"must be {n} finite numbers")
    if reach and (problem := reach_problem(max(map(abs, v)))):
        raise ResultFileError(source, f"{where}{key}", problem)
    return [float(x) for x in v]


def urdf_sha_field(d: dict, source: Path, where: str) -> str:
    """The optional ``hand_urdf_sha256``: 64 lowercase hex digits ("" or absent: not recorded)."""
    if "hand_urdf_sha256" not in d:
        return ""
    v = need(d, "hand_urdf_sha256", str, source, where)
    if v and len(v) != 64 or any(c not in "0123456789abcdef" for c in v):
        raise ResultFileError(source, f"{where}hand_urdf_sha256", "must be 64 lowercase hex digits (SHA-256)")
    return v


MAX_WRIST = 1.0        # [m] a pregrasp's wrist move beyond this is another unit (mm, cm), not a move


def pregrasp_field(d: dict, source: Path, where: str) -> dict:
    """The optional ``pregrasp`` record: an object whose ``joints``, when not null, name finite
    numbers [rad], and whose ``wrist``, when given, is 3 finite numbers [m] within
    :data:`MAX_WRIST` (what a replay reads of it)."""
    if "pregrasp" not in d:
        return {}
    rec = need(d, "pregrasp", dict, source, where)
    if "wrist" in rec:
        w = vector(rec, "wrist", 3, source, f"{where}pregrasp.")
        if np.linalg.norm(w) > MAX_WRIST:
            raise ResultFileError(source, f"{where}pregrasp.wrist", f"a move of {np.linalg.norm(w):g} m: must be "
                                  f"within {MAX_WRIST:g} m (the wrist's move [m] in the hand root frame)")
    joints = rec.get("joints")
    if joints is not None:
        if not isinstance(joints, dict):
            raise ResultFileError(source, f"{where}pregrasp.joints", "must be an object of joint values [rad] or null")
        for k, v in joints.items():
            if not is_number(v):
                raise ResultFileError(source, f"{where}pregrasp.joints.{k}", "must be a finite number [rad]")
    return rec


def unique_names(objects: list[dict], obstacles: list[dict], source: Path, where: str) -> list[str]:
    """The payloads' names; ResultFileError if two payloads, two obstacles or an obstacle and a
    payload share a name (the hold test and the pictures name their bodies by it)."""
    seen: dict[str, str] = {}
    for kind, solids in (("objects", objects), ("obstacles", obstacles)):
        for i, obj in enumerate(solids):
            key = f"{kind}[{i}]"
            if obj["name"] in seen:
                raise ResultFileError(source, f"{where}{key}.name",
                                      f"{obj['name']!r} is also the name of {seen[obj['name']]} (names must be unique)")
            seen[obj["name"]] = key
    return [obj["name"] for obj in objects]


def contact_fields(c: Any, names: list[str], source: Path, w: str) -> dict:
    """One entry of ``contacts``: its payload one of ``names``, ``normal`` of norm 1 (normalised
    when within :data:`NORMAL_NORM_TOL` of 1), ``signed_distance`` finite [m]."""
    if not isinstance(c, dict):
        raise ResultFileError(source, w.rstrip("."), "must be an object")
    payload = need(c, "object", str, source, w)
    if payload not in names:
        raise ResultFileError(source, f"{w}object", f"{payload!r} is not an object of the grasp "
                                                    f"({', '.join(map(repr, names)) or 'it has none'})")
    return dict(link=need(c, "link", str, source, w), object=payload, point=vector(c, "point", 3, source, w),
                normal=unit_vector(c, "normal", 3, NORMAL_NORM_TOL, source, w, "a contact normal [x, y, z]"),
                signed_distance=number(c, "signed_distance", source, w, "m"))


def quality_field(d: dict, source: Path, where: str) -> dict:
    """``quality``; its ``value``, when given, a finite number or null (a grasp whose Q could
    not be computed: :func:`_jsonable` writes NaN as null)."""
    quality = need(d, "quality", dict, source, where)
    if quality.get("value") is not None and not is_number(quality["value"]):
        raise ResultFileError(source, f"{where}quality.value", f"must be a finite number or null, got {shown(quality['value'])}")
    friction_edges(quality, source, where)
    return quality


def friction_edges(quality: dict, source=None, where: str = "") -> int:
    """``quality.friction_edges`` (8 when absent): a whole number from 3 to
    :data:`cxopt.instance.MAX_FRICTION_EDGES`; ResultFileError naming the key otherwise."""
    from .instance import MAX_FRICTION_EDGES

    edges = quality.get("friction_edges", 8)
    if isinstance(edges, bool) or not isinstance(edges, int) or not 3 <= edges <= MAX_FRICTION_EDGES:
        raise ResultFileError(source, f"{where}quality.friction_edges",
                              f"must be a whole number from 3 to {MAX_FRICTION_EDGES}, got {shown(edges)}")
    return edges


def verification_field(d: dict, source: Path, where: str) -> dict:
    """``verification``; its ``passed``, when given, a JSON boolean (a string ``"false"`` is not
    false), its ``max_penetration``, when given, a finite number [m] or null (no verification)."""
    ver = need(d, "verification", dict, source, where)
    if "passed" in ver and not isinstance(ver["passed"], bool):
        raise ResultFileError(source, f"{where}verification.passed", f"must be true or false, got {shown(ver['passed'])}")
    if ver.get("max_penetration") is not None and not is_number(ver["max_penetration"]):
        raise ResultFileError(source, f"{where}verification.max_penetration",
                              f"must be a finite number [m] or null, got {shown(ver['max_penetration'])}")
    return ver


def unit_vector(d: dict, key: str, n: int, tol: float, source: Path, w: str, what: str) -> list[float]:
    """``d[key]``, ``n`` numbers of norm 1 (normalised when within ``tol`` of 1, as given when
    within 1e-12); ResultFileError otherwise."""
    v = vector(d, key, n, source, w)
    norm = math.sqrt(sum(x * x for x in v))
    if abs(norm - 1.0) > tol:
        raise ResultFileError(source, f"{w}{key}", f"norm {norm:.6g} is not 1 ({what} has norm 1 ± {tol:g})")
    return v if abs(norm - 1.0) <= 1e-12 else [x / norm for x in v]


def unit_quaternion(obj: dict, source: Path, w: str) -> list[float]:
    """``obj["quaternion"]`` [w, x, y, z] of norm 1 (normalised when within
    :data:`QUATERNION_NORM_TOL` of 1, as given when within 1e-12); ResultFileError otherwise."""
    return unit_vector(obj, "quaternion", 4, QUATERNION_NORM_TOL, source, w, "a rotation's [w, x, y, z]")


def solid_fields(obj: dict, source=None, w: str = "", with_mass: bool = True) -> dict:
    """The shape fields of one grasp-file payload (or non-plane obstacle), checked: the one
    check the reader, the hold test (:mod:`cxopt.sim.payload`) and the pictures
    (:mod:`cxopt.viz.scene`) share. ResultFileError (``source``, ``w`` + key) unless ``size``
    holds :data:`SIZE_COUNTS` positive numbers [m] (a polytope's and a mesh's: finite numbers
    >= 0, for information), a polytope's ``vertices`` are at least 4 points [[x, y, z], ...] [m]
    spanning a volume, a mesh's ``mesh`` is a path and its ``scale`` a positive number or 3,
    and (``with_mass``) ``mass`` is a positive number [kg].

    Returns ``size`` (floats), ``vertices`` shape=(k, 3) [m] (a polytope's, else None) and
    ``scale`` shape=(3,) (a mesh's, else None)."""
    shape = obj.get("shape")
    size = need(obj, "size", list, source, w)
    if shape in SIZE_COUNTS:
        n = SIZE_COUNTS[shape]
        if len(size) != n or not all(is_number(v) and v > 0 for v in size):
            raise ResultFileError(source, f"{w}size", f"a {shape} needs {n} positive number{'s' if n > 1 else ''} [m], got {shown(size)}")
    elif not all(is_number(v) and v >= 0 for v in size):
        raise ResultFileError(source, f"{w}size", f"must be finite numbers >= 0 [m], got {shown(size)}")
    out = {"size": [float(v) for v in size], "vertices": None, "scale": None}
    if shape == "polytope":
        out["vertices"] = vertices(obj, source, w)
    if shape == "mesh":
        need(obj, "mesh", str, source, w)
        out["scale"] = mesh_scale(obj, source, w)
    if with_mass:
        value = obj.get("mass")
        if not is_number(value) or value <= 0:
            raise ResultFileError(source, f"{w}mass", f"must be a positive number [kg], got {shown(value)}")
    return out


def vertices(obj: dict, source, w: str) -> np.ndarray:
    """A polytope's ``vertices`` shape=(k, 3) [m]: k >= 4 finite points not all in a plane."""
    V = obj.get("vertices")
    if not isinstance(V, list) or len(V) < 4 or not all(
            isinstance(p, list) and len(p) == 3 and all(is_number(x) for x in p) for p in V):
        raise ResultFileError(source, f"{w}vertices", "a polytope needs at least 4 vertices [[x, y, z], ...] [m]")
    V = np.asarray(V, dtype=float)
    if problem := reach_problem(np.abs(V).max(), " of the payload's origin"):
        raise ResultFileError(source, f"{w}vertices", problem)
    if np.linalg.matrix_rank(V - V.mean(axis=0), tol=1e-9) < 3:
        raise ResultFileError(source, f"{w}vertices", "the polytope's vertices are flat (no volume)")
    return V


def mesh_scale(obj: dict, source, w: str) -> np.ndarray:
    """A mesh's ``scale`` shape=(3,): a positive number or 3 of them (1 when left out)."""
    s = obj.get("scale", 1.0)
    s = [s] * 3 if is_number(s) else s
    if not isinstance(s, list) or len(s) != 3 or not all(is_number(v) and v > 0 for v in s):
        raise ResultFileError(source, f"{w}scale", f"must be a positive number or 3 positive numbers, got {shown(obj.get('scale'))}")
    return np.array(s, dtype=float)


def solid(obj: Any, source: Path, w: str, shapes: tuple[str, ...]) -> dict:
    """One payload (``shapes`` = SHAPES, with a mass) or obstacle of a grasp file, validated
    (its name as an instance's: :func:`cxopt.values.solid_name_problem`); a mesh path made
    absolute (relative paths are relative to ``source``'s folder)."""
    if not isinstance(obj, dict):
        raise ResultFileError(source, w.rstrip("."), "must be an object")
    shape = need(obj, "shape", str, source, w)
    if shape not in shapes:
        raise ResultFileError(source, f"{w}shape", f"unknown shape {shape!r}")
    problem = solid_name_problem(need(obj, "name", str, source, w), payload=shapes is SHAPES)
    if problem:
        raise ResultFileError(source, f"{w}name", problem)
    if shape == "plane":          # a plane is its normal and offset; its size ([]) may be left out
        if not any(vector(obj, "normal", 3, source, w)):
            raise ResultFileError(source, f"{w}normal", "must not be zero")
        if problem := reach_problem(number(obj, "offset", source, w, "m")):
            raise ResultFileError(source, f"{w}offset", problem)
        if "size" in obj:
            need(obj, "size", list, source, w)
    else:
        solid_fields(obj, source, w, with_mass=shapes is SHAPES)
    vector(obj, "position", 3, source, w, reach=True)
    quaternion = unit_quaternion(obj, source, w)
    obj = dict(obj, quaternion=quaternion)
    if shape == "plane":
        obj.setdefault("size", [])
    if shape == "mesh":
        m = need(obj, "mesh", str, source, w)
        usable_path(source.parent / m, ResultFileError, source, f"{w}mesh")     # (an absolute m: itself)
        obj["mesh"] = m if Path(m).is_absolute() else str((source.parent / m).resolve())
    return obj
