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

from .errors import InputError, ResultFileError
from .grasp_fields import (  # noqa: F401  (re-exported: the format's constants and shared checks)
    NORMAL_NORM_TOL, OBSTACLE_SHAPES, QUATERNION_NORM_TOL, SHAPES, SIZE_COUNTS, contact_fields, friction_edges,
    is_number, need, number, pregrasp_field, quality_field, solid, solid_fields, unique_names, urdf_sha_field,
    verification_field)
from .textfile import parse_json, read_text, usable_path
from .values import shown

SCHEMA = "cxopt.grasp/1"
@dataclass
class Contact:
    """A hand–payload contact: ``point`` [m] and outward payload ``normal`` in the hand root frame;
    ``signed_distance`` [m] of the link to the payload (> 0 apart, < 0 penetrating: minus the depth)."""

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
        """``verification["passed"]``: the grasp passed the exact checks (False when absent)."""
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
        """Validate and build a grasp; relative paths are taken relative to ``source``'s folder
        (a path or a string)."""
        return _parse(d, Path(source), where)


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


def _parse(d: Any, source: Path, where: str) -> Grasp:
    if not isinstance(d, dict):
        raise ResultFileError(source, where.rstrip(". :"), "a grasp must be a JSON object")
    if d.get("schema") != SCHEMA:
        raise ResultFileError(source, f"{where}schema", f"must be {SCHEMA!r}, got {d.get('schema')!r}")
    base = source.parent
    urdf = need(d, "hand_urdf", str, source, where)
    usable_path(base / urdf, ResultFileError, source, f"{where}hand_urdf")   # (base / an absolute path: itself)
    urdf = urdf if Path(urdf).is_absolute() else str((base / urdf).resolve())
    if not Path(urdf).is_file():   # a file from another machine: a shipped hand is found by name
        from .hand.library import shipped_urdf

        local = shipped_urdf(str(d.get("hand", "")))
        urdf = str(local) if local is not None else urdf
    joints = need(d, "joints", dict, source, where)
    for k, v in joints.items():
        if not is_number(v):
            raise ResultFileError(source, f"{where}joints.{k}", "must be a finite number [rad]")
    objects = [solid(obj, source, f"{where}objects[{i}].", SHAPES)
               for i, obj in enumerate(need(d, "objects", list, source, where))]
    obstacles = [solid(obj, source, f"{where}obstacles[{i}].", OBSTACLE_SHAPES)
                 for i, obj in enumerate(need(d, "obstacles", list, source, where) if "obstacles" in d else [])]
    names = unique_names(objects, obstacles, source, where)
    contacts = [Contact(**contact_fields(c, names, source, f"{where}contacts[{i}]."))
                for i, c in enumerate(need(d, "contacts", list, source, where))]
    return Grasp(instance=need(d, "instance", str, source, where), hand=need(d, "hand", str, source, where),
                 hand_urdf=urdf, joints={k: float(v) for k, v in joints.items()}, objects=objects,
                 friction=number(d, "friction", source, where, "", 0.0), contacts=contacts,
                 quality=quality_field(d, source, where), verification=verification_field(d, source, where),
                 solver=need(d, "solver", dict, source, where),
                 loads=d.get("loads", {}) if isinstance(d.get("loads", {}), dict) else {},
                 squeeze=need(d, "squeeze", dict, source, where) if "squeeze" in d else {},
                 pregrasp=pregrasp_field(d, source, where), hand_urdf_sha256=urdf_sha_field(d, source, where),
                 obstacles=obstacles, frame=need(d, "frame", str, source, where) if "frame" in d else "")


POSES = ("grasp", "pregrasp", "squeeze")
_NO_POSE = {"squeeze": "files before 2026-12-23 have none",
            "pregrasp": "files before the night of 2026-12-23 and unverified grasps have none"}


def pose_joints(grasp: Grasp, pose: str, joints: list[str], source=None, where: str = "", hint: str = "") -> np.ndarray:
    """Joint values [rad] in the order of ``joints`` of one of the file's :data:`POSES`: the
    grasp's own ``joints``, or its ``pregrasp`` / ``squeeze`` record's, every one a finite
    number; ResultFileError naming ``where`` + the key otherwise (``hint``: what to do instead)."""
    values, key = grasp.joints, "joints"
    if pose != "grasp":
        rec, key = getattr(grasp, pose), f"{pose}.joints"
        values = rec.get("joints")
        if not isinstance(values, dict):
            why = rec.get("reason") or _NO_POSE[pose]
            raise ResultFileError(source, f"{where}{key}", f"no {pose} pose ({why})" + (f": {hint}" if hint else ""))
    for j in joints:
        v = values.get(j)
        if not is_number(v):
            raise ResultFileError(source, f"{where}{key}.{j}", "missing (every movable URDF joint is needed)"
                                  if j not in values else f"must be a finite number [rad], got {shown(v)}")
    return np.array([values[j] for j in joints], dtype=float)


def pregrasp_wrist(grasp: Grasp) -> np.ndarray:
    """The hand root's move [m] shape=(3,) at the file's pregrasp, in the hand root frame at the
    grasp (zeros without a ``wrist``: the fingers alone open; checked when read)."""
    return np.array(grasp.pregrasp.get("wrist", [0.0, 0.0, 0.0]), dtype=float)


def read_grasps(path: str | Path, allow_empty: bool = True) -> list[Grasp]:
    """Read a ``.json`` (one grasp or a list) or ``.jsonl`` file; :class:`ResultFileError` on bad
    input, and on a file without a grasp (an empty list or ``.jsonl``) unless ``allow_empty``."""
    if not isinstance(path, (str, os.PathLike)):
        raise ResultFileError(None, "path", f"must be a file path, got {type(path).__name__}")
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
                out.append(_parse(parse_json(line, path, ResultFileError, f"line {n}"), path, f"line {n}: "))
        return out
    data = parse_json(text, path, ResultFileError)
    items = data if isinstance(data, list) else [data]
    return [_parse(obj, path, f"[{i}]." if isinstance(data, list) else "") for i, obj in enumerate(items)]


def write_grasps(path: str | Path, grasps: list[Grasp]) -> Path:
    """Write grasps atomically: ``.jsonl`` one per line, else a JSON list (one object if one grasp).

    The text goes to ``<path>.tmp`` first, then replaces ``path``; on failure (an ``OSError``
    such as ``path`` being a folder) the temp file is removed and the error raised."""
    if not isinstance(path, (str, os.PathLike)):
        raise InputError(None, "path", f"must be a file path, got {type(path).__name__}")
    if not isinstance(grasps, (list, tuple)) or not all(isinstance(g, Grasp) for g in grasps):
        raise InputError(path, "grasps", "must be a list of Grasp records (cxopt.grasp.Grasp)")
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
