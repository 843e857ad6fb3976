"""URDF generator for hands made of serial fingers, and the shipped generated hands.

Conventions (other modules rely on them):

* Root link ``palm``. Palm frame: +z is the direction the (non-thumb) fingers extend, +x is the
  palm normal (the palmar side: fingers flex toward +x), +y = z × x.
* A finger has its own base frame (``FingerDesign.base_xyz``/``base_rpy`` in the palm frame):
  local +z along the straight finger, local +x its palmar side, local +y = z × x.
* Joint ``<finger>_<suffix>`` per :class:`JointDesign`. A ``roll`` joint turns about the local +z
  (along the finger); a ``pitch`` joint about the local +y, so that a POSITIVE angle curls the
  finger toward its palmar side (+x). Every joint's child link extends ``length`` along its +z;
  the next joint sits at its end.
* Links: a roll joint's child is ``<finger>_roll_link`` (no geometry when its length is 0), a
  pitch joint's child ``<finger>_<suffix>`` (``proximal``, ``medial``, ``distal``), and a fixed
  ``<finger>_tip`` frame link at the end of the last link (the centre of the distal's end cap:
  the finger's surface lies ``radius`` beyond it).
* Collision geometry: a phalanx is a capsule (segment from its joint to the next joint, radius
  ``FingerDesign.radius``). URDF has no capsule tag and Pinocchio 4.1's URDF parser (urdfdom)
  rejects ``<capsule>`` — and then silently drops every collision element of that link — so a
  capsule is written as a ``<cylinder>`` plus a ``<sphere>`` at each end (exact union, exact coal
  distances; :func:`cxopt.hand.spheres.merge_capsules` turns the triple back into one
  ``coal.Capsule``). The palm is a union of boxes.
* Every link has an inertial (uniform density :data:`DENSITY`; tiny ones for massless frames), so
  physics engines accept the URDF.

Run ``python -m cxopt.hand.generator`` to regenerate the shipped URDFs and specs
(``data/utah_mit``, ``data/parametric_3x3``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, Sequence

import numpy as np

from ..cli.parser import OneLineParser

DATA = Path(__file__).parent / "data"
DENSITY = 1500.0  # kg/m³: plastic/aluminium-and-tendon average (estimate) for every link
_TINY_MASS = 1e-3  # kg, for the massless roll and tip frame links
_TINY_INERTIA = 1e-8  # kg m²


# ---------------------------------------------------------------------------- design dataclasses
@dataclass(frozen=True)
class JointDesign:
    """One revolute joint of a finger.

    Attributes:
        suffix: joint name is ``<finger>_<suffix>`` (``roll``, ``proximal``, ``medial``, ``distal``).
        type: ``"roll"`` (about the local z, along the finger) or ``"pitch"`` (flexion about the
            local y; positive curls toward the palmar +x side).
        lower, upper: limits [rad].
        length: length [m] of the joint's child link along its z (0 for a roll joint that shares
            its position with the next joint).
    """

    suffix: str
    type: Literal["roll", "pitch"]
    lower: float
    upper: float
    length: float = 0.0

    def link_name(self, finger: str) -> str:
        return f"{finger}_{self.suffix}_link" if self.type == "roll" else f"{finger}_{self.suffix}"


@dataclass(frozen=True)
class FingerDesign:
    """A serial finger: base pose in the palm frame, joints palm side first, phalanx radius.

    Attributes:
        name: finger name (prefix of its joints and links).
        base_xyz: base position [m] in the palm frame, shape=(3,).
        base_rpy: base rotation (URDF roll-pitch-yaw) [rad] of the finger frame in the palm frame.
        joints: the finger's joints, palm side first (their ``length`` are the link lengths).
        radius: phalanx capsule radius [m].
    """

    name: str
    base_xyz: tuple[float, float, float]
    base_rpy: tuple[float, float, float]
    joints: tuple[JointDesign, ...]
    radius: float

    @property
    def link_lengths(self) -> list[float]:
        """Link lengths [m], one per joint."""
        return [j.length for j in self.joints]

    @property
    def links(self) -> list[str]:
        """The finger's links, palm to tip (tip frame link included)."""
        return [j.link_name(self.name) for j in self.joints] + [f"{self.name}_tip"]

    @property
    def joint_names(self) -> list[str]:
        return [f"{self.name}_{j.suffix}" for j in self.joints]

    @property
    def phalanges(self) -> list[str]:
        """Links carrying collision geometry (length > 0)."""
        return [j.link_name(self.name) for j in self.joints if j.length > 0]


