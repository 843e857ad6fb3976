"""A hand: its URDF loaded with Pinocchio, its joint limits, and its fingers found from the tree."""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import HandError
from ..textfile import usable_path
from .resources import cmeel_share_dirs
from .spec import HandSpec
from .urdfcheck import check_urdf_xml, mesh_candidates, mesh_link, urdfdom_quiet


JOINT_TYPES = "only revolute and prismatic joints are supported (give continuous joints limits)"
LIMIT_TOL = 1e-6   # [rad] a joint value read from a file this far outside its limits is clipped, not refused


@dataclass(frozen=True)
class Finger:
    """A chain from the palm to a leaf link.

    ``links`` are the finger's own links (palm side first, the palm excluded); ``joints`` every
    movable joint that moves them, palm joints included (the paper's {θ}_i), in q order;
    ``q_indices`` their positions in the configuration vector q.
    """

    name: str
    links: tuple[str, ...]
    joints: tuple[str, ...]
    q_indices: tuple[int, ...]

    @property
    def tip(self) -> str:
        """The finger's last link, the one farthest from the palm."""
        return self.links[-1]


@dataclass(frozen=True)
class UrdfTree:
    """The link tree of a URDF as written (no Pinocchio model): its ``root`` link, each link's
    parent and joint, each joint's URDF type, and the ``limits`` (lower, upper) [rad or m] of
    the revolute and prismatic joints (URDF's defaults 0 for a missing attribute)."""

    root: str
    parent: dict[str, str]           # child link -> parent link
    joint_of: dict[str, str]         # child link -> joint name
    joint_type: dict[str, str]       # joint name -> URDF type
    limits: dict[str, tuple[float, float]] = field(default_factory=dict)


def _read_tree(urdf: Path, mesh_dirs: list[str] | None = None) -> UrdfTree:
    try:
        robot = ET.parse(urdf).getroot()
    except ET.ParseError as exc:
        raise HandError(urdf, "", f"not valid XML ({exc})") from None
    except OSError as exc:
        raise HandError(urdf, "", f"cannot read ({exc.strerror or exc})") from None
    check_urdf_xml(urdf, robot, mesh_dirs)
    links = [el.get("name") for el in robot.findall("link")]
    parent, joint_of, jtype, limits = {}, {}, {}, {}
    for el in robot.findall("joint"):
        child = el.find("child").get("link")
        parent[child] = el.find("parent").get("link")
        joint_of[child] = el.get("name")
        jtype[el.get("name")] = el.get("type")
        lim = el.find("limit")
        if el.get("type") in ("revolute", "prismatic"):
            limits[el.get("name")] = (float(lim.get("lower", 0.0)), float(lim.get("upper", 0.0)))
    roots = [lk for lk in links if lk not in parent]
    return UrdfTree(roots[0], parent, joint_of, jtype, limits)


def assimp_reason(message: str) -> str | None:
    """assimp's reason, on one line, in coal's mesh loader error ``message`` (a page: the C++
    file, function and line, the reason and a hint); None if it is not such a message."""
    if "mesh_loader" not in message or "message:" not in message:
        return None
    said = message.split("message:", 1)[1].split("Hint:", 1)[0]
    return "; ".join(line.strip() for line in said.splitlines() if line.strip())


def _load_error(urdf: Path, message: str, package_dirs: list[str]) -> HandError:
    """Pinocchio's failure as a one-line HandError; a missing mesh names its link and the folders
    searched (Pinocchio looks a relative or ``package://`` mesh path up in ``package_dirs``), a
    mesh assimp cannot read names its link and assimp's reason (coal's message is a page: the
    C++ file, function and line, and a hint)."""
    missing = re.fullmatch(r"Mesh (.+) could not be found\.?", message.strip())
    link = missing and mesh_link(ET.parse(urdf).getroot(), missing.group(1))
    if link:
        return HandError(urdf, f"link {link}", f"mesh file {missing.group(1)!r} not found (looked up in "
                         f"{', '.join(package_dirs)})")
    reason = assimp_reason(message)
    if reason is not None:
        file = re.search(r"(?:in file|resource) ([^\s;]+)", reason)
        link = file and _mesh_file_link(urdf, Path(file.group(1)), package_dirs)
        if link:
            return HandError(urdf, f"link {link[0]}", f"mesh file {link[1]!r} is not a mesh assimp can read ({reason})")
        return HandError(urdf, "", f"Pinocchio cannot read a mesh ({reason})")
    one_line = "; ".join(line.strip() for line in message.splitlines() if line.strip())
    return HandError(urdf, "", f"Pinocchio cannot load it ({one_line})")


