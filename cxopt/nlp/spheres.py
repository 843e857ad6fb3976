"""The NLP's hand geometry: sphere sets per link (:func:`cxopt.hand.spheres.sphere_sets`).

Links made of spheres and capsules (the generated hands' phalanges) get an *inscribed* set:
spheres of the capsule's radius on its segment, spaced so the shape sticks out of the union by
at most ``fine`` (0.5 mm): a contact between the spheres and a payload is a contact of the exact
capsule within ``fine``, for a handful of spheres. Other links (boxes, meshes) get the
two-sided set of ``error`` (both ways; a fine set of a box needs hundreds of spheres). Sets are
cached on disk (``<cache>/spheres``) by the URDF's content, the targets and the source of the
construction (:mod:`cxopt.hand.spheres`). :func:`link_errors` gives each link's error bound (how
far the exact shape may stick out of its spheres).
"""

from __future__ import annotations

import hashlib
import os

import numpy as np

from ..hand.spheres import SphereSet, sphere_sets
from ..hand.spheres.sets import SOURCE_HASH
from ..paths import cache_dir


def _capsule_like(hand, link: str) -> bool:
    """The link is spheres and capsules only (a URDF cylinder with a sphere of its radius at each
    end counts as a capsule, as :mod:`cxopt.hand.generator` writes them)."""
    import coal

    geoms = [hand.collision_model.geometryObjects[g].geometry for g in hand.link_geometries.get(link, [])]
    spheres = sum(isinstance(g, coal.Sphere) for g in geoms)
    capsules = sum(isinstance(g, coal.Capsule) for g in geoms)
    cylinders = sum(isinstance(g, coal.Cylinder) for g in geoms)
    return bool(geoms) and spheres + capsules + cylinders == len(geoms) and spheres >= 2 * cylinders


def link_errors(hand, error: float, fine: float) -> dict[str, float]:
    """Link -> how far [m] its exact shape may stick out of its NLP sphere set."""
    return {lk: (fine if _capsule_like(hand, lk) else error) for lk in hand.link_geometries}


def nlp_sphere_sets(hand, error: float = 0.002, fine: float = 0.0005) -> dict[str, SphereSet]:
    """Link -> sphere set for the NLP (see the module docstring); targets in metres."""
    urdf = hand.urdf_path.read_bytes()
    key = repr((error, fine, sorted(hand.link_geometries), SOURCE_HASH)).encode()
    key = hashlib.sha1(urdf + key).hexdigest()[:20]
    path = cache_dir("spheres") / f"{hand.name}_{key}.npz"
    if path.is_file():
        try:
            return _load(path, hand)
        except Exception:  # noqa: BLE001 - any unreadable entry (truncated, another format) is a miss
            pass
    links = [lk for lk in hand.links if lk in hand.link_geometries]
    caps = [lk for lk in links if _capsule_like(hand, lk)]
    rest = [lk for lk in links if lk not in caps]
    out = {}
    if caps:
        out.update(sphere_sets(hand.model, hand.collision_model, max_error=fine, max_outside=0.0,
                               links=caps, measure=False))
    if rest:
        out.update(sphere_sets(hand.model, hand.collision_model, max_error=error, max_outside=error,
                               links=rest, measure=False))
    out = {lk: out[lk] for lk in links if lk in out}
    _save(path, out)
    return out


def _save(path, sets: dict[str, SphereSet]) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {}
        for i, (lk, s) in enumerate(sets.items()):
            arrays[f"link{i}"] = np.array(lk)
            arrays[f"centers{i}"] = s.centers
            arrays[f"radii{i}"] = s.radii
            arrays[f"frame{i}"] = np.array(s.frame_id)
        tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
        np.savez(tmp, n=np.array(len(sets)), **arrays)
        os.replace(tmp, path)
    except OSError:
        pass  # a read-only cache only costs time


def _load(path, hand) -> dict[str, SphereSet]:
    data = np.load(path)
    out = {}
    for i in range(int(data["n"])):
        lk = str(data[f"link{i}"])
        if lk not in hand.link_geometries:
            raise KeyError(lk)
        out[lk] = SphereSet(lk, int(data[f"frame{i}"]), data[f"centers{i}"], data[f"radii{i}"])
    return out
