"""Grasp problems: a hand, its free joints, one or more payloads, obstacles, friction, quality.

Files are TOML in metres and degrees; everything inside is in metres and radians. The schema is
documented in ``instances/README.md``; :func:`load_instance` checks every key.
"""

from __future__ import annotations

import os

import re
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from .errors import GeometryError, HandError, InstanceError
from .geometry import make_shape
from .geometry.pose import Pose, rpy_to_quaternion
from .geometry.shape import Shape
from .hand.library import load_hand
from .hand.model import HandModel
from .paths import instances_dir
from .textfile import usable_path
from .tomlread import Table, load_toml
from .values import name_problem, reach_problem, solid_name_problem

POSE_COMPONENTS = ("x", "y", "z", "rotation")
QUALITY_MEASURES = ("q1", "q1_forces")
SHAPE_KEYS = {
    "sphere": ("radius",), "box": ("half_extents",), "cylinder": ("radius", "half_length"),
    "capsule": ("radius", "half_length"), "ellipsoid": ("semi_axes",), "polytope": ("vertices", "A", "b"),
    "mesh": ("file", "scale"), "plane": ("normal", "offset"),
}
PAYLOAD_SHAPES = tuple(k for k in SHAPE_KEYS if k != "plane")
# an instance's name names files (``cxopt grid``'s default --out, ``cxopt compare``'s outputs): no
# folder separators, no leading dot ("..", hidden files), no control or format characters
# (:func:`cxopt.values.name_problem`), at most MAX_NAME characters (a file name has at most 255 bytes)
SAFE_NAME = re.compile(r"[^./\\\x00-\x1f][^/\\\x00-\x1f]*")   # no folder parts, not hidden
MAX_NAME = 100
MAX_MASS = 1000.0                       # [kg] a payload for a hand; beyond, loads overflow and mean nothing
MAX_FRICTION = 10.0                     # μ above this is no Coulomb coefficient (rubber on rubber is ~1-2)
MAX_FRICTION_EDGES = 256                # the cone's edges: 8 is the default; beyond, a quality study's cost only


@dataclass(frozen=True)
class Payload:
    """One payload and its pose X relative to the hand root.

    ``position`` [m] shape=(3,) and ``quaternion`` [w, x, y, z] are the nominal pose (the frozen
    value, or the initial guess of a free one); ``free_position`` says which of x, y, z are free
    within ``position_lower``/``position_upper`` [m]; ``free_rotation`` frees the orientation.
    """

    name: str
    shape: Shape
    mass: float
    position: np.ndarray
    quaternion: np.ndarray
    free_position: tuple[bool, bool, bool]
    free_rotation: bool
    position_lower: np.ndarray
    position_upper: np.ndarray

    @property
    def pose(self) -> Pose:
        """The nominal pose (``position`` [m], ``quaternion`` [w, x, y, z]) in the hand root frame."""
        return Pose(self.position, self.quaternion)

    @property
    def pose_dim(self) -> int:
        """Dimension m of this payload's X-space (free position components + 3 if rotation free)."""
        return sum(self.free_position) + 3 * self.free_rotation


@dataclass(frozen=True)
class Obstacle:
    """A fixed obstacle; ``frame`` is ``"hand"`` or the name of the payload it is fixed to."""

    name: str
    shape: Shape
    frame: str
    pose: Pose


@dataclass(frozen=True)
class Thresholds:
    """Tolerances of the sets: d_s,min, self-collision margin [m], contact and penetration [m], Q_min.

    d_s,min bounds d_s, the product of the r largest singular values of a finger's contact-point
    Jacobian J shape=(3, k) (:mod:`cxopt.sets.singularity`; r its generic rank: min(3, k), 2 for a
    planar finger), so its unit is [m^r] (J in [m/rad] for revolute joints).
    """

    singularity_min: float = 1e-6
    self_margin: float = 0.001
    contact_tolerance: float = 0.001
    penetration_tolerance: float = 0.001
    q_min: float = 0.0


