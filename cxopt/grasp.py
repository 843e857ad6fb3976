"""The grasp file format ``cxopt.grasp/1``, written and read by every command.

One JSON object per grasp; a ``.json`` file holds one object or a list of them, a ``.jsonl`` file
one object per line (a batch). The fields are documented in the README.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from .errors import ResultFileError
from .textfile import read_text

SCHEMA = "cxopt.grasp/1"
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


@dataclass
class Contact:
    """A hand–payload contact: ``point`` [m] and outward payload ``normal`` in the hand root frame."""

    link: str
    object: str
    point: list[float]
    normal: list[float]
    signed_distance: float


@dataclass
class Grasp:
    """One grasp (or one failed attempt, with ``verification["passed"] = False``).

    ``joints``: every URDF joint by name [rad], frozen ones included. ``objects``: one dict per
    payload with ``name, shape, size, position [m], quaternion [w,x,y,z], mass [kg]`` (plus
    ``vertices`` for a polytope, ``mesh`` and ``scale`` for a mesh), poses in the hand root frame.
    ``obstacles``: the instance's fixed obstacles placed at this grasp, one dict each with ``name``,
    the shape fields (a plane: ``normal`` and ``offset`` [m] in its own frame, solid where
    normal·p ≤ offset), ``frame`` (what it is fixed to) and ``position``/``quaternion`` in the hand
    root frame. ``frame``: the name of that root link of the URDF (every pose and point of the
    file is in its frame). ``squeeze``: the joint targets the hold test presses the grasp with
    (:func:`cxopt.sim.squeeze_pose.squeeze_record`; ``{}`` in files written before 2026-12-23).
    ``hand_urdf_sha256``: SHA-256 (hex) of the URDF file the grasp was made with; ``pregrasp``:
    the open hand a replay may approach from, checked on exact geometry
    (:func:`cxopt.sim.pregrasp.pregrasp_record`; verified grasps only, ``{}`` otherwise). Files
    written before the night of 2026-12-23 have neither ("" and ``{}``).
    """

    instance: str
    hand: str
    hand_urdf: str
    joints: dict[str, float]
    objects: list[dict[str, Any]]
    friction: float
    contacts: list[Contact] = field(default_factory=list)
    quality: dict[str, Any] = field(default_factory=dict)
    verification: dict[str, Any] = field(default_factory=dict)
    solver: dict[str, Any] = field(default_factory=dict)
    loads: dict[str, Any] = field(default_factory=dict)
    obstacles: list[dict[str, Any]] = field(default_factory=list)
    frame: str = ""
    squeeze: dict[str, Any] = field(default_factory=dict)
    pregrasp: dict[str, Any] = field(default_factory=dict)
    hand_urdf_sha256: str = ""

    @property
    def verified(self) -> bool:
        return bool(self.verification.get("passed", False))     # a JSON boolean in a file read (the reader checks)

    def q(self, joint_names: list[str]) -> np.ndarray:
        """Joint values in the given order [rad], shape=(len(joint_names),)."""
        return np.array([self.joints[j] for j in joint_names])

    def to_dict(self, relative_to: Path | None = None) -> dict[str, Any]:
        """JSON-ready dict; ``hand_urdf`` and mesh paths relative to ``relative_to`` when given."""
        fields = asdict(self)
        first = ("instance", "hand", "hand_urdf", "hand_urdf_sha256", "frame", "joints", "objects", "obstacles")
        d = {"schema": SCHEMA, **{k: fields[k] for k in first}, **{k: v for k, v in fields.items() if k not in first}}
        if relative_to is not None:
            d["hand_urdf"] = _rel(d["hand_urdf"], relative_to)
            for obj in d["objects"] + d["obstacles"]:
                if "mesh" in obj:
                    obj["mesh"] = _rel(obj["mesh"], relative_to)
        return _jsonable(d)

    @classmethod
    def from_dict(cls, d: Any, source: Path, where: str = "") -> "Grasp":
        """Validate and build a grasp; relative paths are taken relative to ``source``'s folder."""
        return _parse(d, source, where)


def _rel(p: str, base: Path) -> str:
    try:
        return os.path.relpath(p, base)
    except ValueError:
        return p


def _jsonable(x):
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


