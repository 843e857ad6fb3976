"""Sphere sets per link: :class:`SphereSet`, :func:`sphere_sets`, :func:`sphere_set_error`.

:func:`sphere_sets` builds each link's set (:mod:`.cover`) and measures its error
(:mod:`.sampling`), cached in memory per process and on disk in ``<cache root>/spheres`` (keyed by
the link geometry, the targets [m] and the source of the modules that determine the result).
Centres shape=(k, 3) [m] in the link's body frame, radii shape=(k,) [m].
"""

from __future__ import annotations

import hashlib
import math
import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Iterable

import numpy as np

from ... import paths
from .cover import _cover
from .links import _link_prims, _prim_of, _se3
from .sampling import _errors, _spheres_sd


@dataclass
class SphereSet:
    """Spheres approximating one link's collision geometry.

    Attributes:
        link: link (body frame) name.
        frame_id: index of the link's body frame in ``model.frames``.
        centers: sphere centres [m] in that frame, shape=(k, 3).
        radii: sphere radii [m], shape=(k,).
        outside: measured error [m]: how far the union sticks out of the exact shape (nan: unmeasured).
        uncovered: measured error [m]: how far the exact shape sticks out of the union (nan: unmeasured).
        placement: 4x4 pose of the body frame in its parent joint's frame (``frame.placement``), or None.
    """

    link: str
    frame_id: int
    centers: np.ndarray
    radii: np.ndarray
    outside: float = math.nan
    uncovered: float = math.nan
    placement: np.ndarray | None = None

    def __post_init__(self):
        self.centers = np.asarray(self.centers, dtype=float).reshape(-1, 3)
        self.radii = np.asarray(self.radii, dtype=float).reshape(-1)
        if len(self.centers) != len(self.radii):
            raise ValueError("SphereSet: centers and radii differ in length")

    def __len__(self) -> int:
        return len(self.radii)

    @property
    def error(self) -> float:
        """max(outside, uncovered) [m]."""
        return max(self.outside, self.uncovered)

    def signed_distance(self, p: np.ndarray) -> np.ndarray:
        """Signed distance [m] of the sphere union at body-frame points ``p`` shape=(N, 3) -> (N,)
        (exact outside the union; inside, minus the depth in the deepest single sphere)."""
        return _spheres_sd(np.asarray(p, float).reshape(-1, 3), self.centers, self.radii)


# keys the disk caches of sphere sets (this one, cxopt.nlp.spheres) by the source of every module
# that determines the result (all but the re-exports, the report and ``__main__``), sorted by
# file name and concatenated
_SOURCE_FILES = sorted(p for p in Path(__file__).parent.glob("*.py")
                       if p.name not in {"__init__.py", "__main__.py", "cli.py"})
SOURCE_HASH = hashlib.sha1(b"".join(p.read_bytes() for p in _SOURCE_FILES)).hexdigest()[:12]


def _disk_path(key, e_out, e_unc) -> Path:
    h = hashlib.sha1(repr((SOURCE_HASH, key, e_out, e_unc)).encode()).hexdigest()[:20]
    return paths.cache_dir("spheres") / f"{h}.npz"


def _disk_load(path: Path):
    try:
        with np.load(path) as z:
            return {k: z[k] for k in z.files}
    except Exception:  # noqa: BLE001 - any unreadable entry (truncated, another format) is a miss
        return None


def _disk_save(path: Path, **arrays) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f"{path.stem}.{os.getpid()}.tmp.npz")
        np.savez(tmp, **arrays)
        tmp.replace(path)
    except OSError:
        pass  # a read-only cache is no error


@lru_cache(maxsize=512)
def _cover_cached(key, e_out: float, e_unc: float, prims_holder, use_disk: bool = True):
    path = _disk_path(key, e_out, e_unc)
    if use_disk and (z := _disk_load(path)) is not None and "centers" in z:
        return z["centers"], z["radii"]
    c, r = _cover(prims_holder.prims, e_out, e_unc)
    if use_disk:
        _disk_save(path, centers=c, radii=r)
    return c, r