@dataclass(frozen=True)
class Instance:
    """A grasp problem. ``q_nominal`` shape=(nq,) [rad] holds frozen values and initial free values."""

    name: str
    path: Path | None
    description: str
    hand: HandModel
    free_joints: tuple[str, ...]
    q_nominal: np.ndarray
    payloads: tuple[Payload, ...]
    obstacles: tuple[Obstacle, ...]
    friction: float
    quality_measure: str
    friction_edges: int
    torque_scale: float | None
    thresholds: Thresholds

    @cached_property
    def free_indices(self) -> np.ndarray:
        """Indices in q of the free joints, shape=(n,)."""
        return np.array([self.hand.joint_index(j) for j in self.free_joints], dtype=int)

    def finger_free_joints(self) -> dict[str, list[str]]:
        """Finger name -> its free joints (the paper's n_i are their counts)."""
        free = set(self.free_joints)
        return {f.name: [j for j in f.joints if j in free] for f in self.hand.fingers}

    @property
    def cx_dim(self) -> int:
        """Dimension n + Σ m_j of the instance's CX-space."""
        return len(self.free_joints) + sum(p.pose_dim for p in self.payloads)

    @property
    def largest_subspace_dim(self) -> int:
        """The paper's eq. (11): max_i [ n_i + max(max_{j≠i} n_j, m) ], m the largest payload X-space."""
        n = [len(v) for v in self.finger_free_joints().values()]
        m = max(p.pose_dim for p in self.payloads)
        if not n:
            return m
        return max(ni + max(max((nj for j, nj in enumerate(n) if j != i), default=0), m)
                   for i, ni in enumerate(n))

    @property
    def active_fingers(self) -> list[str]:
        """Fingers with at least one free joint."""
        return [f for f, js in self.finger_free_joints().items() if js]

    def payload(self, name: str) -> Payload:
        """The payload named ``name`` (an :class:`InstanceError` naming the payloads if none is)."""
        found = next((p for p in self.payloads if p.name == name), None)
        if found is None:
            raise InstanceError(self.name, "payload", f"no payload {name!r}; payloads: "
                                                      f"{', '.join(p.name for p in self.payloads)}")
        return found

    def torque_length(self, payload: Payload) -> float:
        """Q1's torque scale L [m] for ``payload``: the instance's ``torque_scale``, else the
        payload's radius about its centre of mass (:attr:`~cxopt.geometry.shape.Shape.center_radius`)."""
        return float(self.torque_scale if self.torque_scale is not None else payload.shape.center_radius)


# ---------------------------------------------------------------------------------------------
def shipped_instances() -> dict[str, Path]:
    """Shipped instance name -> file (the ``*.toml`` files of :func:`cxopt.paths.instances_dir`)."""
    folder = instances_dir()
    return {f.stem: f for f in sorted(folder.glob("*.toml"))} if folder.is_dir() else {}


def resolve_instance_path(name_or_path: str | Path) -> Path:
    """A shipped instance name or a path to a TOML file -> the file's path."""
    text = str(name_or_path)
    shipped = shipped_instances()
    if text in shipped:
        return shipped[text]
    path = usable_path(text, InstanceError)
    if path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise InstanceError(path, "", "is a directory, not an instance file" if path.is_dir()
                                else "instance file not found")
        return path
    raise InstanceError(text, "", f"no such instance (shipped: {', '.join(shipped)}; or give a .toml path)")


def as_instance(instance: "Instance | str | os.PathLike") -> Instance:
    """``instance`` itself, or the instance a shipped name or a ``.toml`` path names
    (:func:`load_instance`); anything else is an :class:`InstanceError`."""
    if isinstance(instance, Instance):
        return instance
    if isinstance(instance, (str, os.PathLike)):
        return load_instance(instance)
    raise InstanceError(None, "instance", "must be an Instance, a shipped instance name or a .toml path, "
                                          f"got {type(instance).__name__}")


