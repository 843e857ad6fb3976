"""Which self-collision spheres can matter: kept by sampling the free joints' box.

Like an SRDF's "never in collision" pairs found by random sampling (MoveIt's setup assistant),
a sphere of one link is kept against another link only if, in some sampled configuration, it
comes within ``margin + distance`` of one of that link's spheres. This is a heuristic: the exact self-collision test
of the verification step is what guarantees the result.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin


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


def close_spheres(ca_: np.ndarray, ra: np.ndarray, cb: np.ndarray, rb: np.ndarray,
                  threshold: float) -> np.ndarray:
    """Indices of the spheres of link a whose gap to some sphere of link b,
    |c_a,i − c_b,j| − r_i − r_j, falls below ``threshold`` [m] in some sample;
    ``ca_`` shape=(n, ka, 3), ``cb`` shape=(n, kb, 3) (from :func:`world_centres`)."""
    return np.array(sorted({i for i, _ in close_pairs(ca_, ra, cb, rb, threshold)}), dtype=int)


def close_pairs(ca_: np.ndarray, ra: np.ndarray, cb: np.ndarray, rb: np.ndarray,
                threshold: float) -> list[tuple[int, int]]:
    """Sphere pairs (i of a, j of b) whose gap falls below ``threshold`` [m] in some sample."""
    best = np.full((ca_.shape[1], cb.shape[1]), np.inf)
    step = max(1, int(4_000_000 // max(ca_.shape[1] * cb.shape[1], 1)))
    a2 = np.einsum("nia,nia->ni", ca_, ca_)
    b2 = np.einsum("nja,nja->nj", cb, cb)
    for s in range(0, len(ca_), step):
        sl = slice(s, s + step)
        d2 = a2[sl, :, None] + b2[sl, None, :] - 2.0 * np.einsum("nia,nja->nij", ca_[sl], cb[sl])
        best = np.minimum(best, np.sqrt(np.maximum(d2, 0.0)).min(axis=0))
    gap = best - ra[:, None] - rb[None, :]
    return [tuple(map(int, ij)) for ij in np.argwhere(gap < threshold)]
