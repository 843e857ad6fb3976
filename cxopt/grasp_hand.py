"""A grasp checked against its hand's URDF: what the grasp file alone cannot tell.

:func:`cxopt.grasp.read_grasps` checks a file's own content; :func:`check_grasp_hand` what
needs the URDF, read as written (:func:`cxopt.hand.model.read_urdf_tree`, no Pinocchio model):
the grasp's ``frame`` is the URDF's root link (every pose and point of the file is in that
frame), every joint of the grasp is within its URDF ``<limit>`` to :data:`JOINT_LIMIT_TOL`,
and every contact's ``link`` is a link of the URDF. The hold test (:mod:`cxopt.sim.mjcf`) runs
it where it loads the hand; ``cxopt validate`` runs it on every grasp before the first
simulation, ``cxopt show`` on every grasp it draws.
"""

from __future__ import annotations

import hashlib
from functools import lru_cache
from pathlib import Path

from .errors import HandError, ResultFileError
from .grasp import Grasp, is_number
from .hand.model import JOINT_TYPES, read_urdf_tree

# [rad or m]: far above what a solver's bounds and a JSON round trip leave (Ipopt honours the
# bounds of a converged point exactly; floats print to 17 digits), far below any physical
# effect (1e-6 rad is 0.06 millidegree), so only a grasp that is really out of range fails
JOINT_LIMIT_TOL = 1e-6


@lru_cache(maxsize=32)
def _sha256(path: str, mtime_ns: int, size: int) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def urdf_sha256(path) -> str:
    """SHA-256 (hex) of a URDF file's bytes: ``hand_urdf_sha256`` of the grasps made with it."""
    st = Path(path).stat()
    return _sha256(str(Path(path).resolve()), st.st_mtime_ns, st.st_size)


def urdf_differs(grasp: Grasp) -> bool:
    """The file's ``hand_urdf_sha256`` is set and is not that of the URDF at ``hand_urdf`` now
    (another version of the hand, or another hand's file under the same path)."""
    return bool(grasp.hand_urdf_sha256) and Path(grasp.hand_urdf).is_file() and \
        urdf_sha256(grasp.hand_urdf) != grasp.hand_urdf_sha256


def urdf_warning(grasps: list[Grasp], indices, source) -> str:
    """One line for the CLI when any of ``grasps[indices]`` was made with another URDF than the
    one at its ``hand_urdf`` ("" when none): the replay uses the file at that path."""
    bad = [i for i in indices if urdf_differs(grasps[i])]
    if not bad:
        return ""
    if len(grasps) == 1:
        which = "its grasp was"
    elif len(bad) == 1:
        which = f"grasp {bad[0]} was"
    else:
        which = f"{len(bad)} of its grasps (first: grasp {bad[0]}) were"
    return (f"{source}: hand_urdf_sha256: {which} made with another URDF than the one now at "
            f"{grasps[bad[0]].hand_urdf} (a different SHA-256); that file is used")


def check_grasp_hand(grasp: Grasp, source=None, where: str = "", poses: tuple[str, ...] = ()) -> None:
    """ResultFileError (``source``, ``where`` + key) if ``grasp.frame`` is set and is not the
    root link of ``grasp.hand_urdf``, a joint of the grasp is outside its URDF limits by more
    than :data:`JOINT_LIMIT_TOL`, or a contact names a link the URDF does not have; with
    ``poses`` (of :data:`cxopt.grasp.POSES` but ``"grasp"``: those a replay uses), a joint of
    the file's ``<pose>.joints`` outside its limits too (key ``<pose>.joints.<name>``). Joints
    the URDF does not limit (or does not have: the callers check names) are not checked here."""
    urdf = Path(grasp.hand_urdf)
    if not urdf.is_file():
        raise ResultFileError(source, f"{where}hand_urdf", f"URDF not found: {urdf}")
    tree = read_urdf_tree(urdf)
    other = next((j for j, t in tree.joint_type.items() if t not in ("revolute", "prismatic", "fixed")), None)
    if other is not None:          # what HandModel refuses too (the hold test's servos need a range)
        raise HandError(urdf, f"joint {other}", f"a {tree.joint_type[other]} joint: {JOINT_TYPES}")
    if grasp.frame and grasp.frame != tree.root:
        raise ResultFileError(source, f"{where}frame", f"{grasp.frame!r} is not the root link {tree.root!r} of {urdf}")
    _check_limits(grasp.joints, tree, source, f"{where}joints")
    for pose in poses:
        values = getattr(grasp, pose).get("joints")
        if isinstance(values, dict):
            _check_limits(values, tree, source, f"{where}{pose}.joints")
    links = {tree.root, *tree.parent}
    for i, c in enumerate(grasp.contacts):
        if c.link not in links:
            raise ResultFileError(source, f"{where}contacts[{i}].link", f"no link {c.link!r} in {urdf}")


def _check_limits(joints: dict, tree, source, key: str) -> None:
    """ResultFileError (``source``, ``key.<name>``) for the first of ``joints`` (name -> value
    [rad or m]) outside its URDF limits by more than :data:`JOINT_LIMIT_TOL` (joints without
    limits, and values that are no numbers, are the callers' to check)."""
    for name, value in joints.items():
        if name not in tree.limits or not is_number(value):
            continue
        lo, hi = tree.limits[name]
        if not lo - JOINT_LIMIT_TOL <= value <= hi + JOINT_LIMIT_TOL:
            unit = "m" if tree.joint_type.get(name) == "prismatic" else "rad"
            raise ResultFileError(source, f"{key}.{name}",
                                  f"{value:g} {unit} is outside the URDF limits [{lo:g}, {hi:g}] {unit}")