def load_instance(name_or_path: str | Path) -> Instance:
    """Load and validate an instance by shipped name or path; raises :class:`InstanceError`
    (:class:`~cxopt.errors.HandError` for a fault in the hand spec or URDF it names)."""
    path = resolve_instance_path(name_or_path)
    top = Table(load_toml(path, InstanceError), path, "", InstanceError)
    top.allow("name", "description", "hand", "joints", "payloads", "obstacles", "contact", "quality",
              "thresholds")
    hand = _read_hand(top, path)
    free, q = _read_joints(top, hand)
    name = top.str("name", path.stem)
    problem = name_problem(name, MAX_NAME) if SAFE_NAME.fullmatch(name) else \
        f"must not be empty, start with '.', or hold '/', '\\' or control characters, got {name!r}"
    if problem:
        top.fail("name", problem + ("" if top.has("name") else " (the file's stem)"))
    payloads = tuple(_read_payload(t, path, i) for i, t in enumerate(top.tables("payloads")))
    if not payloads:
        top.fail("payloads", "at least one [[payloads]] table is needed")
    names = [p.name for p in payloads]
    if len(set(names)) != len(names):
        top.fail("payloads", f"payload names must be distinct, got {names}")
    obstacle_tables = top.tables("obstacles")
    obstacles = tuple(_read_obstacle(t, path, names, i) for i, t in enumerate(obstacle_tables))
    seen: dict[str, int] = {}
    for i, (t, o) in enumerate(zip(obstacle_tables, obstacles)):
        if o.name in names:
            t.fail("name", f"{o.name!r} is a payload's name too: obstacle and payload names must be distinct")
        if o.name in seen:
            t.fail("name", f"{o.name!r} is obstacles[{seen[o.name]}]'s name too: obstacle names must be distinct")
        seen[o.name] = i
    contact = top.table("contact", {})
    contact.allow("friction")
    quality = top.table("quality", {})
    quality.allow("measure", "friction_edges", "torque_scale")
    edges = quality.num("friction_edges", 8, positive=True)
    if edges != int(edges) or not 3 <= edges <= MAX_FRICTION_EDGES:
        quality.fail("friction_edges", f"must be a whole number from 3 to {MAX_FRICTION_EDGES}, got {edges:g}")
    friction = contact.num("friction", 0.5, positive=True)
    if friction > MAX_FRICTION:
        contact.fail("friction", f"must be at most {MAX_FRICTION:g} (a Coulomb coefficient), got {friction:g}")
    th = top.table("thresholds", {})
    th.allow("singularity_min", "self_margin", "contact_tolerance", "penetration_tolerance", "q_min")
    d = Thresholds()
    thresholds = Thresholds(
        singularity_min=th.num("singularity_min", d.singularity_min, nonnegative=True),
        self_margin=th.num("self_margin", d.self_margin, nonnegative=True),
        contact_tolerance=th.num("contact_tolerance", d.contact_tolerance, positive=True),
        penetration_tolerance=th.num("penetration_tolerance", d.penetration_tolerance, positive=True),
        q_min=th.num("q_min", d.q_min, nonnegative=True))
    return Instance(
        name=name, path=path.resolve(), description=top.str("description", ""),
        hand=hand, free_joints=tuple(free), q_nominal=q, payloads=payloads, obstacles=obstacles,
        friction=friction,
        quality_measure=quality.str("measure", "q1", choices=QUALITY_MEASURES),
        friction_edges=int(edges),
        torque_scale=quality.num("torque_scale", positive=True) if quality.has("torque_scale") else None,
        thresholds=thresholds)


def _read_hand(top: Table, path: Path) -> HandModel:
    spec = top.str("hand")
    candidate = path.parent / spec
    target = candidate if candidate.suffix in (".toml", ".urdf") else spec
    try:
        return load_hand(target, source=path)
    except HandError as exc:
        # errors inside the hand's own files keep their file; a bad reference names this one
        if exc.path == str(path):
            raise InstanceError(path, "hand", exc.problem) from None
        raise


def _read_joints(top: Table, hand: HandModel) -> tuple[list[str], np.ndarray]:
    joints = top.table("joints", {})
    joints.allow("free", "values")
    raw_free = joints.data.get("free", [])
    if raw_free == "all":
        free = [j for j in hand.joint_names if j not in hand.frozen]
    else:
        free = joints.str_list("free", [])
    for j in free:
        hand.joint_index(j, source=top.path, key="joints.free", error=InstanceError)
    if len(set(free)) != len(free):
        joints.fail("free", "a joint is listed twice")
    frozen_by_hand = sorted(set(free) & set(hand.frozen))
    if frozen_by_hand:
        joints.fail("free", f"{frozen_by_hand[0]} is frozen by the hand spec")
    q = hand.neutral()
    values = joints.table("values", {})
    for name in values.data:
        i = hand.joint_index(name, source=top.path, key=f"joints.values.{name}", error=InstanceError)
        q[i] = hand.joint_value(i, values.num(name), top.path, values.key(name), error=InstanceError)
    return [j for j in hand.joint_names if j in set(free)], q