def _mesh_file_link(urdf: Path, path: Path, package_dirs: list[str]) -> tuple[str, str] | None:
    """(link, filename attribute) of the collision ``<mesh>`` of ``urdf`` that is the file ``path``."""
    for link in ET.parse(urdf).getroot().findall("link"):
        for mesh in link.iterfind("./collision/geometry/mesh"):
            name = mesh.get("filename", "")
            if any(c.resolve() == path.resolve() for c in mesh_candidates(urdf, name, package_dirs)):
                return link.get("name"), name
    return None


def _meshes_as_hulls(model, collision_model, urdf: Path) -> None:
    """Replace every link mesh (a coal BVH of triangles) by its convex hull, in place: the NLP
    models a link mesh as its hull, so the exact checks (warm starter, grid, verifier) do too.
    coal's distance to triangles misses a payload inside a closed mesh and underestimates deep
    penetrations; to the hull it is a signed distance (MuJoCo, too, collides a mesh as its hull).
    A flat mesh (no volume, so no hull) is a :class:`HandError` naming its link."""
    import coal

    from ..errors import GeometryError
    from ..geometry.polytope import ConvexPolytope

    for go in collision_model.geometryObjects:
        if not isinstance(go.geometry, coal.BVHModelBase):
            continue
        link = model.frames[go.parentFrame].name
        try:
            hull = ConvexPolytope(np.asarray(go.geometry.vertices(), dtype=float), source=str(urdf))
        except GeometryError:
            raise HandError(urdf, f"link {link}", f"mesh {go.meshPath!r} is flat or has fewer than 4 "
                            "vertices: it has no convex hull (cxopt models a link mesh as its hull)") from None
        go.geometry = hull.coal_geometry()


@lru_cache(maxsize=32)
def _tree_of(urdf: str, mtime: float) -> UrdfTree:
    return _read_tree(Path(urdf))


def read_urdf_tree(urdf: str | Path) -> UrdfTree:
    """:class:`UrdfTree` of ``urdf`` (remembered while the file is unchanged); HandError if it
    cannot be read."""
    urdf = Path(urdf)
    try:
        mtime = urdf.stat().st_mtime
    except OSError as exc:
        raise HandError(urdf, "", f"cannot read ({exc.strerror or exc})") from None
    return _tree_of(str(urdf), mtime)


