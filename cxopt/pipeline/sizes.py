"""Sizes and masses that look like a wrong unit (for ``cxopt check``).

Instance files are in metres; a size written in millimetres (``radius = 25``) or a box of
0.0005 m passes every schema check. A shape's size here is its radius about its centre
(:attr:`~cxopt.geometry.shape.Shape.center_radius`: a mesh or polytope about its centroid,
wherever its file's origin is). It is implausible when it is below :data:`MIN_RADIUS` or above
a factor times the hand's reach (:attr:`~cxopt.hand.model.HandModel.extent`):
:data:`PAYLOAD_FACTOR` for a payload, the larger :data:`OBSTACLE_FACTOR` for an obstacle (a
table or a wall may well be larger than the hand). A plane has no size. The thresholds leave
every shipped instance, the grid's and the scaling studies' variants and the YCB meshes silent
(their payloads reach from 20 mm to 0.81 × the hand's reach of 0.15-0.2 m, the
largest a YCB screwdriver, 160 mm). A hand whose reach at neutral is above :data:`MAX_HAND_REACH`
(a URDF in millimetres) and a payload heavier than :data:`MAX_PLAUSIBLE_MASS` (a mass in grams)
are flagged the same way. These are warnings: such an instance is still solved as written.
"""

from __future__ import annotations

from ..geometry import HalfSpace

MIN_RADIUS = 1e-3        # [m] a payload or obstacle smaller than this about its centre
PAYLOAD_FACTOR = 5.0     # a payload larger than this × the hand's reach (Allegro: ~1 m)
OBSTACLE_FACTOR = 50.0   # an obstacle larger than this × the hand's reach (Allegro: ~10 m)
MAX_HAND_REACH = 2.0     # [m] a hand reaching farther at neutral (Allegro 0.196 m, Utah/MIT 0.149 m)
MAX_PLAUSIBLE_MASS = 20.0  # [kg] a payload for a hand heavier than this (the shipped: 0.03-0.15 kg)


def size_key(shape) -> str:
    """The instance-file key that sets ``shape``'s size: ``radius``, ``half_extents``, ...
    (cylinder, capsule: the larger of radius and half_length; a polytope of A x <= b: ``b``;
    a mesh: ``scale``)."""
    kind = shape.kind
    if kind in ("cylinder", "capsule"):
        return "radius" if shape.radius >= shape.half_length else "half_length"
    return {"sphere": "radius", "box": "half_extents", "ellipsoid": "semi_axes", "mesh": "scale",
            "polytope": "b" if getattr(shape, "input_kind", "vertices") == "A" else "vertices"}.get(kind, "shape")


def implausible_sizes(instance) -> list[str]:
    """One warning line per payload or obstacle whose size, payload whose mass, or hand whose
    reach looks like a wrong unit (see the module doc), naming the file and the key."""
    hand = instance.hand
    reach = hand.extent
    out = []
    if reach > MAX_HAND_REACH:
        out.append(f"{hand.urdf_path}: hand {hand.name} reaches {reach:.4g} m from its root link at neutral, "
                   f"more than {MAX_HAND_REACH:g} m: URDF lengths are in metres")
    for j, p in enumerate(instance.payloads):
        if p.mass > MAX_PLAUSIBLE_MASS:
            out.append(f"{instance.path}: payloads[{j}].mass: payload {p.name} weighs {p.mass:g} kg, more than "
                       f"{MAX_PLAUSIBLE_MASS:g} kg: masses are in kilograms")
    items = [("payloads", "payload", PAYLOAD_FACTOR, j, p) for j, p in enumerate(instance.payloads)] + \
            [("obstacles", "obstacle", OBSTACLE_FACTOR, k, o) for k, o in enumerate(instance.obstacles)]
    for table, what, factor, j, item in items:
        if isinstance(item.shape, HalfSpace):
            continue
        r = float(item.shape.center_radius)
        if r < MIN_RADIUS:
            problem = f"reaches only {r * 1e3:.3g} mm from its centre (less than {MIN_RADIUS * 1e3:g} mm)"
        elif reach > 0 and r > factor * reach:
            problem = (f"reaches {r:.4g} m from its centre, more than {factor:g} × the hand's reach "
                       f"({reach:.3f} m)")
        else:
            continue
        out.append(f"{instance.path}: {table}[{j}].{size_key(item.shape)}: {what} {item.name} {problem}: "
                   "sizes are in metres")
    return out
