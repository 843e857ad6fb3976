"""Settings read from environment variables: a bad value is an :class:`~cxopt.errors.InputError`
naming the variable (the CLI prints it on one line and exits with 2)."""

from __future__ import annotations

import os

from .errors import InputError


def positive_int(name: str, default: int) -> int:
    """``$name`` as a whole number >= 1 (``default`` when unset or empty); InputError naming
    the variable otherwise."""
    text = os.environ.get(name, "").strip()
    if not text:
        return default
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise InputError(name, "", f"must be a whole number >= 1, got {text[:40]!r}")
    return value