@dataclass(frozen=True)
class BoxDesign:
    """A palm box: full size [m], centre position [m] and rpy [rad] in the palm frame."""

    size: tuple[float, float, float]
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class HandDesign:
    """A hand: a palm made of boxes (root link ``palm``) and serial fingers attached to it."""

    name: str
    palm: tuple[BoxDesign, ...]
    fingers: tuple[FingerDesign, ...]
    description: str = ""
    frozen_deg: dict[str, float] = field(default_factory=dict)

    @property
    def contact_links(self) -> list[str]:
        """Links allowed to touch a payload: the palm and every phalanx."""
        return ["palm", *(lk for f in self.fingers for lk in f.phalanges)]


# ---------------------------------------------------------------------------- the shipped hands
def box_from_bounds(lo_mm: Sequence[float], hi_mm: Sequence[float]) -> BoxDesign:
    """An axis-aligned palm box from its corners [mm] in the palm frame."""
    lo, hi = np.asarray(lo_mm, float) * 1e-3, np.asarray(hi_mm, float) * 1e-3
    return BoxDesign(tuple(map(float, hi - lo)), tuple(map(float, (hi + lo) / 2)))


def _finger(name, xyz_m, rpy, lengths_m, radius_m, roll_deg=(-60.0, 60.0), pitch_deg=(0.0, 90.0),
            roll=True) -> FingerDesign:
    k = len(lengths_m)
    suffixes = (["proximal"] if k == 1 else ["proximal", "distal"] if k == 2 else
                ["proximal"] + (["medial"] if k == 3 else [f"medial{i}" for i in range(1, k - 1)]) + ["distal"])
    joints = [JointDesign("roll", "roll", math.radians(roll_deg[0]), math.radians(roll_deg[1]), 0.0)] if roll else []
    joints += [JointDesign(s, "pitch", math.radians(pitch_deg[0]), math.radians(pitch_deg[1]), float(L))
               for s, L in zip(suffixes, lengths_m)]
    return FingerDesign(name, tuple(map(float, xyz_m)), tuple(map(float, rpy)), tuple(joints), float(radius_m))


def _palm_with_bracket(y_lo: float, y_hi: float, thumb_xyz: Sequence[float] | None, radius: float,
                       depth: float = 0.080, half_thickness: float = 0.008, bracket_half_width: float = 0.010,
                       bracket_thickness: float = 0.016) -> tuple[BoxDesign, ...]:
    """Palm plate below the finger row, plus an L bracket (bottom beam and post) up to the thumb base.

    All in metres. The plate spans y in [y_lo, y_hi], x in ±half_thickness, z in
    [-depth, -(radius + 3 mm)] (3 mm clear of every proximal cap, whatever the joint angles).
    The beam runs along +x at the plate's bottom, the post up to 3 mm below the thumb's proximal
    cap; both bracket_half_width in y about the thumb, bracket_thickness thick. (Thin boxes
    keep the sphere sets small: a box costs about one sphere per cm of edge at 2 mm.)
    """
    top = -(radius + 0.003)
    mm = 1e3
    boxes = [box_from_bounds((-half_thickness * mm, y_lo * mm, -depth * mm),
                             (half_thickness * mm, y_hi * mm, top * mm))]
    if thumb_xyz is not None:
        xt, yt, zt = thumb_xyz
        w, b = bracket_half_width, bracket_thickness
        boxes.append(box_from_bounds((half_thickness * mm, (yt - w) * mm, -depth * mm),
                                     ((xt + b / 2) * mm, (yt + w) * mm, (-depth + b) * mm)))
        boxes.append(box_from_bounds(((xt - b / 2) * mm, (yt - w) * mm, (-depth + b) * mm),
                                     ((xt + b / 2) * mm, (yt + w) * mm, (zt + top) * mm)))
    return tuple(boxes)


