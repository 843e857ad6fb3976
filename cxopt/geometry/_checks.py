"""Parameter checks shared by the shapes: each failure is a GeometryError naming the key."""

from __future__ import annotations

import math

import numpy as np

from ..errors import GeometryError
from ..values import shown


def positive(source: str, key: str, value) -> float:
    """``value`` as a finite float > 0, else GeometryError(source, key, ...)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise GeometryError(source, key, f"must be a number, got {value!r}")
    v = _float(source, key, value)
    if v <= 0.0:
        raise GeometryError(source, key, f"must be > 0, got {v:g}")
    return v


def finite(source: str, key: str, value) -> float:
    """``value`` as a finite float, else GeometryError."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise GeometryError(source, key, f"must be a number, got {value!r}")
    return _float(source, key, value)


def _float(source: str, key: str, value) -> float:
    """A number ``value`` as a finite float, else GeometryError (an integer no float holds too)."""
    try:
        v = float(value)
    except OverflowError:
        raise GeometryError(source, key, f"must be a finite number, got {shown(value)}") from None
    if not math.isfinite(v):
        raise GeometryError(source, key, f"must be a finite number, got {v}")
    return v


def array(source: str, key: str, value, shape: tuple) -> np.ndarray:
    """``value`` as a finite float array of ``shape`` (``-1`` = any length), else GeometryError."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise GeometryError(source, key, f"must be numbers of shape {_fmt(shape)}") from None
    except OverflowError:               # an integer no float holds
        raise GeometryError(source, key, "must be finite numbers (an integer is too large for a float)") from None
    if a.ndim != len(shape) or any(s != -1 and s != n for s, n in zip(shape, a.shape)):
        raise GeometryError(source, key, f"must have shape {_fmt(shape)}, got {_fmt(a.shape)}")
    if not np.all(np.isfinite(a)):
        raise GeometryError(source, key, "must be finite (no NaN or inf)")
    return a


def positive_vector(source: str, key: str, value, n: int) -> np.ndarray:
    """``value`` as ``n`` finite floats > 0, else GeometryError."""
    a = array(source, key, value, (n,))
    if np.any(a <= 0.0):
        raise GeometryError(source, key, f"every entry must be > 0, got {a.tolist()}")
    return a


def _fmt(shape) -> str:
    return "(" + ", ".join("N" if s == -1 else str(s) for s in shape) + ")"
