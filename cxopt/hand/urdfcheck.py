"""Check a URDF's XML for what urdfdom would reject, before Pinocchio reads it.

urdfdom (Pinocchio's URDF parser) prints its complaints to the C-level stderr and then either
fails with a bare "does not contain a valid URDF model" or, for a bad ``<collision>``,
``<visual>`` or ``<inertial>``, silently drops that element and loads the rest. The checks here
name the file, the element and what is wrong in one :class:`~cxopt.errors.HandError`, so that
urdfdom never gets to print; :func:`urdfdom_quiet` catches whatever it still prints.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
import tempfile
import threading
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

from ..errors import HandError
from ..values import reach_problem

JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
_GEOMETRY = {"box": ("size",), "sphere": ("radius",), "cylinder": ("radius", "length"), "mesh": ("filename",)}
_INERTIA = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
# joint sub-elements: attribute -> required; all are numbers but mimic's joint
_JOINT_PARTS = {
    "limit": {"lower": False, "upper": False, "effort": True, "velocity": True},
    "dynamics": {"damping": False, "friction": False},
    "calibration": {"rising": False, "falling": False},
    "safety_controller": {"k_velocity": True, "k_position": False, "soft_lower_limit": False,
                          "soft_upper_limit": False},
    "mimic": {"joint": True, "multiplier": False, "offset": False},
}


def _number(text: str) -> bool:
    """A finite number as urdfdom parses it (``inf`` and ``nan`` are rejected)."""
    try:
        return abs(float(text)) < float("inf")
    except ValueError:
        return False


def _vector_problem(el: ET.Element | None, attr: str, n: int = 3, positive: bool = False,
                    reach: bool = False) -> str | None:
    """``reach``: the numbers are lengths [m], within ±:data:`~cxopt.values.MAX_LENGTH`."""
    if el is None or el.get(attr) is None:
        return None
    parts = el.get(attr).split()
    if len(parts) != n or not all(_number(p) for p in parts):
        return f"<{el.tag} {attr}={el.get(attr)!r}> must be {n} numbers"
    if positive and not all(float(p) > 0 for p in parts):
        return f"<{el.tag} {attr}={el.get(attr)!r}> must be {n} positive numbers"
    return _reach(el, attr, parts) if reach else None


def _reach(el: ET.Element, attr: str, parts: list[str]) -> str | None:
    """Lengths [m] of a hand beyond ±100 m: no hand is that big, and coal's and the sphere sets'
    numbers lose every digit of a millimetre there."""
    problem = next((p for p in (reach_problem(float(v)) for v in parts) if p), None)
    return f"<{el.tag} {attr}={el.get(attr)!r}> {problem}" if problem else None


def _origin_problem(el: ET.Element, reach: bool = False) -> str | None:
    origin = el.find("origin")
    return _vector_problem(origin, "xyz", reach=reach) or _vector_problem(origin, "rpy")


def _geometry_problem(el: ET.Element) -> str | None:
    """What is wrong with a ``<collision>`` or ``<visual>`` element, or None."""
    geometry = el.find("geometry")
    if geometry is None:
        return "has no <geometry>"
    shapes = list(geometry)
    if not shapes:
        return "<geometry> is empty (give a box, sphere, cylinder or mesh)"
    shape = shapes[0]
    if shape.tag not in _GEOMETRY:
        return f"<geometry> <{shape.tag}> is not a URDF shape (box, sphere, cylinder, mesh)"
    for attr in _GEOMETRY[shape.tag]:
        if shape.get(attr) is None:
            return f"<{shape.tag}> needs the attribute {attr!r}"
    # a collision shape must have a volume (urdfdom takes any number; a zero or negative size
    # hangs or breaks the solve); cxopt never reads a visual, so only its syntax is checked
    positive = el.tag == "collision"
    if shape.tag == "box":
        bad = _vector_problem(shape, "size", positive=positive, reach=positive)
    elif shape.tag == "mesh":             # a negative scale mirrors the mesh (a left hand from a right one)
        bad = _vector_problem(shape, "scale")
        if not bad and positive and shape.get("scale") is not None and \
                not all(float(v) != 0 for v in shape.get("scale").split()):
            bad = f"<mesh scale={shape.get('scale')!r}> has a zero component: the mesh would have no volume"
    else:
        bad = next((f"<{shape.tag} {a}={shape.get(a)!r}> must be a number"
                    for a in _GEOMETRY[shape.tag] if not _number(shape.get(a))), None)
        bad = bad or next((f"<{shape.tag} {a}={shape.get(a)!r}> must be positive" for a in _GEOMETRY[shape.tag]
                           if positive and not float(shape.get(a)) > 0), None)
        bad = bad or next((p for p in (_reach(shape, a, [shape.get(a)]) for a in _GEOMETRY[shape.tag])
                           if positive and p), None)
    if bad:
        return bad
    material = el.find("material")
    if el.tag == "visual" and material is not None and material.get("name") is None:
        return "<material> needs the attribute 'name'"
    return _origin_problem(el, reach=positive)


def _inertial_problem(el: ET.Element) -> str | None:
    mass, inertia = el.find("mass"), el.find("inertia")
    if mass is None or not _number(mass.get("value", "")):
        return "needs <mass value=...> with a finite number"
    if inertia is None:
        return "needs an <inertia> element"
    missing = [a for a in _INERTIA if not _number(inertia.get(a, ""))]
    if missing:
        return f"<inertia> needs finite numbers for {', '.join(missing)}"
    if float(mass.get("value")) < 0:            # 0 is a massless (dummy) link
        return f"<mass value={mass.get('value')!r}> is negative"
    diag = [float(inertia.get(a)) for a in ("ixx", "iyy", "izz")]
    noise = 1e-12 + 1e-6 * sum(abs(v) for v in diag)     # exporters write -5e-20 for 0
    negative = [f"{a}={inertia.get(a)!r}" for a, v in zip(("ixx", "iyy", "izz"), diag) if v < -noise]
    if negative:
        return f"<inertia {' '.join(negative)}>: a moment of inertia cannot be negative"
    return _origin_problem(el)


def _joint_problem(el: ET.Element, links: set[str]) -> str | None:
    jtype = el.get("type")
    if jtype is None:
        return "has no type attribute"
    if jtype not in JOINT_TYPES:
        return f"type {jtype!r} is not a URDF joint type ({', '.join(JOINT_TYPES)})"
    for tag in ("parent", "child"):
        end = el.find(tag)
        if end is None or end.get("link") is None:
            return f"needs <{tag} link=...>"
        if end.get("link") not in links:
            return f"{tag} link {end.get('link')!r} is not a <link> of the file"
    if el.find("parent").get("link") == el.find("child").get("link"):
        return "its parent and child are the same link"
    if jtype in ("revolute", "prismatic") and el.find("limit") is None:
        return f"has no <limit>: a {jtype} joint needs <limit lower upper effort velocity>"
    for tag, attrs in _JOINT_PARTS.items():
        part = el.find(tag)
        if part is None:
            continue
        for attr, required in attrs.items():
            value = part.get(attr)
            if value is None:
                if required:
                    return f"<{tag}> needs the attribute {attr!r}"
            elif tag != "mimic" or attr != "joint":
                if not _number(value):
                    return f"<{tag} {attr}={value!r}> must be a finite number"
    axis = el.find("axis")
    bad = _origin_problem(el, reach=True) or _vector_problem(axis, "xyz")
    moves = el.get("type") in ("revolute", "continuous", "prismatic")   # a fixed joint's axis is ignored
    if not bad and moves and axis is not None and axis.get("xyz") is not None:
        xyz = [float(v) for v in axis.get("xyz").split()]
        square = sum(v * v for v in xyz)        # what the parser normalises by, in doubles
        if not any(xyz):
            bad = f"<axis xyz={axis.get('xyz')!r}> is zero: a joint axis needs a direction"
        elif not sys.float_info.min <= square < float("inf"):
            # its square overflows (the axis becomes 0) or underflows (it stays unnormalised)
            bad = (f"<axis xyz={axis.get('xyz')!r}> is too {'long' if square else 'short'} to normalise "
                   "in double precision: give the direction with components near 1")
    return bad


def _unique_name(urdf: Path, el: ET.Element, seen: set[str]) -> str:
    """``el``'s name attribute, added to ``seen``; a HandError if it has none or ``seen`` has it."""
    name = el.get("name")
    if not name:
        raise HandError(urdf, el.tag, f"a <{el.tag}> has no name attribute")
    if name in seen:
        raise HandError(urdf, f"{el.tag} {name}", "defined twice")
    seen.add(name)
    return name