# Utah-MIT hand dimensions [m]. No public source gives the exact link lengths; these are
# documented ESTIMATES (see data/utah_mit/README.md): Jacobsen et al. 1986 describe an
# anthropomorphic, roughly human-finger-sized hand with 4 identical 4-DOF fingers; the values
# are rounded adult index-finger segment lengths (joint-to-joint, anthropometry such as
# Buryanov & Kotiuk 2010), the distal one including the fingertip pad.
UTAH_MIT = dict(
    proximal=0.045,       # estimate (human proximal phalanx ~40-46 mm)
    medial=0.028,         # estimate (human middle phalanx ~22-28 mm)
    distal=0.025,         # estimate (distal phalanx + pad)
    radius=0.009,         # estimate: 18 mm thick fingers
    spacing=0.025,        # estimate: finger pitch ~ human knuckle spacing
    thumb_x=0.100,        # chosen: thumb axis 100 mm in front of the index axis (see utah_mit_hand)
    thumb_z=0.0,          # chosen: thumb base at the height of the finger bases
)


def utah_mit_hand(proximal: float = UTAH_MIT["proximal"], medial: float = UTAH_MIT["medial"],
                  distal: float = UTAH_MIT["distal"], radius: float = UTAH_MIT["radius"],
                  spacing: float = UTAH_MIT["spacing"], thumb_x: float = UTAH_MIT["thumb_x"],
                  thumb_z: float = UTAH_MIT["thumb_z"]) -> HandDesign:
    """The paper's simulated Utah-MIT hand: 4 identical fingers ``thumb``, ``index``, ``middle``,
    ``ring``, each roll [-60°, 60°] + proximal/medial/distal pitch [0°, 90°]. Lengths in metres.

    Layout (palm frame): index base at the origin, middle and ring at y = -spacing, -2 spacing,
    all pointing +z and flexing toward +x. The thumb is opposed: base at (thumb_x, 0, thumb_z)
    on an L bracket of the palm, pointing +z and flexing toward -x (base rpy (0, 0, π)), so the
    paper's payload position [50, 0, 50] mm lies midway between thumb and index. Straight, both
    fingers are 50 mm from the payload centre (a sphere of radius ≤ 40 mm minus the phalanx
    radius is untouched); flexing brings their palmar side into contact first, and past the ball
    their dorsal (fingernail) side. Positive thumb roll turns its flexion plane about +z; at
    roll -13° the thumb curls toward +y of the index plane, still within reach of the index, so
    thumb–index collisions happen among contact configurations.

    Estimates, not published values: see ``UTAH_MIT`` and ``data/utah_mit/README.md``.
    """
    lengths = (proximal, medial, distal)
    fingers = (
        _finger("thumb", (thumb_x, 0.0, thumb_z), (0.0, 0.0, math.pi), lengths, radius),
        _finger("index", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), lengths, radius),
        _finger("middle", (0.0, -spacing, 0.0), (0.0, 0.0, 0.0), lengths, radius),
        _finger("ring", (0.0, -2 * spacing, 0.0), (0.0, 0.0, 0.0), lengths, radius),
    )
    palm = _palm_with_bracket(-2 * spacing - 0.015, 0.015, (thumb_x, 0.0, thumb_z), radius)
    return HandDesign("utah_mit", palm, fingers,
                      description="Simulated Utah-MIT hand (generated, estimated dimensions): "
                                  "4 identical fingers x 4 joints (roll + 3 pitch), capsule phalanges")


