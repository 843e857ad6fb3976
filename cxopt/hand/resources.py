"""Locate hand files shipped by installed packages (``package://`` URIs)."""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

from ..errors import HandError
from ..textfile import usable_path


def cmeel_share_dirs() -> list[Path]:
    """``share`` folders of cmeel-packaged distributions (Pinocchio, example-robot-data, ...)."""
    dirs: list[Path] = []
    for dist in ("example-robot-data", "pin"):
        try:
            base = Path(importlib.metadata.distribution(dist).locate_file(""))
        except importlib.metadata.PackageNotFoundError:
            continue
        share = base / "cmeel.prefix" / "share"
        if share.is_dir() and share not in dirs:
            dirs.append(share)
    return dirs


def resolve_package_uri(uri: str, package_dirs: list[Path] = (), source: str | Path | None = None) -> Path:
    """Resolve ``package://NAME/rel/path`` against ``package_dirs`` and installed share folders.

    Raises :class:`HandError` (naming ``source`` and the key ``urdf``) when nothing matches.
    """
    rest = uri.removeprefix("package://")
    for base in [*package_dirs, *cmeel_share_dirs()]:
        candidate = usable_path(Path(base) / rest, HandError, source or uri, "urdf")
        if candidate.is_file():
            return candidate
    raise HandError(source or uri, "urdf", f"cannot find {uri} in any package folder "
                    "(is the package that ships it installed? e.g. pip install example-robot-data)")


def allegro_urdf_path() -> Path:
    """The Allegro right-hand URDF of the installed ``example-robot-data`` package."""
    return resolve_package_uri(
        "package://example-robot-data/robots/allegro_hand_description/urdf/allegro_right_hand.urdf",
        source="allegro")
