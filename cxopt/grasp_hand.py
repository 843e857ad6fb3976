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

from pathlib import Path

from .errors import HandError, ResultFileError
from .grasp import Grasp
from .hand.model import JOINT_TYPES, read_urdf_tree

# [rad or m]: far above what a solver's bounds and a JSON round trip leave (Ipopt honours the
# bounds of a converged point exactly; floats print to 17 digits), far below any physical
# effect (1e-6 rad is 0.06 millidegree), so only a grasp that is really out of range fails
JOINT_LIMIT_TOL = 1e-6


def check_grasp_hand(grasp: Grasp, source=None, where: str = "") -> None:
    """ResultFileError (``source``, ``where`` + key) if ``grasp.frame`` is set and is not the
    root link of ``grasp.hand_urdf``, a joint of the grasp is outside its URDF limits by more
    than :data:`JOINT_LIMIT_TOL`, or a contact names a link the URDF does not have. Joints the URDF does not limit (or does not have: the
    callers check names) are not checked here."""
    urdf = Path(grasp.hand_urdf)
    if not urdf.is_file():
        raise ResultFileError(source, f"{where}hand_urdf", f"URDF not found: {urdf}")
    tree = read_urdf_tree(urdf)
    other = next((j for j, t in tree.joint_type.items() if t not in ("revolute", "prismatic", "fixed")), None)
    if other is not None:          # what HandModel refuses too (the hold test's servos need a range)
        raise HandError(urdf, f"joint {other}", f"a {tree.joint_type[other]} joint: {JOINT_TYPES}")
    if grasp.frame and grasp.frame != tree.root:
        raise ResultFileError(source, f"{where}frame", f"{grasp.frame!r} is not the root link {tree.root!r} of {urdf}")
    for name, value in grasp.joints.items():
        if name not in tree.limits:
            continue
        lo, hi = tree.limits[name]
        if not lo - JOINT_LIMIT_TOL <= value <= hi + JOINT_LIMIT_TOL:
            unit = "m" if tree.joint_type.get(name) == "prismatic" else "rad"
            raise ResultFileError(source, f"{where}joints.{name}",
                                  f"{value:g} {unit} is outside the URDF limits [{lo:g}, {hi:g}] {unit}")
    links = {tree.root, *tree.parent}
    for i, c in enumerate(grasp.contacts):
        if c.link not in links:
            raise ResultFileError(source, f"{where}contacts[{i}].link", f"no link {c.link!r} in {urdf}")