def parametric_hand(n_fingers: int, n_joints: int, *, finger_length: float = 0.098, ratio: float = 0.8,
                    radius: float = 0.009, spacing: float = 0.025, thumb_x: float = 0.100,
                    roll_deg: tuple[float, float] = (-60.0, 60.0),
                    pitch_deg: tuple[float, float] = (0.0, 90.0)) -> HandDesign:
    """A hand for scaling studies: ``n_fingers`` identical fingers of ``n_joints`` joints.

    Fingers ``f0`` ... ``f{n-1}``: ``f1``... in a row at y = 0, -spacing, ... (pointing +z,
    flexing +x, like the Utah-MIT fingers); ``f0`` is an opposed thumb-like finger at
    (thumb_x, y of the row's centre, 0) flexing toward -x (for ``n_fingers == 1`` the only finger
    is a row finger at the origin). Joints: a roll first, the rest pitch (``n_joints == 1``: one
    pitch joint, no roll); pitch link lengths decrease geometrically by ``ratio`` and sum to
    ``finger_length`` [m], so every size reaches the same workspace. Lengths in metres.
    """
    if n_fingers < 1 or n_joints < 1:
        raise ValueError("parametric_hand needs n_fingers >= 1 and n_joints >= 1")
    n_pitch = max(n_joints - 1, 1)
    w = np.array([ratio ** i for i in range(n_pitch)])
    lengths = finger_length * w / w.sum()
    roll = n_joints >= 2
    n_row = n_fingers - 1 if n_fingers >= 2 else 1
    ys = [-spacing * i for i in range(n_row)]
    fingers = []
    thumb_xyz = None
    if n_fingers >= 2:
        thumb_xyz = (thumb_x, float(np.mean(ys)), 0.0)
        fingers.append(_finger("f0", thumb_xyz, (0.0, 0.0, math.pi), lengths, radius, roll_deg, pitch_deg, roll))
    first = 1 if n_fingers >= 2 else 0
    for i, y in enumerate(ys):
        fingers.append(_finger(f"f{first + i}", (0.0, y, 0.0), (0.0, 0.0, 0.0), lengths, radius,
                               roll_deg, pitch_deg, roll))
    palm = _palm_with_bracket(min(ys) - 0.015, 0.015, thumb_xyz, radius)
    return HandDesign(f"parametric_{n_fingers}x{n_joints}", palm, tuple(fingers),
                      description=f"Parametric hand (generated): {n_fingers} fingers x {n_joints} joints")


# ---------------------------------------------------------------------------- URDF writing
def _f(v: float) -> str:
    s = f"{v:.15g}"
    return "0" if s in ("-0", "0") else s


def _vec(v) -> str:
    return " ".join(_f(float(x)) for x in v)


def _rpy_matrix(rpy) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def capsule_inertia(radius: float, length: float, density: float = DENSITY) -> tuple[float, np.ndarray]:
    """Mass [kg] and inertia [kg m²] shape=(3, 3) about the centre of a z capsule (segment ``length``)."""
    r, L = radius, length
    mc = density * math.pi * r * r * L
    mh = density * 4.0 / 3.0 * math.pi * r ** 3
    ixx = mc * (L * L / 12 + r * r / 4) + mh * (2 * r * r / 5 + L * L / 4 + 3 * L * r / 8)
    izz = mc * r * r / 2 + mh * 2 * r * r / 5
    return mc + mh, np.diag([ixx, ixx, izz])


