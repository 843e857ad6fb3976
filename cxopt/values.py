"""Values of user input as the checks and the one-line messages need them.

A TOML or JSON integer may be far larger than any float (``1`` and 400 zeros is valid in both):
:func:`is_finite` says no to it instead of raising ``OverflowError``, and :func:`shown` writes
it as "an integer of 401 digits" instead of printing every digit. :func:`printable` escapes
what would break a message's one line or not print at all (a NUL byte, a newline, a
right-to-left override, a lone surrogate), :func:`name_problem` says why a name that appears
in output lines cannot be one.
"""

from __future__ import annotations

import math
import numbers
import unicodedata

SHOWN_DIGITS = 20          # an integer of more digits is shown by its count of digits
# [m] the largest coordinate of a position, a plane's offset or a polytope's vertex in an instance
# or a grasp file (in the hand's frame or a payload's): no hand reaches that far, and the hold
# test's millimetre displacements must stay resolvable (at 1e20 m a double moves by nothing: a
# payload there "held")
MAX_LENGTH = 100.0


def reach_problem(coordinate: float, origin: str = "") -> str | None:
    """Why a coordinate [m] cannot be (None if it can): beyond ±:data:`MAX_LENGTH` (of the
    hand's frame, or of ``origin``, e.g. " of the payload's origin")."""
    if abs(coordinate) <= MAX_LENGTH:
        return None
    return f"must be within ±{MAX_LENGTH:g} m{origin} (no hand reaches farther), got {coordinate:g}"


def whole_number_problem(value, lo: int, hi: int | None = None) -> str | None:
    """Why ``value`` is no whole number from ``lo`` to ``hi`` (None: no upper end; a bool or a
    float is not one), or None if it is one (an ``int`` or a NumPy integer)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        return f"must be a whole number >= {lo}, got {value!r}"
    if value < lo:
        return f"must be >= {lo}, got {value}"
    if hi is not None and value > hi:
        return f"must be at most {hi}, got {value}"
    return None


def is_finite(x) -> bool:
    """``x`` is a number (an int or a float, not a bool) that a float holds finitely."""
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return False
    try:
        return math.isfinite(x)
    except OverflowError:               # an int beyond the largest float
        return False


def shown(value) -> str:
    """``value`` as a message shows it: its ``repr``, an integer of more than
    :data:`SHOWN_DIGITS` digits as ``an integer of N digits`` (in a list too)."""
    if isinstance(value, list):
        return "[" + ", ".join(map(shown, value)) + "]"
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10 ** SHOWN_DIGITS:
        try:
            digits = len(str(abs(value)))
        except ValueError:              # beyond Python's int-to-text limit (4300 digits)
            return "an integer of more than 4300 digits"
        return f"{'a negative' if value < 0 else 'an'} integer of {digits} digits"
    return repr(value)


def hidden(c: str) -> bool:
    """``c`` is not printable text: a control or format character, a lone surrogate, an
    unassigned or private-use code point (Unicode category C*), a line or paragraph separator."""
    return unicodedata.category(c)[0] == "C" or unicodedata.category(c) in ("Zl", "Zp")


def printable(text: str) -> str:
    """``text`` with every :func:`hidden` character escaped as ``repr`` writes it (``\\x00``,
    ``\\n``, ``\\u202e``, ``\\udcff``): one line that prints anywhere."""
    if text.isprintable():              # the common case, fast (isprintable hides spaces but " ")
        return text
    return "".join(repr(c)[1:-1] if hidden(c) else c for c in text)


def name_problem(name: str, max_length: int | None = None) -> str | None:
    """Why ``name`` cannot name a thing in output lines (None if it can): empty or blank, longer
    than ``max_length`` characters (when given), or holding a :func:`hidden` character."""
    if not name.strip():
        return "must not be empty"
    if max_length is not None and len(name) > max_length:
        return f"must be at most {max_length} characters, got {len(name)}"
    if any(hidden(c) for c in name):
        return f"must not hold control or format characters (a newline, a text direction mark, ...), got {name!r}"
    return None


def solid_name_problem(name: str, payload: bool) -> str | None:
    """Why ``name`` cannot name a payload (``payload``) or an obstacle, of an instance or a
    grasp file (None if it can): :func:`name_problem`'s reasons, and a payload's ``"hand"`` (an
    obstacle's ``frame = "hand"`` is the hand's root)."""
    if payload and name == "hand":
        return "must not be 'hand' (an obstacle's frame = \"hand\" is the hand's root)"
    return name_problem(name)