class _Holder:
    """Hashable-by-key wrapper so a link's primitives can be cached by their geometry."""

    def __init__(self, prims):
        self.prims = prims
        self._key = tuple(p.key() for p in prims)

    def __hash__(self):
        return hash(self._key)

    def __eq__(self, other):
        return isinstance(other, _Holder) and other._key == self._key


def sphere_sets(model, geom_model, max_error: float = 0.002, max_outside: float | None = None,
                links: Iterable[str] | None = None, measure: bool = True,
                cache: bool = True) -> dict[str, SphereSet]:
    """A :class:`SphereSet` per link with collision geometry.

    Args:
        model, geom_model: a Pinocchio model and its collision ``GeometryModel``.
        max_error: target [m] for how far the shape may stick out of the sphere union.
        max_outside: target [m] for how far the union may stick out of the shape (default
            ``max_error``; 0 gives spheres inside the shape, touching it where they can).
        links: restrict to these links.
        measure: fill ``outside``/``uncovered`` by :func:`sphere_set_error`'s sampling.
        cache: also cache on disk (``<cache root>/spheres``; keyed by the link geometry, the targets
            and the source of this package's modules that determine the result). Results are
            always cached in memory per process.

    Construction takes up to ~2 s for a big box link (e.g. a palm), milliseconds for capsules.
    """
    e_out = max_error if max_outside is None else max_outside
    wanted = None if links is None else set(links)
    out = {}
    for link, (fid, Mjb, prims) in _link_prims(model, geom_model).items():
        if wanted is not None and link not in wanted:
            continue
        holder = _Holder(prims)
        c, r = _cover_cached(holder._key, float(e_out), float(max_error), holder, cache)
        s = SphereSet(link, fid, c.copy(), r.copy(), placement=Mjb)
        if measure:
            s.outside, s.uncovered = _errors_cached(holder._key, float(e_out), float(max_error), holder, cache)
        out[link] = s
    return out


@lru_cache(maxsize=512)
def _errors_cached(key, e_out, e_unc, holder, use_disk: bool = True):
    path = _disk_path(key, e_out, e_unc).with_suffix(".err.npz")
    if use_disk and (z := _disk_load(path)) is not None and "errors" in z:
        return tuple(float(v) for v in z["errors"])
    c, r = _cover_cached(key, e_out, e_unc, holder, use_disk)
    err = _errors(holder.prims, c, r, _check_spacing(e_out + e_unc))
    if use_disk:
        _disk_save(path, errors=np.array(err))
    return err


def _check_spacing(E: float) -> float:
    return min(E / 8, 5e-4)


def sphere_set_error(sset: SphereSet, geometry_objects, model=None,
                     spacing: float = 5e-4) -> tuple[float, float]:
    """Measured error of a sphere set against exact geometry: ``(outside, uncovered)`` [m].

    ``geometry_objects``: one ``pin.GeometryObject`` or several (their union: the link's shape).
    Their placements are relative to the parent joint; ``sset`` is in the link's body frame,
    whose placement is taken from ``model.frames[sset.frame_id]`` when ``model`` is given, else
    ``sset.placement``, else identity. Both surfaces are sampled ~``spacing`` [m] apart (box
    edges twice as finely), then re-sampled finely (down to ~spacing/50) around the worst
    samples, so a maximum is found to a few µm unless it hides between coarse samples.
    """
    if not isinstance(geometry_objects, (list, tuple)):
        geometry_objects = [geometry_objects]
    if model is not None:
        Mjb = _se3(model.frames[sset.frame_id].placement)
    elif sset.placement is not None:
        Mjb = np.asarray(sset.placement, float)
    else:
        Mjb = np.eye(4)
    prims = [_prim_of(g.geometry, np.linalg.solve(Mjb, _se3(g.placement))) for g in geometry_objects]
    return _errors(prims, sset.centers, sset.radii, spacing)