def boxes_inertia(boxes: Sequence[BoxDesign], density: float = DENSITY) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass [kg], centre of mass [m] shape=(3,) and inertia about it [kg m²] shape=(3, 3) of a box union
    (overlaps counted twice: the boxes are meant to touch, not overlap)."""
    masses, coms, inertias = [], [], []
    for b in boxes:
        sx, sy, sz = b.size
        m = density * sx * sy * sz
        i_local = m / 12 * np.diag([sy * sy + sz * sz, sx * sx + sz * sz, sx * sx + sy * sy])
        R = _rpy_matrix(b.rpy)
        masses.append(m)
        coms.append(np.asarray(b.xyz, float))
        inertias.append(R @ i_local @ R.T)
    M = sum(masses)
    com = sum(m * c for m, c in zip(masses, coms)) / M
    inertia = np.zeros((3, 3))
    for m, c, i in zip(masses, coms, inertias):
        d = c - com
        inertia += i + m * (d @ d * np.eye(3) - np.outer(d, d))
    return M, com, inertia


def _inertial(mass: float, com, inertia: np.ndarray, indent: str = "    ") -> str:
    i = inertia
    return (f"{indent}<inertial>\n"
            f"{indent}  <origin xyz=\"{_vec(com)}\" rpy=\"0 0 0\"/>\n"
            f"{indent}  <mass value=\"{_f(mass)}\"/>\n"
            f"{indent}  <inertia ixx=\"{_f(i[0, 0])}\" ixy=\"{_f(i[0, 1])}\" ixz=\"{_f(i[0, 2])}\" "
            f"iyy=\"{_f(i[1, 1])}\" iyz=\"{_f(i[1, 2])}\" izz=\"{_f(i[2, 2])}\"/>\n"
            f"{indent}</inertial>\n")


def _tiny_link(name: str) -> str:
    return (f"  <link name=\"{name}\">\n"
            + _inertial(_TINY_MASS, (0, 0, 0), _TINY_INERTIA * np.eye(3))
            + "  </link>\n")


def _capsule_elements(radius: float, length: float) -> str:
    """A z capsule from the link origin to (0, 0, length): cylinder + 2 end spheres, as both
    collision and visual elements."""
    parts = [(f"<cylinder radius=\"{_f(radius)}\" length=\"{_f(length)}\"/>", (0, 0, length / 2)),
             (f"<sphere radius=\"{_f(radius)}\"/>", (0, 0, 0)),
             (f"<sphere radius=\"{_f(radius)}\"/>", (0, 0, length))]
    out = []
    for tag in ("collision", "visual"):
        for geom, xyz in parts:
            out.append(f"    <{tag}>\n      <origin xyz=\"{_vec(xyz)}\" rpy=\"0 0 0\"/>\n"
                       f"      <geometry>{geom}</geometry>\n"
                       + ("      <material name=\"phalanx\"/>\n" if tag == "visual" else "")
                       + f"    </{tag}>\n")
    return "".join(out)


def to_urdf(design: HandDesign) -> str:
    """The URDF text of a hand design (conventions: module docstring)."""
    out = [f"<?xml version=\"1.0\"?>\n<!-- Generated by cxopt.hand.generator: {design.description} -->\n"
           f"<!-- Phalanges are capsules written as cylinder + 2 spheres (URDF has no capsule). -->\n"
           f"<robot name=\"{design.name}\">\n"
           "  <material name=\"palm\"><color rgba=\"0.6 0.6 0.65 1\"/></material>\n"
           "  <material name=\"phalanx\"><color rgba=\"0.85 0.75 0.6 1\"/></material>\n"]
    m, com, inertia = boxes_inertia(design.palm)
    palm = ["  <link name=\"palm\">\n", _inertial(m, com, inertia)]
    for tag in ("collision", "visual"):
        for b in design.palm:
            palm.append(f"    <{tag}>\n      <origin xyz=\"{_vec(b.xyz)}\" rpy=\"{_vec(b.rpy)}\"/>\n"
                        f"      <geometry><box size=\"{_vec(b.size)}\"/></geometry>\n"
                        + ("      <material name=\"palm\"/>\n" if tag == "visual" else "")
                        + f"    </{tag}>\n")
    palm.append("  </link>\n")
    out += palm
    for f in design.fingers:
        parent, xyz, rpy = "palm", f.base_xyz, f.base_rpy
        for j in f.joints:
            link = j.link_name(f.name)
            axis = "0 0 1" if j.type == "roll" else "0 1 0"
            out.append(f"  <joint name=\"{f.name}_{j.suffix}\" type=\"revolute\">\n"
                       f"    <parent link=\"{parent}\"/>\n    <child link=\"{link}\"/>\n"
                       f"    <origin xyz=\"{_vec(xyz)}\" rpy=\"{_vec(rpy)}\"/>\n"
                       f"    <axis xyz=\"{axis}\"/>\n"
                       f"    <limit lower=\"{_f(j.lower)}\" upper=\"{_f(j.upper)}\" effort=\"5\" velocity=\"3\"/>\n"
                       "  </joint>\n")
            if j.length > 0:
                mass, inertia = capsule_inertia(f.radius, j.length)
                out.append(f"  <link name=\"{link}\">\n" + _inertial(mass, (0, 0, j.length / 2), inertia)
                           + _capsule_elements(f.radius, j.length) + "  </link>\n")
            else:
                out.append(_tiny_link(link))
            parent, xyz, rpy = link, (0.0, 0.0, j.length), (0.0, 0.0, 0.0)
        out.append(f"  <joint name=\"{f.name}_tip_joint\" type=\"fixed\">\n"
                   f"    <parent link=\"{parent}\"/>\n    <child link=\"{f.name}_tip\"/>\n"
                   f"    <origin xyz=\"{_vec(xyz)}\" rpy=\"0 0 0\"/>\n  </joint>\n")
        out.append(_tiny_link(f"{f.name}_tip"))
    out.append("</robot>\n")
    return "".join(out)


def _toml_str(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _toml_list(items: Sequence[str]) -> str:
    return "[" + ", ".join(_toml_str(s) for s in items) + "]"


def to_spec_toml(design: HandDesign, urdf_name: str) -> str:
    """The hand spec TOML (see :mod:`cxopt.hand.spec`) of a design whose URDF is ``urdf_name``."""
    lines = [f"# Generated by cxopt.hand.generator ({design.name}); regenerate with python -m cxopt.hand.generator",
             f"name = {_toml_str(design.name)}",
             f"description = {_toml_str(design.description)}",
             f"urdf = {_toml_str(urdf_name)}",
             'root = "palm"',
             "# links allowed to touch the payload (phalanges and palm)",
             f"contact_links = {_toml_list(design.contact_links)}",
             "# joint name -> value [deg]",
             "frozen = {" + ", ".join(f"{k} = {_f(v)}" for k, v in design.frozen_deg.items()) + "}",
             "",
             "[fingers]  # finger -> its links, palm to tip"]
    lines += [f"{f.name} = {_toml_list(f.links)}" for f in design.fingers]
    return "\n".join(lines) + "\n"


def write_hand(design: HandDesign, directory: str | Path) -> Path:
    """Write ``<name>.urdf`` and the spec ``<name>.toml`` into ``directory`` (created); returns the
    spec path. Files are only rewritten when their content changes."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    urdf = directory / f"{design.name}.urdf"
    spec = directory / f"{design.name}.toml"
    for path, text in ((urdf, to_urdf(design)), (spec, to_spec_toml(design, urdf.name))):
        if not path.is_file() or path.read_text() != text:
            tmp = path.with_suffix(path.suffix + ".tmp")
            tmp.write_text(text)
            tmp.replace(path)
    return spec


def shipped_designs() -> list[HandDesign]:
    """The generated hands shipped under ``cxopt/hand/data``."""
    return [utah_mit_hand(), parametric_hand(3, 3)]


def main(argv: Sequence[str] | None = None) -> int:
    parser = OneLineParser(prog="python -m cxopt.hand.generator",
                                     description="Regenerate the shipped generated hand URDFs and specs.")
    parser.add_argument("--out", type=Path, default=DATA, help="data folder (default: the package's)")
    args = parser.parse_args(argv)
    for design in shipped_designs():
        print(write_hand(design, args.out / design.name))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
