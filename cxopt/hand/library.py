"""The shipped hands, by name, and loading a hand from a spec or a bare URDF."""

from __future__ import annotations

import re
from functools import lru_cache
from pathlib import Path

from .. import paths
from ..errors import HandError
from ..textfile import usable_path
from .model import HandModel
from .spec import HandSpec, read_hand_spec

DATA = Path(__file__).parent / "data"
SHIPPED = {"utah_mit": DATA / "utah_mit" / "utah_mit.toml", "allegro": DATA / "allegro" / "allegro.toml"}
_PARAMETRIC = re.compile(r"parametric_(\d+)x(\d+)$")


def hand_names() -> list[str]:
    """Names accepted by :func:`load_hand` (``parametric_NxM`` for any N fingers, M joints)."""
    return [*SHIPPED, "parametric_NxM"]


def _parametric_spec(n_fingers: int, n_joints: int, source) -> Path:
    from .generator import parametric_hand, write_hand

    if not (1 <= n_fingers <= 8 and 1 <= n_joints <= 8):
        raise HandError(source, "hand", "parametric_NxM needs 1 <= N, M <= 8")
    name = f"parametric_{n_fingers}x{n_joints}"
    shipped = DATA / name / f"{name}.toml"
    if shipped.is_file():
        return shipped
    return write_hand(parametric_hand(n_fingers, n_joints), paths.cache_dir("hands") / name)


def _load_cached(spec_path: Path) -> HandModel:
    """The model of a spec file, built once per process while the spec and its URDF are
    unchanged (a file edited in place, by size or modification time, is read again)."""
    spec = read_hand_spec(spec_path)
    return _model(spec_path, _stamp(spec_path), _stamp(spec.urdf))


def _stamp(path: Path) -> tuple[int, int] | None:
    try:
        st = Path(path).stat()
    except OSError:
        return None          # HandModel names the missing file
    return st.st_mtime_ns, st.st_size


@lru_cache(maxsize=32)
def _model(spec_path: Path, spec_stamp, urdf_stamp) -> HandModel:
    return HandModel(read_hand_spec(spec_path))


def shipped_urdf(name: str) -> Path | None:
    """The URDF of shipped hand ``name`` (``utah_mit``, ``allegro``, ``parametric_NxM``) on this
    machine, or None for any other name."""
    if name not in SHIPPED and not _PARAMETRIC.match(name):
        return None
    try:
        return Path(load_hand(name).urdf_path)
    except HandError:
        return None


def load_hand(hand: str | Path, source: str | Path | None = None) -> HandModel:
    """A hand by shipped name (``utah_mit``, ``allegro``, ``parametric_NxM``), spec TOML or URDF.

    Models loaded from a spec are cached per process (they are read-only once built) while
    the spec and its URDF are unchanged on disk (mesh files the URDF names are not checked: an
    edited collision mesh is read by a new process).
    """
    text = str(hand)
    if text in SHIPPED:
        return _load_cached(SHIPPED[text])
    if m := _PARAMETRIC.match(text):
        return _load_cached(_parametric_spec(int(m[1]), int(m[2]), source))
    path = usable_path(hand, HandError, source, "hand")
    if path.suffix == ".toml":
        if not path.is_file():
            raise HandError(source or path, "hand", f"hand spec not found: {path}")
        return _load_cached(path.resolve())
    if path.suffix == ".urdf":
        if not path.is_file():
            raise HandError(source or path, "hand", f"URDF not found: {path}")
        return HandModel(HandSpec(name=path.stem, urdf=path.resolve()))
    raise HandError(source or text, "hand",
                    f"unknown hand {text!r}: give one of {', '.join(hand_names())}, a .toml spec or a .urdf")