# the most links a hand's URDF may have (the shipped Allegro and Utah-MIT URDFs have 21): the checks'
# and models' memory grows with about the square of the count (`cxopt check` of a 100-link chain
# 0.24 GB, 200 links 0.69 GB; 500 links ran out of 8 GB, 3000 raised MemoryError)
MAX_LINKS = 200


def check_urdf_xml(urdf: Path, robot: ET.Element, mesh_dirs: Sequence[str | Path] | None = None) -> None:
    """Raise :class:`HandError` naming ``urdf``, the element and the problem for what urdfdom
    would reject (or silently drop) in the parsed ``robot`` element: missing or duplicate names,
    unknown joint types, joints without parent/child or with links that do not exist, revolute
    and prismatic joints without ``<limit>``, malformed numbers, geometry and inertials, and link
    trees that are not one tree; and for what urdfdom takes but the solve cannot use: a zero
    or unnormalisable joint axis, a joint's or collision's origin or a collision size beyond
    ±100 m, a collision shape without volume (a size not positive, a mesh scale with a zero component), a negative
    mass or moment of inertia, a collision mesh file that is not a mesh (:func:`check_mesh_files`,
    looked up in ``mesh_dirs``)."""
    if robot.tag != "robot":
        raise HandError(urdf, "", f"the root element is <{robot.tag}>, not <robot>")
    if not robot.get("name"):
        raise HandError(urdf, "robot", "needs a name attribute")
    link_elements = robot.findall("link")
    if len(link_elements) > MAX_LINKS:
        raise HandError(urdf, "link", f"{len(link_elements)} links: cxopt takes hands of up to {MAX_LINKS} "
                                      "(its models' memory grows with about the square of the count)")
    links: set[str] = set()
    for el in link_elements:
        name = _unique_name(urdf, el, links)
        for part in el:
            problem = (_geometry_problem(part) if part.tag in ("collision", "visual") else
                       _inertial_problem(part) if part.tag == "inertial" else None)
            if problem:
                raise HandError(urdf, f"link {name}", f"<{part.tag}>: {problem}")
    joints: set[str] = set()
    parent: dict[str, str] = {}
    for el in robot.findall("joint"):
        name = _unique_name(urdf, el, joints)
        problem = _joint_problem(el, links)
        if problem:
            raise HandError(urdf, f"joint {name}", problem)
        child = el.find("child").get("link")
        if child in parent:
            raise HandError(urdf, f"joint {name}", f"child link {child!r} is already the child of joint {parent[child]}")
        parent[child] = name
    for el in robot.findall("joint"):
        mimic = el.find("mimic")
        if mimic is not None and mimic.get("joint") not in joints:
            raise HandError(urdf, f"joint {el.get('name')}", f"<mimic joint={mimic.get('joint')!r}> is not a <joint> of the file")
    roots = sorted(links - set(parent))
    if len(roots) != 1:
        raise HandError(urdf, "link", f"expected one root link (a link no joint has as child), found {roots or 'none'}")
    _check_reachable(urdf, robot, roots[0], links)
    check_mesh_files(urdf, robot, mesh_dirs)