def _shape(t: Table, path: Path, kind: str):
    params = {k: t.data[k] for k in SHAPE_KEYS[kind] if k in t.data}
    if kind == "mesh" and isinstance(params.get("file"), str):
        f = usable_path(path.parent / params["file"], InstanceError, path, t.key("file"))   # (an absolute one: itself)
        params["file"] = str(f.resolve())   # absolute: make_shape
        # would resolve a relative one against the instance's folder once more
    try:
        shape = make_shape(kind, params, str(path))
    except GeometryError as exc:
        key = exc.key.split(".")[-1] if exc.key else "shape"
        raise InstanceError(path, t.key(key), exc.problem) from None
    # as a grasp file's (cxopt.grasp_fields): what cxopt writes, cxopt must read back
    if kind == "plane" and (problem := reach_problem(shape.offset)):
        t.fail("offset", problem + " (the normal scaled to norm 1)")
    if kind == "polytope" and (problem := reach_problem(np.abs(shape.vertices).max(), " of the payload's origin")):
        t.fail("vertices" if "vertices" in params else "b", problem)
    return shape


def _orientation(t: Table) -> np.ndarray:
    if t.has("quaternion") and t.has("rpy"):
        t.fail("rpy", "give either quaternion or rpy, not both")
    if t.has("rpy"):
        return rpy_to_quaternion(np.radians(t.vec("rpy", 3)))
    q = np.array(t.vec("quaternion", 4, [1.0, 0.0, 0.0, 0.0]))
    norm = np.linalg.norm(q)
    if abs(norm - 1.0) > 1e-6:
        t.fail("quaternion", f"must be a unit quaternion [w, x, y, z], norm is {norm:.6g}")
    return q / norm


def _read_payload(t: Table, path: Path, index: int) -> Payload:
    kind = t.str("shape", choices=PAYLOAD_SHAPES)
    t.allow("name", "shape", "mass", "position", "quaternion", "rpy", "free", "position_lower",
            "position_upper", *SHAPE_KEYS[kind])
    shape = _shape(t, path, kind)
    free = t.str_list("free", [])
    for c in free:
        if c not in POSE_COMPONENTS:
            t.fail("free", f"unknown pose component {c!r} (allowed: {', '.join(POSE_COMPONENTS)})")
    if len(set(free)) < len(free):
        t.fail("free", "a pose component is listed twice")
    if kind == "sphere" and "rotation" in free:
        t.fail("free", "a sphere's orientation never matters: free only x, y, z")
    free_pos = tuple(c in free for c in "xyz")
    position = np.array(t.vec("position", 3, reach=True))
    if not any(free_pos):
        for k in ("position_lower", "position_upper"):
            if t.has(k):
                t.fail(k, "no position component is free (free has none of x, y, z): drop it or free one")
    lower = np.array(t.vec("position_lower", 3, reach=True)) if any(free_pos) else position.copy()
    upper = np.array(t.vec("position_upper", 3, reach=True)) if any(free_pos) else position.copy()
    for i, c in enumerate("xyz"):
        if lower[i] > upper[i]:                  # a frozen component's bounds too: a typo either way
            t.fail("position_lower", f"{c}: lower {lower[i]} > upper {upper[i]}")
        if not free_pos[i]:
            lower[i] = upper[i] = position[i]
        elif not lower[i] <= position[i] <= upper[i]:
            t.fail("position", f"{c} = {position[i]} is outside [{lower[i]}, {upper[i]}]")
    name = t.str("name", f"payload{index}")
    if problem := solid_name_problem(name, payload=True):
        t.fail("name", problem)
    mass = t.num("mass", 0.1, positive=True)
    if mass > MAX_MASS:
        t.fail("mass", f"must be at most {MAX_MASS:g} kg (a payload for a hand), got {mass:g}")
    return Payload(name=name, shape=shape,
                   mass=mass, position=position, quaternion=_orientation(t),
                   free_position=free_pos, free_rotation="rotation" in free,
                   position_lower=lower, position_upper=upper)


def _read_obstacle(t: Table, path: Path, payload_names: list[str], index: int) -> Obstacle:
    kind = t.str("shape", choices=tuple(SHAPE_KEYS))
    t.allow("name", "shape", "frame", "position", "quaternion", "rpy", *SHAPE_KEYS[kind])
    frame = t.str("frame", payload_names[0])
    if frame != "hand" and frame not in payload_names:
        t.fail("frame", f"must be 'hand' or a payload name ({', '.join(payload_names)}), got {frame!r}")
    pose = Pose(np.array(t.vec("position", 3, [0.0, 0.0, 0.0], reach=True)), _orientation(t))
    name = t.str("name", f"obstacle{index}")
    if problem := solid_name_problem(name, payload=False):
        t.fail("name", problem)
    return Obstacle(name=name, shape=_shape(t, path, kind),
                    frame=frame, pose=pose)
