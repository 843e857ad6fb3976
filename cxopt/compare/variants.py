"""The instances of the scaling study: CX-space dimension 2 … 22, written to a scratch folder.

*Utah-MIT*: the paper's sec. V set-up (ball of radius 30 mm at [5, 0, 5] cm, thumb roll at
-13°, the other joints at 0°), freeing more joints and then the ball's position; the 22-D step
is a box with its whole pose free (the paper's 22-D example, as ``utah_mit_box``).
*Parametric*: ``parametric_NxM`` hands (N fingers × M joints, :func:`cxopt.hand.generator.parametric_hand`)
around the same ball, then with its position, then a box with its pose free.
Two-finger steps use the paper's forces-only measure (``q1_forces``: two point contacts resist no
torque about their line, so full Q1 is 0 for them); three or more fingers use full ``q1``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

# roll before distal: each step adds an out-of-plane joint before the third parallel pitch joint
# (results/scaling.md was measured with this order; a planar three-joint finger is handled by the
# generic-rank d_s of cxopt.sets.singularity)
UTAH_PAIR = ["thumb_proximal", "index_proximal", "thumb_medial", "index_medial", "thumb_roll", "index_roll",
             "thumb_distal", "index_distal"]
UTAH_MIDDLE = ["middle_roll", "middle_proximal", "middle_medial", "middle_distal"]
BALL_BOUNDS = ([0.02, -0.04, 0.0], [0.08, 0.03, 0.09])     # [m], as utah_mit_sphere


@dataclass(frozen=True)
class Variant:
    """One step of the study: ``hand`` family, CX ``dim``, a short ``label`` and the TOML text."""

    hand: str
    dim: int
    label: str
    text: str

    @property
    def name(self) -> str:
        return f"scaling_{self.hand}_{self.dim:02d}d"

    def write(self, directory: Path) -> Path:
        directory.mkdir(parents=True, exist_ok=True)
        path = directory / f"{self.name}.toml"
        path.write_text(self.text)
        return path


def _toml(name: str, hand: str, free: list[str] | str, values: str, payload: str, measure: str) -> str:
    free_s = '"all"' if free == "all" else "[" + ", ".join(f'"{j}"' for j in free) + "]"
    return (f'name = "{name}"\nhand = "{hand}"\n\n[joints]\nfree = {free_s}\nvalues = {{ {values} }}\n\n'
            f"[[payloads]]\n{payload}\n[contact]\nfriction = 0.5\n\n[quality]\nmeasure = \"{measure}\"\n")


def _ball(center, free: bool) -> str:
    s = (f'name = "ball"\nshape = "sphere"\nradius = 0.03\nmass = 0.1\n'
         f"position = [{center[0]}, {center[1]}, {center[2]}]\n")
    if free:
        lo = [BALL_BOUNDS[0][0], center[1] - 0.035, BALL_BOUNDS[0][2]]
        hi = [BALL_BOUNDS[1][0], center[1] + 0.035, BALL_BOUNDS[1][2]]
        s += f'free = ["x", "y", "z"]\nposition_lower = {lo}\nposition_upper = {hi}\n'
    return s


def _box(center) -> str:
    lo = [BALL_BOUNDS[0][0], center[1] - 0.04, BALL_BOUNDS[0][2]]
    hi = [BALL_BOUNDS[1][0], center[1] + 0.04, BALL_BOUNDS[1][2]]
    return (f'name = "box"\nshape = "box"\nhalf_extents = [0.02, 0.025, 0.03]\nmass = 0.12\n'
            f"position = [{center[0]}, {center[1]}, {center[2]}]\n"
            f'free = ["x", "y", "z", "rotation"]\nposition_lower = {lo}\nposition_upper = {hi}\n')


def utah_variants() -> list[Variant]:
    c = (0.05, 0.0, 0.05)
    out = []
    for n in (2, 4, 6, 8):
        free = UTAH_PAIR[:n]
        out.append(Variant("utah_mit", n, f"thumb+index, {n} joints", _toml(
            f"scaling_utah_mit_{n:02d}d", "utah_mit", free, "thumb_roll = -13.0", _ball(c, False), "q1_forces")))
    out.append(Variant("utah_mit", 11, "thumb+index, 8 joints, ball xyz", _toml(
        "scaling_utah_mit_11d", "utah_mit", UTAH_PAIR, "thumb_roll = -13.0", _ball(c, True), "q1_forces")))
    out.append(Variant("utah_mit", 15, "thumb+index+middle, 12 joints, ball xyz", _toml(
        "scaling_utah_mit_15d", "utah_mit", UTAH_PAIR + UTAH_MIDDLE, "thumb_roll = -13.0", _ball(c, True), "q1")))
    out.append(Variant("utah_mit", 19, "all 16 joints, ball xyz", _toml(
        "scaling_utah_mit_19d", "utah_mit", "all", "thumb_roll = -13.0", _ball(c, True), "q1")))
    out.append(Variant("utah_mit", 22, "all 16 joints, box pose", _toml(
        "scaling_utah_mit_22d", "utah_mit", "all", "thumb_roll = -13.0", _box((0.05, -0.01, 0.05)), "q1")))
    return out


def parametric_variants() -> list[Variant]:
    out = []
    for nf, nj, pose in ((2, 1, None), (2, 2, None), (2, 3, None), (2, 4, None), (3, 4, None), (4, 4, None),
                         (4, 4, "ball"), (4, 4, "box")):
        y = -0.025 * (nf - 2) / 2 if nf >= 2 else 0.0          # centre of the finger row
        c = (0.05, round(y, 4), 0.06)
        dim = nf * nj + {None: 0, "ball": 3, "box": 6}[pose]
        payload = _box(c) if pose == "box" else _ball(c, pose == "ball")
        measure = "q1_forces" if nf == 2 else "q1"
        label = f"{nf} fingers x {nj} joints" + {None: "", "ball": ", ball xyz", "box": ", box pose"}[pose]
        out.append(Variant("parametric", dim, label, _toml(
            f"scaling_parametric_{dim:02d}d", f"parametric_{nf}x{nj}", "all", "", payload, measure)))
    return out


def all_variants() -> list[Variant]:
    return utah_variants() + parametric_variants()