def _check_reachable(urdf: Path, robot: ET.Element, root: str, links: set[str]) -> None:
    children: dict[str, list[str]] = {}
    for el in robot.findall("joint"):
        children.setdefault(el.find("parent").get("link"), []).append(el.find("child").get("link"))
    seen, todo = {root}, [root]
    while todo:
        for c in children.get(todo.pop(), []):
            if c not in seen:
                seen.add(c)
                todo.append(c)
    lost = sorted(links - seen)
    if lost:
        raise HandError(urdf, f"link {lost[0]}", f"not connected to the root link {root!r} (the joints "
                        f"between {', '.join(lost)} form a cycle)")


def mesh_link(robot: ET.Element, filename: str) -> str | None:
    """The first link whose ``<collision>`` or ``<visual>`` mesh is ``filename``, or None."""
    for link in robot.findall("link"):
        for mesh in link.iterfind("./*/geometry/mesh"):
            if mesh.get("filename") == filename:
                return link.get("name")
    return None


# what assimp (coal's mesh loader) reads, by file name ending (MuJoCo gets other formats as OBJ: cxopt.sim.meshfiles)
MESH_SUFFIXES = (".stl", ".obj", ".dae", ".ply", ".off", ".3ds", ".fbx", ".gltf", ".glb", ".x3d", ".3mf",
                 ".blend", ".x", ".ms3d", ".ac", ".ase", ".lwo", ".lws", ".b3d", ".irrmesh", ".md2", ".md3",
                 ".smd", ".q3o", ".xgl", ".zgl", ".ifc", ".ter", ".nff", ".raw", ".cob")


def mesh_candidates(urdf: Path, filename: str, mesh_dirs: Sequence[str | Path] | None = None) -> list[Path]:
    """Where a loader looks for the file ``filename`` of a ``<mesh>`` in ``urdf``, in order.
    Pinocchio's (``mesh_dirs``: its package folders): the path after ``package://``, or a relative
    path, in each folder. MuJoCo's (``mesh_dirs`` None, :func:`cxopt.sim.mjcf.urdf_for_mujoco`): a
    ``package://`` path in the URDF's folder, the folders above it and the installed packages'
    share folders, a relative path beside the URDF."""
    from .resources import cmeel_share_dirs

    name = filename.removeprefix("package://") if filename.startswith("package://") else filename.removeprefix("file://")
    if Path(name).is_absolute():
        return [Path(name)]
    if mesh_dirs is None:
        mesh_dirs = ([urdf.parent, *urdf.parents, *cmeel_share_dirs()] if filename.startswith("package://")
                     else [urdf.parent])
    return [Path(d) / name for d in mesh_dirs]