class HandModel:
    """A hand loaded from a URDF (kinematics and collision geometry) plus its spec.

    Attributes:
        name: the hand's name.
        urdf_path: absolute path of the URDF.
        model: the Pinocchio model (fixed base at the root link).
        collision_model: the URDF's collision geometry (``pin.GeometryModel``).
        joint_names: movable joints in q order; ``lower``/``upper`` their limits [rad], shape=(nq,).
        fingers: chains from the palm to each leaf link.
        contact_links: links allowed to touch a payload.
        frozen: joint name -> value [rad] that the spec freezes.
    """

    def __init__(self, spec: HandSpec):
        self.spec = spec
        self.name = spec.name
        self.urdf_path = usable_path(spec.urdf, HandError, spec.source, "urdf").resolve()
        if not self.urdf_path.is_file():
            raise HandError(spec.source or self.urdf_path, "urdf", f"URDF file not found: {self.urdf_path}")
        package_dirs = [str(p) for p in [*spec.package_dirs, self.urdf_path.parent, *cmeel_share_dirs()]]
        self._tree = _read_tree(self.urdf_path, package_dirs)
        try:
            with urdfdom_quiet(self.urdf_path):
                self.model, self.collision_model = pin.buildModelsFromUrdf(
                    str(self.urdf_path), package_dirs=package_dirs,
                    geometry_types=[pin.GeometryType.COLLISION])
        except (RuntimeError, ValueError) as exc:
            raise _load_error(self.urdf_path, str(exc), package_dirs) from None
        _meshes_as_hulls(self.model, self.collision_model, self.urdf_path)
        self.root = spec.root or self._tree.root
        if self.root != self._tree.root:
            raise HandError(spec.source, "root", f"{self.root!r} is not the URDF's root link {self._tree.root!r}")
        self.joint_names: list[str] = []
        for jid in range(1, self.model.njoints):
            if self.model.nqs[jid] != 1:
                raise HandError(self.urdf_path, f"joint {self.model.names[jid]}", JOINT_TYPES)
            self.joint_names.append(self.model.names[jid])
        if not self.joint_names:
            raise HandError(self.urdf_path, "joint", "no movable joint: a hand needs revolute or prismatic joints")
        self.lower = np.array(self.model.lowerPositionLimit, dtype=float)
        self.upper = np.array(self.model.upperPositionLimit, dtype=float)
        for i, name in enumerate(self.joint_names):
            if not (math.isfinite(self.lower[i]) and math.isfinite(self.upper[i])) or self.lower[i] > self.upper[i]:
                raise HandError(self.urdf_path, f"joint {name}", "needs finite <limit lower upper> with lower <= upper")
        self.frozen = {}
        for name, deg in spec.frozen_deg.items():
            i = self.joint_index(name, source=spec.source, key=f"frozen.{name}")
            self.frozen[name] = self.joint_value(i, deg, spec.source, f"frozen.{name}")
        self.fingers = self._find_fingers()
        self.contact_links = self._contact_links()

    def joint_value(self, i: int, deg: float, source, key: str, error: type = HandError) -> float:
        """Joint ``i``'s value [rad] for ``deg`` [deg] given in a file: clipped to the URDF limits
        when within :data:`LIMIT_TOL` of them (a limit rounded when written in degrees), else
        ``error`` (an InputError class) naming ``source`` and ``key``."""
        value = math.radians(deg)
        if not self.lower[i] - LIMIT_TOL <= value <= self.upper[i] + LIMIT_TOL:
            raise error(source, key, f"{deg:g} deg is outside the joint's URDF limits "
                                     f"[{math.degrees(self.lower[i]):g}, {math.degrees(self.upper[i]):g}] deg")
        return float(min(max(value, self.lower[i]), self.upper[i]))

    # ------------------------------------------------------------------ structure
    @property
    def nq(self) -> int:
        """Length of the joint vector q: one value per movable joint (Pinocchio's ``model.nq``)."""
        return self.model.nq

    @cached_property
    def links(self) -> list[str]:
        """Every link of the URDF: the root first, then each joint's child link in file order."""
        return [self._tree.root, *self._tree.parent]

    def joint_index(self, name: str, source=None, key: str | None = None, error: type = HandError) -> int:
        """Index of joint ``name`` in q; ``error`` (an InputError class) naming ``source``/``key`` if unknown."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise error(source or self.urdf_path, key or "joint",
                            f"unknown joint {name!r} (hand {self.name} has: {', '.join(self.joint_names)})") from None

    def chain(self, link: str) -> list[str]:
        """Links from the root to ``link``, both included."""
        path = [link]
        while path[-1] in self._tree.parent:
            path.append(self._tree.parent[path[-1]])
        return path[::-1]

    def movable_joints_to(self, link: str) -> list[str]:
        """Movable joints between the root and ``link``, in q order."""
        names = {self._tree.joint_of[lk] for lk in self.chain(link)[1:]}
        return [j for j in self.joint_names if j in names]

    def _find_fingers(self) -> list[Finger]:
        spec = self.spec
        if spec.fingers is not None:
            fingers = []
            for fname, links in spec.fingers.items():
                for lk in links:
                    if lk not in self.links:
                        raise HandError(spec.source, f"fingers.{fname}", f"unknown link {lk!r}")
                if self.chain(links[-1])[-len(links):] != links:
                    raise HandError(spec.source, f"fingers.{fname}", "links must be a chain, palm side first")
                fingers.append(self._finger(fname, links))
            self._check_disjoint(spec.fingers)
            return fingers
        children = {}
        for c, p in self._tree.parent.items():
            children.setdefault(p, []).append(c)
        leaves = [lk for lk in self.links if lk not in children]
        fingers = []
        for leaf in leaves:
            path = self.chain(leaf)[1:]
            # the finger's own links start after the last branching link
            start = max((i + 1 for i, lk in enumerate(path) if len(children.get(lk, [])) > 1), default=0)
            own = path[start:]
            if own and self.movable_joints_to(leaf):
                fingers.append(self._finger(own[0], own))
        return fingers

    def _check_disjoint(self, fingers: dict[str, list[str]]) -> None:
        """Fingers of a spec share no link, and none hangs below another's links (its joints and
        self-collision pairs would be another finger's): a :class:`HandError` naming the finger."""
        owner: dict[str, str] = {}
        for fname, links in fingers.items():
            for lk in links:
                if lk in owner:
                    raise HandError(self.spec.source, f"fingers.{fname}", f"link {lk!r} is already in finger {owner[lk]}")
                owner[lk] = fname
        for fname, links in fingers.items():
            above = next((lk for lk in reversed(self.chain(links[0])[:-1]) if lk in owner), None)   # the nearest
            if above is not None:
                raise HandError(self.spec.source, f"fingers.{fname}", f"its first link {links[0]!r} hangs below "
                                f"finger {owner[above]}'s link {above!r}: a finger starts at the palm side")

    def _finger(self, name: str, links: list[str]) -> Finger:
        joints = self.movable_joints_to(links[-1])
        return Finger(name, tuple(links), tuple(joints), tuple(self.joint_names.index(j) for j in joints))

    def finger_of(self, link: str) -> Finger | None:
        """The finger a link belongs to (None for the palm and shared links)."""
        return next((f for f in self.fingers if link in f.links), None)

    # ------------------------------------------------------------------ geometry
    def link_of_geometry(self, gid: int) -> str:
        """The URDF link that collision object ``gid`` is attached to."""
        return self.model.frames[self.collision_model.geometryObjects[gid].parentFrame].name

    @cached_property
    def link_geometries(self) -> dict[str, list[int]]:
        """Link name -> indices of its collision objects in ``collision_model``."""
        out: dict[str, list[int]] = {}
        for gid in range(self.collision_model.ngeoms):
            out.setdefault(self.link_of_geometry(gid), []).append(gid)
        return out

    @cached_property
    def extent(self) -> float:
        """The hand's reach [m]: the largest distance from the root link's origin of any point of
        a collision geometry's bounding sphere (coal's local AABB sphere) at :meth:`neutral`
        (0 for a hand without collision geometry). ``cxopt check`` compares payload sizes with it."""
        data = self.model.createData()
        gdata = pin.GeometryData(self.collision_model)
        pin.updateGeometryPlacements(self.model, data, self.collision_model, gdata, self.neutral())
        reach = 0.0
        for gid, g in enumerate(self.collision_model.geometryObjects):
            g.geometry.computeLocalAABB()
            centre = gdata.oMg[gid].act(np.asarray(g.geometry.aabb_center, dtype=float))
            reach = max(reach, float(np.linalg.norm(centre)) + float(g.geometry.aabb_radius))
        return reach

    @cached_property
    def reach_bound(self) -> float:
        """A bound [m] on the distance from the root link's origin of any point of any collision
        geometry at *any* configuration within the joint limits (frozen joints included at any
        value): along each geometry's chain the joint offsets' lengths, a prismatic joint's
        largest |limit|, then the geometry's bounding sphere (triangle inequality; a revolute
        joint turns about its own origin, so it moves no later offset's length). The revolute
        joints' limits are not used, so it may exceed the true reach: 0.207 against ~0.150 m on
        the Utah/MIT hand, whose thumb would have to bend outwards. ``cxopt check`` warns of a
        payload beyond it (:mod:`cxopt.pipeline.reach`)."""
        model, reach = self.model, 0.0
        along = [0.0] * model.njoints                    # the bound at each joint's origin
        for i in range(1, model.njoints):
            step = float(np.linalg.norm(model.jointPlacements[i].translation))
            jm = model.joints[i]
            if jm.shortname().startswith(("JointModelP", "JointModelPrismatic")):
                lo, hi = model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q]
                step += max(abs(float(lo)), abs(float(hi)))
            along[i] = along[model.parents[i]] + step
        for g in self.collision_model.geometryObjects:
            g.geometry.computeLocalAABB()
            centre = g.placement.act(np.asarray(g.geometry.aabb_center, dtype=float))
            reach = max(reach, along[g.parentJoint] + float(np.linalg.norm(centre)) + float(g.geometry.aabb_radius))
        return reach

    def _contact_links(self) -> list[str]:
        if self.spec.contact_links is None:
            return [lk for lk in self.links if lk in self.link_geometries]
        for lk in self.spec.contact_links:
            if lk not in self.links:
                raise HandError(self.spec.source, "contact_links", f"unknown link {lk!r}")
        return list(self.spec.contact_links)

    def point_jacobian(self, q, link: str, point) -> np.ndarray:
        """Translational Jacobian shape=(3, nq) [m/rad] at joints ``q`` [rad] of ``point`` [m]
        (hand root frame) fixed to ``link``."""
        fid = self.model.getFrameId(link, pin.BODY)
        data = self.model.createData()
        J = pin.computeFrameJacobian(self.model, data, np.asarray(q, dtype=float), fid, pin.LOCAL_WORLD_ALIGNED)
        r = np.asarray(point, dtype=float) - data.oMf[fid].translation
        return J[:3] - pin.skew(r) @ J[3:]

    def neutral(self) -> np.ndarray:
        """A configuration within limits, shape=(nq,) [rad]: 0 clipped to the limits, frozen joints at their values."""
        q = np.clip(np.zeros(self.nq), self.lower, self.upper)
        for name, value in self.frozen.items():
            q[self.joint_names.index(name)] = value
        return q

    def __repr__(self) -> str:
        return f"HandModel({self.name!r}, nq={self.nq}, fingers={[f.name for f in self.fingers]})"
