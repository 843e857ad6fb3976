"""What callers pass to :meth:`NLP.solve <cxopt.nlp.solve.NLP.solve>`: a start (and the
proximity term's reference) as NLP variables, and the distance rows' offsets, each checked: a bad
one is an :class:`~cxopt.errors.InputError` naming the argument."""

from __future__ import annotations

import math

import numpy as np

from ..configuration import checked_state
from ..errors import InputError
from .result import NLPResult


def start_vector(nlp, x0, key: str = "x0") -> np.ndarray:
    """Configuration variables, shape=(n,), from a Configuration, (q, poses), a CX-space
    vector (:class:`~cxopt.cxspace.CXSpace` coordinates), an NLP ``x`` or an NLPResult
    (q shape=(nq,) [rad], poses one (position [m] shape=(3,), quaternion [w, x, y, z]) per
    payload). Anything else is an :class:`InputError` under ``key``."""
    sym = nlp.problem.sym
    inst = nlp.instance
    if isinstance(x0, NLPResult):
        return np.asarray(x0.x, float).copy()
    if hasattr(x0, "q") and hasattr(x0, "poses"):
        q, poses = x0.q, x0.poses
    elif isinstance(x0, tuple) and len(x0) == 2:
        q, poses = x0
    else:
        from ..cxspace import CXSpace

        v = _floats(x0, key, "a configuration")
        space = CXSpace(inst)
        if v.shape == (sym.n,) and (space.dim != sym.n or not any(p.free_rotation for p in inst.payloads)):
            return v.copy()
        if v.shape == (space.dim,):
            q, poses = space.split(v)
        else:
            raise InputError(None, key, f"expected {space.dim} CX coordinates or {sym.n} NLP variables, "
                                        f"got {_described(x0)}")
    q, poses = checked_state(inst, q, poses, key)
    names = [p.name for p in inst.payloads]
    out = np.zeros(sym.n)
    for k, var in enumerate(sym.variables):
        if var.kind == "joint":
            out[k] = q[var.index]
        else:
            t, quat = poses[names.index(var.owner)]
            out[k] = (t if var.kind == "position" else quat / np.linalg.norm(quat))[var.index]
    return out


def check_offsets(nlp, offsets) -> None:
    """An :class:`InputError` unless ``offsets`` is None or maps (link of the hand, payload
    name) to a finite δ [m]."""
    if offsets is None:
        return
    if not isinstance(offsets, dict):
        raise InputError(None, "offsets", f"must be a dict (link, payload name) -> δ [m], got {type(offsets).__name__}")
    links = set(nlp.instance.hand.links)
    for key, delta in offsets.items():
        if not (isinstance(key, tuple) and len(key) == 2 and key[0] in links):
            raise InputError(None, "offsets", f"{key!r}: keys are (link of hand {nlp.instance.hand.name}, "
                                              "payload name) pairs")
        nlp.payload_row(*key)                      # an unknown payload is an InputError there
        if isinstance(delta, bool) or not isinstance(delta, (int, float, np.floating, np.integer)) \
                or not math.isfinite(delta):
            raise InputError(None, "offsets", f"{key!r}: δ must be a finite number [m], got {delta!r}")


def _floats(value, key: str, what: str) -> np.ndarray:
    """``value`` as a float array flattened to one dimension, finite; else an
    :class:`InputError` under ``key``."""
    try:
        v = np.asarray(value, float)
    except (TypeError, ValueError):
        raise InputError(None, key, f"expected {what} (numbers), got {_described(value)}") from None
    v = v.reshape(-1) if v.ndim != 1 else v
    if not np.all(np.isfinite(v)):
        raise InputError(None, key, f"{what} must be finite numbers")
    return v


def _described(value) -> str:
    """A short description of a value for an error line: its shape, or its type."""
    shape = getattr(value, "shape", None)
    if shape is not None:
        return f"shape {tuple(shape)}"
    return f"{type(value).__name__} of {len(value)}" if isinstance(value, (list, tuple)) else type(value).__name__