def mesh_file_problem(path: Path) -> str | None:
    """What makes the file ``path`` unreadable as a mesh (not a regular file, empty, an unknown
    format, an STL too short for its header or its triangles), or None."""
    if not path.is_file():
        return "is a directory, not a mesh file" if path.is_dir() else "is not a regular file"
    size = path.stat().st_size
    if size == 0:
        return "is empty"
    if path.suffix.lower() not in MESH_SUFFIXES:
        return (f"has an unknown mesh format {repr(path.suffix) if path.suffix else '(no suffix)'} "
                f"(give one of {', '.join(MESH_SUFFIXES)})")
    if path.suffix.lower() == ".stl":
        try:
            with path.open("rb") as f:
                head = f.read(84)
        except OSError as exc:
            return f"cannot be read ({exc.strerror or exc})"
        if head.lstrip().startswith(b"solid"):          # ASCII STL (or a binary one so headed)
            return None
        if len(head) < 84:
            return f"is not an STL mesh ({size} bytes: shorter than a binary STL's 84-byte header)"
        n = int.from_bytes(head[80:84], "little")
        if n == 0:
            return "is a binary STL without triangles"
        if size < 84 + 50 * n:
            return f"is not an STL mesh (a binary STL of {n} triangles needs {84 + 50 * n} bytes, it has {size})"
    return None


def check_mesh_files(urdf: Path, robot: ET.Element, mesh_dirs: Sequence[str | Path] | None = None) -> None:
    """A :class:`HandError` naming the link if a collision ``<mesh>`` file, where it is found
    (:func:`mesh_candidates`), is not a mesh file (:func:`mesh_file_problem`): Pinocchio's
    mesh loader (assimp) and MuJoCo print pages about it. A mesh found nowhere is left to the
    loader, which names the folders it searched."""
    for link in robot.findall("link"):
        for mesh in link.iterfind("./collision/geometry/mesh"):
            filename = mesh.get("filename")
            found = next((p for p in mesh_candidates(urdf, filename, mesh_dirs) if p.exists()), None)
            problem = found and mesh_file_problem(found)
            if problem:
                raise HandError(urdf, f"link {link.get('name')}", f"<collision> mesh file {filename!r} "
                                f"({found}) {problem}")


_URDFDOM_LINE = re.compile(r"^Error:\s+(.*)$")


_FD2_LOCK = threading.Lock()


@contextlib.contextmanager
def urdfdom_quiet(urdf: Path):
    """Capture the C-level stderr (file descriptor 2) while Pinocchio reads ``urdf``.

    urdfdom's ``Error:`` lines become one :class:`HandError` naming the file (also when the
    load succeeded: then urdfdom dropped an element); any other captured text is written back
    to stderr unchanged. fd 2 is the process's, so only the main thread captures, one load at a
    time (a lock); in another thread, or without a usable fd 2 (some embedders), the load runs
    uncaptured (the XML check has already named what urdfdom would reject)."""
    if threading.current_thread() is not threading.main_thread() or not _FD2_LOCK.acquire(blocking=False):
        yield
        return
    try:
        try:
            saved = os.dup(2)
        except OSError:
            yield
            return
        try:
            capture = tempfile.TemporaryFile()
        except OSError:
            os.close(saved)
            yield
            return
        with capture:
            if sys.stderr is not None:
                sys.stderr.flush()
            os.dup2(capture.fileno(), 2)
            failure: BaseException | None = None
            try:
                yield
            except BaseException as exc:         # re-raised below, after fd 2 is back
                failure = exc
            finally:
                if sys.stderr is not None:
                    sys.stderr.flush()
                os.dup2(saved, 2)
                os.close(saved)
            capture.seek(0)
            text = capture.read().decode(errors="replace")
    finally:
        _FD2_LOCK.release()
    errors = [m.group(1).strip() for line in text.splitlines() if (m := _URDFDOM_LINE.match(line))]
    rest = [line for line in text.splitlines()
            if not _URDFDOM_LINE.match(line) and not line.strip().startswith("at line ")]
    if rest and sys.stderr is not None:
        sys.stderr.write("\n".join(rest) + "\n")
    if errors:
        raise HandError(urdf, "", f"urdfdom rejects it: {'; '.join(dict.fromkeys(errors))}") from None
    if failure is not None:
        raise failure
