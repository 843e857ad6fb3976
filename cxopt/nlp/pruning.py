"""Which self-collision spheres can matter: kept by sampling the free joints' box.

Like an SRDF's "never in collision" pairs found by random sampling (MoveIt's setup assistant),
a sphere of one link is kept against another link only if, in some sampled configuration, it
comes within ``margin + distance`` of one of that link's spheres. This is a heuristic: the exact self-collision test
of the verification step is what guarantees the result. :class:`PairCache` keeps the pairs on
disk (``<cache>/prune``): finding them is most of an Allegro NLP's build (~3 of 3.8 s).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..paths import cache_dir


def sample_configurations(instance, n: int, seed: int = 0) -> np.ndarray:
    """``n`` joint vectors, shape=(n, nq) [rad]: the free joints uniform within their limits
    (the nominal configuration first), frozen joints at their nominal values."""
    hand = instance.hand
    rng = np.random.default_rng(seed)
    Q = np.tile(instance.q_nominal, (max(n, 1), 1))
    idx = instance.free_indices
    if len(idx):
        Q[1:, idx] = rng.uniform(hand.lower[idx], hand.upper[idx], size=(max(n, 1) - 1, len(idx)))
    return Q


def world_centres(instance, spheres: dict, links: list[str], Q: np.ndarray) -> dict[str, np.ndarray]:
    """Link -> sphere centres in the root frame for every sample, shape=(n, k, 3) [m]."""
    model = instance.hand.model
    data = model.createData()
    fids = {lk: spheres[lk].frame_id for lk in links}
    out = {lk: np.empty((len(Q), len(spheres[lk]), 3)) for lk in links}
    for s, q in enumerate(Q):
        pin.framesForwardKinematics(model, data, q)
        for lk in links:
            M = data.oMf[fids[lk]]
            out[lk][s] = spheres[lk].centers @ np.asarray(M.rotation).T + np.asarray(M.translation)
    return out


def close_pairs(ca_: np.ndarray, ra: np.ndarray, cb: np.ndarray, rb: np.ndarray,
                threshold: float) -> list[tuple[int, int]]:
    """Sphere pairs (i of a, j of b) whose gap falls below ``threshold`` [m] in some sample.

    Only samples where the links' bounding spheres come that close are searched: elsewhere no
    pair can (each sphere lies inside its link's bounding sphere)."""
    (Ca, Ra), (Cb, Rb) = _bounding(ca_, ra), _bounding(cb, rb)
    near = np.flatnonzero(np.linalg.norm(Ca - Cb, axis=1) - Ra - Rb < threshold)
    if not len(near):
        return []
    best = np.full((ca_.shape[1], cb.shape[1]), np.inf)        # smallest squared centre distance
    step = max(1, int(4_000_000 // max(ca_.shape[1] * cb.shape[1], 1)))
    for s in range(0, len(near), step):
        A, B = ca_[near[s:s + step]], cb[near[s:s + step]]
        d2 = (np.sum(A * A, axis=2)[:, :, None] + np.sum(B * B, axis=2)[:, None, :]
              - 2.0 * (A @ B.transpose(0, 2, 1)))
        best = np.minimum(best, d2.min(axis=0))
    gap = np.sqrt(np.maximum(best, 0.0)) - ra[:, None] - rb[None, :]
    return [tuple(map(int, ij)) for ij in np.argwhere(gap < threshold)]


def _bounding(c: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, float]:
    """A link's bounding sphere per sample: centres shape=(n, 3) (the mean sphere centre) and one
    radius [m] (the farthest sphere surface from it, 1 µm larger against round-off)."""
    C = c.mean(axis=1)
    return C, float(np.max(np.linalg.norm(c[0] - C[0], axis=1) + r)) + 1e-6


class PairCache:
    """:func:`close_pairs` per link pair, kept in ``<cache root>/prune/<key>.json``, ``key`` a
    hash of everything they depend on: every sampled sphere centre (hence the hand, its sphere
    sets, the free joints and their limits), the radii, the threshold and this module's code.
    Pairs are computed on a miss; :meth:`save` writes the file when something was added. An
    unreadable file is recomputed; a read-only cache only costs time.

    ``samples``: link -> world centres, shape=(n, k, 3) [m] (:func:`world_centres`);
    ``radii``: link -> shape=(k,) [m]; ``threshold`` [m].
    """

    def __init__(self, samples: dict[str, np.ndarray], radii: dict[str, np.ndarray], threshold: float):
        self.samples, self.radii, self.threshold = samples, radii, float(threshold)
        h = hashlib.sha1(repr(self.threshold).encode())
        for lk in sorted(samples):
            h.update(lk.encode())
            h.update(np.ascontiguousarray(samples[lk]).tobytes())
            h.update(np.ascontiguousarray(radii[lk]).tobytes())
        h.update(Path(__file__).read_bytes())
        self.path = cache_dir("prune") / f"{h.hexdigest()[:20]}.json"
        self._pairs = self._load()
        self._added = False

    def pairs(self, a: str, b: str) -> list[tuple[int, int]]:
        """Sphere pairs (i of ``a``, k of ``b``) that come within the threshold in some sample."""
        key = f"{a}|{b}"
        if key not in self._pairs:
            self._pairs[key] = close_pairs(self.samples[a], self.radii[a], self.samples[b], self.radii[b],
                                           self.threshold)
            self._added = True
        return [(int(i), int(k)) for i, k in self._pairs[key]]

    def save(self) -> None:
        if not self._added:
            return
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            tmp = self.path.with_suffix(f".{os.getpid()}.tmp")
            tmp.write_text(json.dumps({k: [list(p) for p in v] for k, v in self._pairs.items()}))
            os.replace(tmp, self.path)
            self._added = False
        except OSError:
            pass

    def _load(self) -> dict:
        try:
            data = json.loads(self.path.read_text())
            if isinstance(data, dict):
                return data
        except (OSError, ValueError):
            pass
        return {}
