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
from pathlib import Path

from ..errors import HandError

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


def _vector_problem(el: ET.Element | None, attr: str, n: int = 3) -> str | None:
    if el is None or el.get(attr) is None:
        return None
    parts = el.get(attr).split()
    if len(parts) != n or not all(_number(p) for p in parts):
        return f"<{el.tag} {attr}={el.get(attr)!r}> must be {n} numbers"
    return None


def _origin_problem(el: ET.Element) -> str | None:
    origin = el.find("origin")
    return _vector_problem(origin, "xyz") or _vector_problem(origin, "rpy")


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
    if shape.tag == "box":
        bad = _vector_problem(shape, "size")
    elif shape.tag == "mesh":
        bad = _vector_problem(shape, "scale")
    else:
        bad = next((f"<{shape.tag} {a}={shape.get(a)!r}> must be a number"
                    for a in _GEOMETRY[shape.tag] if not _number(shape.get(a))), None)
    if bad:
        return bad
    material = el.find("material")
    if el.tag == "visual" and material is not None and material.get("name") is None:
        return "<material> needs the attribute 'name'"
    return _origin_problem(el)


def _inertial_problem(el: ET.Element) -> str | None:
    mass, inertia = el.find("mass"), el.find("inertia")
    if mass is None or not _number(mass.get("value", "")):
        return "needs <mass value=...> with a finite number"
    if inertia is None:
        return "needs an <inertia> element"
    missing = [a for a in _INERTIA if not _number(inertia.get(a, ""))]
    if missing:
        return f"<inertia> needs finite numbers for {', '.join(missing)}"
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
    return _origin_problem(el) or _vector_problem(el.find("axis"), "xyz")


def _unique_name(urdf: Path, el: ET.Element, seen: set[str]) -> str:
    """``el``'s name attribute, added to ``seen``; a HandError if it has none or ``seen`` has it."""
    name = el.get("name")
    if not name:
        raise HandError(urdf, el.tag, f"a <{el.tag}> has no name attribute")
    if name in seen:
        raise HandError(urdf, f"{el.tag} {name}", "defined twice")
    seen.add(name)
    return name


def check_urdf_xml(urdf: Path, robot: ET.Element) -> None:
    """Raise :class:`HandError` naming ``urdf``, the element and the problem for what urdfdom
    would reject (or silently drop) in the parsed ``robot`` element: missing or duplicate names,
    unknown joint types, joints without parent/child or with links that do not exist, revolute
    and prismatic joints without ``<limit>``, malformed numbers, geometry and inertials, and link
    trees that are not one tree."""
    if robot.tag != "robot":
        raise HandError(urdf, "", f"the root element is <{robot.tag}>, not <robot>")
    if not robot.get("name"):
        raise HandError(urdf, "robot", "needs a name attribute")
    links: set[str] = set()
    for el in robot.findall("link"):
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