# --------------------------------------------------------------------------------- reading
def _need(d: dict, key: str, types, source: Path, where: str):
    if key not in d:
        raise ResultFileError(source, f"{where}{key}", "missing")
    value = d[key]
    if not isinstance(value, types) or (isinstance(value, bool) and types == (int, float)):
        raise ResultFileError(source, f"{where}{key}", f"wrong type {type(value).__name__}")
    return value


def is_number(x) -> bool:
    """``x`` is a finite JSON number (not a boolean)."""
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _number(d: dict, key: str, source: Path, where: str, unit: str, minimum: float | None = None) -> float:
    """``d[key]`` as a finite float [``unit``; "" if none], ``>= minimum`` when given;
    ResultFileError otherwise."""
    value = _need(d, key, (int, float), source, where)
    unit = f" [{unit}]" if unit else ""
    if not math.isfinite(value):
        raise ResultFileError(source, f"{where}{key}", f"must be a finite number{unit}, got {value}")
    if minimum is not None and value < minimum:
        raise ResultFileError(source, f"{where}{key}", f"must be >= {minimum:g}{unit}, got {value:g}")
    return float(value)


def _vector(d: dict, key: str, n: int, source: Path, where: str) -> list[float]:
    v = _need(d, key, list, source, where)
    if len(v) != n or not all(is_number(x) for x in v):
        raise ResultFileError(source, f"{where}{key}", f"must be {n} finite numbers")
    return [float(x) for x in v]


def _parse(d: Any, source: Path, where: str) -> Grasp:
    if not isinstance(d, dict):
        raise ResultFileError(source, where.rstrip("."), "a grasp must be a JSON object")
    if d.get("schema") != SCHEMA:
        raise ResultFileError(source, f"{where}schema", f"must be {SCHEMA!r}, got {d.get('schema')!r}")
    base = source.parent
    urdf = _need(d, "hand_urdf", str, source, where)
    urdf = urdf if Path(urdf).is_absolute() else str((base / urdf).resolve())
    if not Path(urdf).is_file():   # a file from another machine: a shipped hand is found by name
        from .hand.library import shipped_urdf

        local = shipped_urdf(str(d.get("hand", "")))
        urdf = str(local) if local is not None else urdf
    joints = _need(d, "joints", dict, source, where)
    for k, v in joints.items():
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
            raise ResultFileError(source, f"{where}joints.{k}", "must be a finite number [rad]")
    objects = [_solid(obj, source, f"{where}objects[{i}].", SHAPES)
               for i, obj in enumerate(_need(d, "objects", list, source, where))]
    obstacles = [_solid(obj, source, f"{where}obstacles[{i}].", OBSTACLE_SHAPES)
                 for i, obj in enumerate(_need(d, "obstacles", list, source, where) if "obstacles" in d else [])]
    names = _unique_names(objects, obstacles, source, where)
    contacts = [_contact(c, names, source, f"{where}contacts[{i}].")
                for i, c in enumerate(_need(d, "contacts", list, source, where))]
    return Grasp(instance=_need(d, "instance", str, source, where), hand=_need(d, "hand", str, source, where),
                 hand_urdf=urdf, joints={k: float(v) for k, v in joints.items()}, objects=objects,
                 friction=_number(d, "friction", source, where, "", 0.0), contacts=contacts,
                 quality=_quality(d, source, where), verification=_verification(d, source, where),
                 solver=_need(d, "solver", dict, source, where),
                 loads=d.get("loads", {}) if isinstance(d.get("loads", {}), dict) else {},
                 squeeze=_need(d, "squeeze", dict, source, where) if "squeeze" in d else {},
                 pregrasp=_pregrasp(d, source, where), hand_urdf_sha256=_sha(d, source, where),
                 obstacles=obstacles, frame=_need(d, "frame", str, source, where) if "frame" in d else "")


def _sha(d: dict, source: Path, where: str) -> str:
    """The optional ``hand_urdf_sha256``: 64 lowercase hex digits ("" or absent: not recorded)."""
    if "hand_urdf_sha256" not in d:
        return ""
    v = _need(d, "hand_urdf_sha256", str, source, where)
    if v and len(v) != 64 or any(c not in "0123456789abcdef" for c in v):
        raise ResultFileError(source, f"{where}hand_urdf_sha256", "must be 64 lowercase hex digits (SHA-256)")
    return v


