"""Every parameter of the physics hold test, in one documented place.

The defaults follow DexGraspBench / BODex (MuJoCo, hand root fixed, joints position-controlled,
payload free, six external-force directions) with their main branch's hand gain (kp = 5) and
contact settings (elliptic cones, impratio 10, 2 no-slip iterations, the hand geoms' solref and
solimp; since 2026-12-22). The step is 1 ms, not their 4 ms (with ``armature``, for the stiff
servos), and no joint has dry friction.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass, fields

from .squeeze import SQUEEZE_KINDS


@dataclass(frozen=True)
class HoldParams:
    """Parameters of :func:`cxopt.sim.hold.hold_test` (SI units: m, s, kg, N, rad).

    Valid ranges (:data:`RANGES`, checked by :func:`check_params`, e.g. for ``cxopt validate
    --set``): ``timestep`` in [1e-6, 0.05] s; ``impratio`` in (0, 1e6]; ``noslip_iterations``
    an integer in [0, 1000]; ``hand_solref`` (time constant [s], damping ratio) both > 0;
    ``hand_solimp`` (dmin, dmax, width [m]) with 0 < dmin <= dmax <= 0.9999 and width > 0;
    ``condim`` one of 1, 3, 4, 6; ``kp`` > 0; ``force_time`` in (0, 600] s; ``squeeze_time``,
    ``settle_time``, ``approach_time`` in [0, 600] s; ``max_displacement``, ``max_rotation_deg`` > 0 (the
    rotation at most 180°); every other number finite and >= 0.

    Simulation
        timestep: MuJoCo step [s]; integrator ``implicitfast``, elliptic friction cones.
        impratio: MuJoCo's ratio of frictional to normal constraint impedance (DexGraspBench's 10;
            MuJoCo's default 1 lets a held payload creep through its soft friction).
        noslip_iterations: iterations of MuJoCo's no-slip solver per step (DexGraspBench's 2).
        hand_solref, hand_solimp: MuJoCo contact softness of the hand's geoms (DexGraspBench's,
            from the Shadow Hand model: stiffer contacts, less penetration).
        gravity: apply gravity during the test. Off by default as in DexGraspBench: each of the
            six external forces stands for the payload's weight in one direction.
        torsional_friction: MuJoCo's torsional coefficient of every contact (condim 4) [m].
        rolling_friction: rolling coefficient [m] (only used if ``condim`` is 6).
        condim: MuJoCo contact dimension (4: normal, two tangential, torsional).
        hand_self_collision: simulate contacts between hand links, except parent–child links
            and links already touching at the neutral configuration (URDF artefacts, e.g. the
            Allegro palm box overlapping the finger bases). Off by default: the grasp's own
            self-collision check covers them.

    Hand control
        kp: position gain of every joint actuator [N·m/rad] (force = kp·(target − q) − kv·q̇).
        kv: velocity gain of every joint actuator [N·m·s/rad].
        armature: reflected rotor inertia added to every hand joint [kg·m²] (keeps the stiff
            servo stable at ``timestep``).
        joint_damping: passive damping of every hand joint [N·m·s/rad].
        joint_frictionloss: dry friction of every hand joint [N·m; N if prismatic], in place of the URDF's
            ``<dynamics friction>`` (MuJoCo reads it as ``frictionloss``; the Allegro URDF's
            5–12 N·m would hold a finger against any correction the 5 N·m/rad servo makes).

    Protocol
        max_penetration: reject a grasp whose initial hand–payload penetration exceeds this [m].
        squeeze: how the squeeze presses the contacts (:mod:`cxopt.sim.squeeze`): ``"balanced"``
            along the grasp's internal forces (no net wrench on a payload; since 2026-12-23),
            ``"normals"`` along the contact normals (the protocol before), or ``"file"``: the
            grasp file's own squeeze pose (its ``squeeze.joints``, e.g. another planner's; for
            cxopt's files the balanced squeeze at the default depth), ``squeeze_depth`` unused.
        squeeze_depth: the squeeze's joint targets move the contact points this far [m] into
            the payload, on average over its contacts (along the inward normals).
        contact_margin: when the grasp file lists no contacts, hand geoms within this distance
            of a payload at the start are taken as the contacts [m].
        approach: where the hand starts: ``"none"`` at the grasp itself (cxopt's protocol), or
            ``"pregrasp"`` at the grasp file's pregrasp pose (its ``pregrasp.joints``, the open
            hand, its root moved by ``pregrasp.wrist`` if any, payloads at the grasp's poses),
            the targets (and the root) then ramped to the grasp over ``approach_time`` before the
            squeeze (DexGraspBench's pregrasp → grasp → squeeze).
        approach_time: ramp time of the targets from the pregrasp to the grasp [s].
        squeeze_time: ramp time of the targets from the grasp to the squeeze [s].
        settle_time: time held after the ramp, before any external force [s].
        force_factor: external force magnitude = force_factor · m [N] (m the payload mass [kg]).
        force_time: duration of each external force [s].
        max_displacement: a direction passes if the payload moves less than this [m] ...
        max_rotation_deg: ... and turns less than this [deg], both measured from its pose in the
            grasp file after the force was applied for ``force_time``.
    """

    timestep: float = 0.001
    impratio: float = 10.0
    noslip_iterations: int = 2
    hand_solref: tuple[float, float] = (0.005, 1.0)
    hand_solimp: tuple[float, float, float] = (0.5, 0.99, 0.0001)
    gravity: bool = False
    torsional_friction: float = 0.02
    rolling_friction: float = 0.0001
    condim: int = 4
    hand_self_collision: bool = False
    kp: float = 5.0
    kv: float = 0.0
    armature: float = 0.001
    joint_damping: float = 0.05
    joint_frictionloss: float = 0.0
    max_penetration: float = 0.01
    squeeze: str = "balanced"
    squeeze_depth: float = 0.003
    contact_margin: float = 0.002
    approach: str = "none"
    approach_time: float = 0.2
    squeeze_time: float = 0.2
    settle_time: float = 0.5
    force_factor: float = 10.0
    force_time: float = 2.0
    max_displacement: float = 0.05
    max_rotation_deg: float = 15.0

    def to_dict(self) -> dict:
        """Every field by name, in the units above (``cxopt validate`` writes it as JSON)."""
        return asdict(self)


DIRECTIONS: dict[str, tuple[float, float, float]] = {
    "+x": (1.0, 0.0, 0.0), "-x": (-1.0, 0.0, 0.0),
    "+y": (0.0, 1.0, 0.0), "-y": (0.0, -1.0, 0.0),
    "+z": (0.0, 0.0, 1.0), "-z": (0.0, 0.0, -1.0),
}
"""The six external-force directions, in the hand root frame."""


# the valid range of each numeric field: (low, high, low excluded); a tuple field: one per entry
_POS = (0.0, math.inf, True)
_NONNEG = (0.0, math.inf, False)
_TIME = (0.0, 600.0, False)
RANGES: dict[str, tuple | list[tuple]] = {
    "timestep": (1e-6, 0.05, False), "impratio": (0.0, 1e6, True), "noslip_iterations": (0, 1000, False),
    "hand_solref": [_POS, _POS],
    "hand_solimp": [(0.0, 0.9999, True), (0.0, 0.9999, True), _POS],   # MuJoCo's dmin, dmax: below 1
    "kp": _POS, "force_time": (0.0, 600.0, True), "squeeze_time": _TIME, "settle_time": _TIME,
    "approach_time": _TIME,
    "max_displacement": _POS, "max_rotation_deg": (0.0, 180.0, True),
}
CONDIMS = (1, 3, 4, 6)   # MuJoCo's contact dimensions
STRING_CHOICES = {"squeeze": (*SQUEEZE_KINDS, "file"), "approach": ("none", "pregrasp")}   # the fields that take a name


def _type_problem(value, default) -> str | None:
    """What is wrong with the type of ``value`` for a field whose default is ``default``."""
    real = isinstance(value, numbers.Real) and not isinstance(value, bool)
    if isinstance(default, bool):
        ok, want = isinstance(value, bool), "true or false"
    elif isinstance(default, int):
        ok, want = isinstance(value, numbers.Integral) and not isinstance(value, bool), "a whole number"
    elif isinstance(default, float):
        ok, want = real, "a number"
    elif isinstance(default, tuple):
        ok = isinstance(value, tuple) and len(value) == len(default) and all(
            isinstance(v, numbers.Real) and not isinstance(v, bool) for v in value)
        want = f"{len(default)} numbers"
    else:
        ok, want = isinstance(value, str), "a name"
    return None if ok else f"must be {want}, got {value!r}"


def _range_problem(value, low: float, high: float, open_low: bool) -> str | None:
    """What is wrong with ``value`` for the range [low, high] (low excluded if ``open_low``)."""
    if not math.isfinite(value) or value < low or (open_low and value == low) or value > high:
        return (f"must be {'>' if open_low else '>='} {low:g}" + (f" and <= {high:g}" if high < math.inf else "")
                + f", got {value:g}")
    return None


def check_params(params: HoldParams, source: str = "--set") -> HoldParams:
    """``params`` if every field has its type (a flag true or false, a whole number where the
    default is one) and is in its range (:data:`RANGES`, :data:`CONDIMS`, :data:`STRING_CHOICES`,
    else finite and >= 0); :class:`~cxopt.errors.InputError` (``source``, the field, what is
    wrong) otherwise."""
    from ..errors import InputError

    defaults = HoldParams()
    for f in fields(params):
        value = getattr(params, f.name)
        problem = _type_problem(value, getattr(defaults, f.name))
        if problem:
            raise InputError(source, f.name, problem)
        if isinstance(value, bool):
            continue
        if isinstance(value, str):
            if value not in STRING_CHOICES[f.name]:
                raise InputError(source, f.name, f"must be one of {', '.join(STRING_CHOICES[f.name])}, got {value!r}")
            continue
        if f.name == "condim":
            if value not in CONDIMS:
                raise InputError(source, f.name, f"must be one of {', '.join(map(str, CONDIMS))}, got {value}")
            continue
        rng = RANGES.get(f.name, _NONNEG)
        entries = value if isinstance(value, tuple) else (value,)
        for k, (v, r) in enumerate(zip(entries, rng if isinstance(rng, list) else [rng])):
            problem = _range_problem(v, *r)
            if problem:
                what = f" (entry {k + 1} of {len(entries)})" if isinstance(value, tuple) else ""
                raise InputError(source, f.name, problem + what)
    dmin, dmax, _ = params.hand_solimp
    if dmin > dmax:
        raise InputError(source, "hand_solimp", f"dmin {dmin:g} must be <= dmax {dmax:g}")
    return params
