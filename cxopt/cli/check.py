"""``cxopt check INSTANCE``: validate an instance file and print what it describes."""

from __future__ import annotations

import math
import sys

from ..instance import load_instance
from ..pipeline.overlap import overlaps
from ..pipeline.reach import out_of_reach
from ..pipeline.sizes import implausible_sizes


def register(sub):
    p = sub.add_parser("check", help="validate an instance file and describe it",
                       description="Validate an instance (a shipped name or a TOML path) and describe it. A "
                       "payload whose pose is frozen deeper than the penetration tolerance inside the palm "
                       "(a link no free joint moves) is an error; a free one that deep at its nominal "
                       "position and every corner of its bounds is a warning. So is a payload that no link "
                       "can reach, a payload or obstacle size that looks like a wrong unit (sizes are in "
                       "metres: below 1 mm, or far larger than the hand), a payload mass above 20 kg "
                       "(masses are in kilograms) and a hand reaching more than 2 m.")
    p.add_argument("instance", help="shipped instance name or path to a .toml file")
    return p


def describe(inst) -> str:
    hand = inst.hand
    lines = [f"instance {inst.name}  ({inst.path})"]
    if inst.description:
        lines.append(f"  {inst.description}")
    lines.append(f"hand {hand.name}: {hand.nq} joints, {len(hand.fingers)} fingers, URDF {hand.urdf_path}")
    ffj = inst.finger_free_joints()
    for f in hand.fingers:
        lines.append(f"  finger {f.name}: joints {', '.join(f.joints)}; free: {', '.join(ffj[f.name]) or '-'}")
    frozen = [f"{j}={math.degrees(inst.q_nominal[i]):g}°" for i, j in enumerate(hand.joint_names)
              if j not in inst.free_joints]
    lines.append(f"  frozen: {', '.join(frozen) or '-'}")
    for p in inst.payloads:
        free = [c for c, f in zip("xyz", p.free_position) if f] + (["rotation"] if p.free_rotation else [])
        d = p.shape.to_dict()
        lines.append(f"payload {p.name}: {d['shape']} size {d['size']} mass {p.mass:g} kg at "
                     f"{[round(float(v), 4) for v in p.position]} m quaternion "
                     f"{[round(float(v), 4) for v in p.quaternion]}; free: {', '.join(free) or '-'} (m={p.pose_dim})")
    for o in inst.obstacles:
        lines.append(f"obstacle {o.name}: {o.shape.kind} fixed to {o.frame}")
    t = inst.thresholds
    lines.append(f"friction {inst.friction:g}; quality {inst.quality_measure} ({inst.friction_edges} cone edges)")
    lines.append(f"thresholds: d_s,min {t.singularity_min:g}, self margin {t.self_margin:g} m, contact "
                 f"tolerance {t.contact_tolerance:g} m, penetration {t.penetration_tolerance:g} m, Q_min {t.q_min:g}")
    lines.append(f"CX-space dimension {inst.cx_dim}; largest decomposed subspace {inst.largest_subspace_dim} (eq. 11)")
    return "\n".join(lines)


def warn(command: str, lines) -> None:
    for w in lines:
        print(f"cxopt {command}: warning: {w}", file=sys.stderr)


def screen(inst, command: str) -> list[str]:
    """Say on stderr which sizes, masses and hand reaches look like a wrong unit, raise the first
    payload-in-the-palm :class:`~cxopt.errors.InstanceError`, and return the overlap and
    out-of-reach warnings (``cxopt check`` prints them after its description, ``cxopt solve``
    at once)."""
    warn(command, implausible_sizes(inst))   # first: a wrong unit may be why a payload overlaps the palm
    errors, warnings = overlaps(inst)
    if errors:
        raise errors[0]
    return warnings + out_of_reach(inst)


def run(args) -> int:
    inst = load_instance(args.instance)
    warnings = screen(inst, "check")
    print(describe(inst))
    warn("check", warnings)
    print("ok")
    return 0