def _pregrasp(d: dict, source: Path, where: str) -> dict:
    """The optional ``pregrasp`` record: an object whose ``joints``, when not null, name finite
    numbers [rad] (what a replay reads of it)."""
    if "pregrasp" not in d:
        return {}
    rec = _need(d, "pregrasp", dict, source, where)
    joints = rec.get("joints")
    if joints is not None:
        if not isinstance(joints, dict):
            raise ResultFileError(source, f"{where}pregrasp.joints", "must be an object of joint values [rad] or null")
        for k, v in joints.items():
            if not is_number(v):
                raise ResultFileError(source, f"{where}pregrasp.joints.{k}", "must be a finite number [rad]")
    return rec


def _unique_names(objects: list[dict], obstacles: list[dict], source: Path, where: str) -> list[str]:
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


def _contact(c: Any, names: list[str], source: Path, w: str) -> Contact:
    """One entry of ``contacts``: its payload one of ``names``, ``normal`` of norm 1 (normalised
    when within :data:`NORMAL_NORM_TOL` of 1), ``signed_distance`` finite [m]."""
    if not isinstance(c, dict):
        raise ResultFileError(source, w.rstrip("."), "must be an object")
    payload = _need(c, "object", str, source, w)
    if payload not in names:
        raise ResultFileError(source, f"{w}object", f"{payload!r} is not an object of the grasp "
                                                    f"({', '.join(map(repr, names)) or 'it has none'})")
    return Contact(link=_need(c, "link", str, source, w), object=payload, point=_vector(c, "point", 3, source, w),
                   normal=_unit(c, "normal", 3, NORMAL_NORM_TOL, source, w, "a contact normal [x, y, z]"),
                   signed_distance=_number(c, "signed_distance", source, w, "m"))


def _quality(d: dict, source: Path, where: str) -> dict:
    """``quality``; its ``value``, when given, a finite number or null (a grasp whose Q could
    not be computed: :func:`_jsonable` writes NaN as null)."""
    quality = _need(d, "quality", dict, source, where)
    if quality.get("value") is not None and not is_number(quality["value"]):
        raise ResultFileError(source, f"{where}quality.value", f"must be a finite number or null, got {quality['value']!r}")
    friction_edges(quality, source, where)
    return quality


def friction_edges(quality: dict, source=None, where: str = "") -> int:
    """``quality.friction_edges`` (8 when absent): a whole number from 3 to
    :data:`cxopt.instance.MAX_FRICTION_EDGES`; ResultFileError naming the key otherwise."""
    from .instance import MAX_FRICTION_EDGES

    edges = quality.get("friction_edges", 8)
    if isinstance(edges, bool) or not isinstance(edges, int) or not 3 <= edges <= MAX_FRICTION_EDGES:
        raise ResultFileError(source, f"{where}quality.friction_edges",
                              f"must be a whole number from 3 to {MAX_FRICTION_EDGES}, got {edges!r}")
    return edges


def _verification(d: dict, source: Path, where: str) -> dict:
    """``verification``; its ``passed``, when given, a JSON boolean (a string ``"false"`` is not
    false), its ``max_penetration``, when given, a finite number [m] or null (no verification)."""
    ver = _need(d, "verification", dict, source, where)
    if "passed" in ver and not isinstance(ver["passed"], bool):
        raise ResultFileError(source, f"{where}verification.passed", f"must be true or false, got {ver['passed']!r}")
    if ver.get("max_penetration") is not None and not is_number(ver["max_penetration"]):
        raise ResultFileError(source, f"{where}verification.max_penetration",
                              f"must be a finite number [m] or null, got {ver['max_penetration']!r}")
    return ver


def _unit(d: dict, key: str, n: int, tol: float, source: Path, w: str, what: str) -> list[float]:
    """``d[key]``, ``n`` numbers of norm 1 (normalised when within ``tol`` of 1, as given when
    within 1e-12); ResultFileError otherwise."""
    v = _vector(d, key, n, source, w)
    norm = math.sqrt(sum(x * x for x in v))
    if abs(norm - 1.0) > tol:
        raise ResultFileError(source, f"{w}{key}", f"norm {norm:.6g} is not 1 ({what} has norm 1 ± {tol:g})")
    return v if abs(norm - 1.0) <= 1e-12 else [x / norm for x in v]


