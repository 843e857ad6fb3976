"""A 2-D slice of the CX-space sets through a grasp (the data of the paper's figs. 1–3).

Two CX coordinates vary over their bounds on an n × n grid; every other coordinate keeps the
grasp's value. Each set that depends on one of the two (paper sec. IV) is tested exactly
(``contains``) at every grid point; the quality set also gives Q itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from ..errors import InputError, ResultFileError
from ..grasp import Grasp
from ..grid.axes import MAX_CELLS

# grid points per axis of a slice: 3 or more, and its resolution² points within the grid's
# default cell budget of one subgrid (each point tests the sets one by one: 1000² take hours)
MIN_RESOLUTION, MAX_RESOLUTION = 3, math.isqrt(MAX_CELLS)


@dataclass
class SliceData:
    """Grid ``u`` shape=(n,), ``v`` shape=(n,) of coordinates ``names`` (values in CX units: rad,
    m); ``sets`` set name -> bool (n, n) indexed [i_v, i_u]; ``kinds`` set name -> "payload" |
    "self" | "singular" | "obstacle" | "quality"; ``quality`` Q shape=(n, n); ``point`` the grasp's
    (u, v); ``path`` the solver's path shape=(k, 2) (empty if the grasp has none)."""

    names: tuple[str, str]
    kinds_of_axes: tuple[str, str]
    u: np.ndarray
    v: np.ndarray
    sets: dict[str, np.ndarray] = field(default_factory=dict)
    kinds: dict[str, str] = field(default_factory=dict)
    quality: np.ndarray | None = None
    q_min: float = 0.0
    point: tuple[float, float] = (0.0, 0.0)
    path: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))


def grasp_instance(grasp: Grasp, instance=None, source=None):
    """The grasp's instance: ``instance`` (name or path) if given, else the grasp's ``instance``."""
    from ..instance import load_instance

    name = instance or grasp.instance
    try:
        return load_instance(name)
    except InputError as exc:
        raise InputError(source, "instance", f"cannot load instance {name!r} for the slice ({exc.problem}); "
                         "give one with --instance") from None


def grasp_point(space, grasp: Grasp, source=None) -> np.ndarray:
    """The grasp's CX coordinates shape=(dim,) (rotation vectors relative to the nominal orientation)."""
    objs = {o["name"]: o for o in grasp.objects}
    x = np.zeros(space.dim)
    for k, c in enumerate(space.coordinates):
        if c.kind == "joint":
            if c.name not in grasp.joints:
                raise ResultFileError(source, f"joints.{c.name}", "missing")
            x[k] = grasp.joints[c.name]
            continue
        if c.owner not in objs:
            raise ResultFileError(source, "objects", f"no payload {c.owner!r} (the instance has it)")
        obj = objs[c.owner]
        if c.kind == "position":
            x[k] = obj["position"][c.index]
        else:
            p = space.instance.payload(c.owner)
            r = Rotation.from_quat(obj["quaternion"], scalar_first=True) * \
                Rotation.from_quat(p.quaternion, scalar_first=True).inv()
            x[k] = r.as_rotvec()[c.index]
    return x


def solver_path(space, grasp: Grasp, source=None) -> np.ndarray:
    """The solver's path (``solver.path``: CX points as lists in coordinate order or dicts by
    name) shape=(k, dim); empty if none."""
    path = grasp.solver.get("path")
    if not path:
        return np.zeros((0, space.dim))
    out = []
    for i, pt in enumerate(path):
        if isinstance(pt, dict):
            missing = [n for n in space.names if n not in pt]
            if missing:
                raise ResultFileError(source, f"solver.path[{i}]", f"missing coordinate {missing[0]!r}")
            pt = [pt[n] for n in space.names]
        if not isinstance(pt, list) or len(pt) != space.dim:
            raise ResultFileError(source, f"solver.path[{i}]", f"must be {space.dim} numbers (the CX coordinates)")
        out.append([float(v) for v in pt])
    return np.array(out)


def _kind(s) -> str | None:
    from ..sets import (FingerPairCollision, FingerSelfCollision, NearSingularity, ObstacleCollision,
                        PayloadCollision, PayloadPayloadCollision, QualityAtLeast)

    if isinstance(s, PayloadCollision):
        return "payload"
    if isinstance(s, (FingerSelfCollision, FingerPairCollision)):
        return "self"
    if isinstance(s, NearSingularity):
        return "singular"
    if isinstance(s, (ObstacleCollision, PayloadPayloadCollision)):
        return "obstacle"
    if isinstance(s, QualityAtLeast):
        return "quality"
    return None                                      # joint limits: the slice spans the bounds


def check_resolution(resolution: int, source=None) -> None:
    """InputError (``source``, ``--resolution``) unless ``resolution`` is from
    :data:`MIN_RESOLUTION` to :data:`MAX_RESOLUTION`."""
    if not MIN_RESOLUTION <= resolution <= MAX_RESOLUTION:
        raise InputError(source, "--resolution", f"must be from {MIN_RESOLUTION} to {MAX_RESOLUTION} (points per "
                                                 f"axis of a slice; at most {MAX_CELLS} in all), got {resolution}")


def compute_slice(grasp: Grasp, coord1: str, coord2: str, resolution: int = 31, instance=None,
                  source=None) -> SliceData:
    """Test the sets on the (coord1, coord2) plane through ``grasp``."""
    from ..cxspace import CXSpace
    from ..sets import instance_sets

    inst = grasp_instance(grasp, instance, source)
    space = CXSpace(inst)
    idx = []
    for key, name in (("--slice", coord1), ("--slice", coord2)):
        if name not in space.names:
            raise InputError(source, key, f"unknown CX coordinate {name!r} (instance {inst.name} has: "
                             f"{', '.join(space.names)})")
        idx.append(space.names.index(name))
    if idx[0] == idx[1]:
        raise InputError(source, "--slice", "give two different coordinates")
    check_resolution(resolution, source)
    x0 = grasp_point(space, grasp, source)
    k1, k2 = idx
    cs = space.coordinates
    u = np.linspace(cs[k1].lower, cs[k1].upper, resolution)
    v = np.linspace(cs[k2].lower, cs[k2].upper, resolution)
    chosen = []
    for s in instance_sets(inst):
        kind = _kind(s)
        if kind and set(s.depends_on(space)) & {k1, k2}:
            chosen.append((s, kind))
    data = SliceData((coord1, coord2), (cs[k1].kind, cs[k2].kind), u, v, point=(x0[k1], x0[k2]))
    masks = {s.name: np.zeros((resolution, resolution), bool) for s, _ in chosen}
    data.kinds = {s.name: kind for s, kind in chosen}
    qual = next((s for s, kind in chosen if kind == "quality"), None)
    if qual is not None:
        data.quality = np.zeros((resolution, resolution))
        data.q_min = qual.q_min
    x = x0.copy()
    for iv, b in enumerate(v):
        for iu, a in enumerate(u):
            x[k1], x[k2] = a, b
            cfg = space.point(x)
            for s, kind in chosen:
                if kind == "quality":
                    q = s.value(cfg)
                    data.quality[iv, iu] = q
                    masks[s.name][iv, iu] = q > 0.0 and q >= s.q_min
                else:
                    masks[s.name][iv, iu] = s.contains(cfg)
    data.sets = masks
    path = solver_path(space, grasp, source)
    data.path = path[:, [k1, k2]] if len(path) else np.zeros((0, 2))
    return data


def boundary(mask: np.ndarray) -> np.ndarray:
    """Cells of ``mask`` with a 4-neighbour outside it (the paper's "o": ∂Ψ on the grid); the
    slice's own edge is not a boundary of the set."""
    pad = np.pad(mask, 1, mode="edge")
    inner = pad[:-2, 1:-1] & pad[2:, 1:-1] & pad[1:-1, :-2] & pad[1:-1, 2:]
    return mask & ~inner