def _unit_quaternion(obj: dict, source: Path, w: str) -> list[float]:
    """``obj["quaternion"]`` [w, x, y, z] of norm 1 (normalised when within
    :data:`QUATERNION_NORM_TOL` of 1, as given when within 1e-12); ResultFileError otherwise."""
    return _unit(obj, "quaternion", 4, QUATERNION_NORM_TOL, source, w, "a rotation's [w, x, y, z]")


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
    size = _need(obj, "size", list, source, w)
    if shape in SIZE_COUNTS:
        n = SIZE_COUNTS[shape]
        if len(size) != n or not all(is_number(v) and v > 0 for v in size):
            raise ResultFileError(source, f"{w}size", f"a {shape} needs {n} positive number{'s' if n > 1 else ''} [m], got {size!r}")
    elif not all(is_number(v) and v >= 0 for v in size):
        raise ResultFileError(source, f"{w}size", f"must be finite numbers >= 0 [m], got {size!r}")
    out = {"size": [float(v) for v in size], "vertices": None, "scale": None}
    if shape == "polytope":
        out["vertices"] = _vertices(obj, source, w)
    if shape == "mesh":
        _need(obj, "mesh", str, source, w)
        out["scale"] = _mesh_scale(obj, source, w)
    if with_mass:
        value = obj.get("mass")
        if not is_number(value) or value <= 0:
            raise ResultFileError(source, f"{w}mass", f"must be a positive number [kg], got {value!r}")
    return out


def _vertices(obj: dict, source, w: str) -> np.ndarray:
    """A polytope's ``vertices`` shape=(k, 3) [m]: k >= 4 finite points not all in a plane."""
    V = obj.get("vertices")
    if not isinstance(V, list) or len(V) < 4 or not all(
            isinstance(p, list) and len(p) == 3 and all(is_number(x) for x in p) for p in V):
        raise ResultFileError(source, f"{w}vertices", "a polytope needs at least 4 vertices [[x, y, z], ...] [m]")
    V = np.asarray(V, dtype=float)
    if np.linalg.matrix_rank(V - V.mean(axis=0), tol=1e-9) < 3:
        raise ResultFileError(source, f"{w}vertices", "the polytope's vertices are flat (no volume)")
    return V


def _mesh_scale(obj: dict, source, w: str) -> np.ndarray:
    """A mesh's ``scale`` shape=(3,): a positive number or 3 of them (1 when left out)."""
    s = obj.get("scale", 1.0)
    s = [s] * 3 if is_number(s) else s
    if not isinstance(s, list) or len(s) != 3 or not all(is_number(v) and v > 0 for v in s):
        raise ResultFileError(source, f"{w}scale", f"must be a positive number or 3 positive numbers, got {obj.get('scale')!r}")
    return np.array(s, dtype=float)


def _solid(obj: Any, source: Path, w: str, shapes: tuple[str, ...]) -> dict:
    """One payload (``shapes`` = SHAPES, with a mass) or obstacle of a grasp file, validated; a
    mesh path made absolute (relative paths are relative to ``source``'s folder)."""
    if not isinstance(obj, dict):
        raise ResultFileError(source, w.rstrip("."), "must be an object")
    shape = _need(obj, "shape", str, source, w)
    if shape not in shapes:
        raise ResultFileError(source, f"{w}shape", f"unknown shape {shape!r}")
    _need(obj, "name", str, source, w)
    if shape == "plane":          # a plane is its normal and offset; its size ([]) may be left out
        if not any(_vector(obj, "normal", 3, source, w)):
            raise ResultFileError(source, f"{w}normal", "must not be zero")
        _number(obj, "offset", source, w, "m")
        if "size" in obj:
            _need(obj, "size", list, source, w)
    else:
        solid_fields(obj, source, w, with_mass=shapes is SHAPES)
    _vector(obj, "position", 3, source, w)
    quaternion = _unit_quaternion(obj, source, w)
    obj = dict(obj, quaternion=quaternion)
    if shape == "plane":
        obj.setdefault("size", [])
    if shape == "mesh":
        m = _need(obj, "mesh", str, source, w)
        obj["mesh"] = m if Path(m).is_absolute() else str((source.parent / m).resolve())
    return obj


def read_grasps(path: str | Path, allow_empty: bool = True) -> list[Grasp]:
    """Read a ``.json`` (one grasp or a list) or ``.jsonl`` file; :class:`ResultFileError` on bad
    input, and on a file without a grasp (an empty list or ``.jsonl``) unless ``allow_empty``."""
    grasps = _read(Path(path))
    if not grasps and not allow_empty:
        raise ResultFileError(path, "", "no grasps in the file")
    return grasps


def _read(path: Path) -> list[Grasp]:
    text = read_text(path, ResultFileError)
    if path.suffix == ".jsonl":
        out = []
        for n, line in enumerate(text.splitlines(), 1):
            if line.strip():
                try:
                    obj = json.loads(line)
                except json.JSONDecodeError as exc:
                    raise ResultFileError(path, f"line {n}", f"not valid JSON ({exc.msg})") from None
                out.append(_parse(obj, path, f"line {n}: "))
        return out
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ResultFileError(path, f"line {exc.lineno}", f"not valid JSON ({exc.msg})") from None
    items = data if isinstance(data, list) else [data]
    return [_parse(obj, path, f"[{i}]." if isinstance(data, list) else "") for i, obj in enumerate(items)]


def write_grasps(path: str | Path, grasps: list[Grasp]) -> Path:
    """Write grasps atomically: ``.jsonl`` one per line, else a JSON list (one object if one grasp).

    The text goes to ``<path>.tmp`` first, then replaces ``path``; on failure (an ``OSError``
    such as ``path`` being a folder) the temp file is removed and the error raised."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    base = path.resolve().parent
    dicts = [g.to_dict(base) for g in grasps]
    if path.suffix == ".jsonl":
        text = "".join(json.dumps(d) + "\n" for d in dicts)
    else:
        text = json.dumps(dicts[0] if len(dicts) == 1 else dicts, indent=1) + "\n"
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    except BaseException:
        if tmp.is_file():           # no half-written temp file left behind
            tmp.unlink()
        raise
    return path


def append_jsonl(path: str | Path, grasp_dict: dict) -> None:
    """Append one line whole (a single write, flushed and synced) to a JSON Lines file."""
    line = (json.dumps(_jsonable(grasp_dict)) + "\n").encode()
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, line)
        os.fsync(fd)
    finally:
        os.close(fd)


def make_grasp(cfg, contacts: list[Contact], quality: dict, verification: dict, solver: dict) -> Grasp:
    """A grasp record of a :class:`~cxopt.configuration.Configuration` of an instance."""
    inst = cfg.instance
    objects = []
    for p, (t, quat) in zip(inst.payloads, cfg.poses):
        objects.append({"name": p.name, **p.shape.to_dict(), "position": list(map(float, t)),
                        "quaternion": list(map(float, quat)), "mass": float(p.mass)})
    obstacles = []
    for k, o in enumerate(inst.obstacles):
        M = cfg.obstacle_placement(k)
        w, x, y, z = pin.Quaternion(M.rotation).coeffs()[[3, 0, 1, 2]]
        obstacles.append({"name": o.name, **o.shape.to_dict(), "frame": o.frame,
                          "position": list(map(float, M.translation)), "quaternion": [float(w), float(x), float(y), float(z)]})
    quality = dict(quality)
    if "measure" in quality:      # what an outside check needs to compute the same number
        quality.update(friction_edges=int(inst.friction_edges), torque_about="payload centre of mass",
                       centers=[cfg.payload_center(j).tolist() for j in range(len(inst.payloads))],
                       torque_scale=[inst.torque_length(p) for p in inst.payloads])
    th = inst.thresholds
    verification = {**verification, "tolerances": {
        "penetration": th.penetration_tolerance, "contact": th.contact_tolerance, "self_margin": th.self_margin,
        "singularity_min": th.singularity_min, "q_min": th.q_min}}
    from .grasp_hand import urdf_sha256

    grasp = Grasp(instance=inst.name, hand=inst.hand.name, hand_urdf=str(inst.hand.urdf_path),
                  hand_urdf_sha256=urdf_sha256(inst.hand.urdf_path),
                  joints=cfg.joints_by_name, objects=objects, friction=float(inst.friction), contacts=list(contacts),
                  quality=quality, verification=verification, solver=dict(solver), obstacles=obstacles,
                  frame=inst.hand.root)
    from .sim.squeeze_pose import (
        squeeze_record,  # the physics protocol's squeeze (no MuJoCo needed)
    )

    grasp.squeeze = squeeze_record(inst.hand, grasp)
    return grasp
