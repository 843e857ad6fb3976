"""Hand spec: a small TOML file beside a URDF naming fingers, contact links and frozen joints.

```toml
name = "utah_mit"
urdf = "utah_mit.urdf"          # relative to this file, or absolute
root = "palm"                   # optional: the URDF's root link by default
contact_links = ["thumb_distal", "palm"]   # optional: every link with collision geometry
[fingers]                       # optional: found from the link tree when absent
thumb = ["thumb_roll_link", "thumb_proximal", "thumb_medial", "thumb_distal", "thumb_tip"]
[frozen]                        # optional: joint name -> value [deg]
```
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..errors import HandError
from ..textfile import usable_path
from ..tomlread import load_toml
from ..values import is_finite
from .resources import resolve_package_uri

_KEYS = {"name", "urdf", "root", "contact_links", "fingers", "frozen", "package_dirs", "description"}


@dataclass(frozen=True)
class HandSpec:
    """What a hand spec file says; every field but ``urdf`` is optional."""

    name: str
    urdf: Path
    source: Path | None = None
    root: str | None = None
    fingers: dict[str, list[str]] | None = None
    contact_links: list[str] | None = None
    frozen_deg: dict[str, float] = field(default_factory=dict)
    package_dirs: list[Path] = field(default_factory=list)
    description: str = ""


def _str_list(path, key, value, links: bool = False) -> list[str]:
    """``value`` as a list of strings; ``links``: a non-empty list of non-empty link names."""
    what = "link names" if links else "strings"
    if not isinstance(value, list) or not all(isinstance(v, str) and (v or not links) for v in value):
        raise HandError(path, key, f"must be a list of {what}")
    if links and not value:
        raise HandError(path, key, "is empty: give at least one link name")
    return list(value)



def read_hand_spec(path: str | Path) -> HandSpec:
    """Read and validate a hand spec TOML file; raises :class:`HandError` naming the key."""
    path = usable_path(path, HandError)
    if not path.is_file():
        raise HandError(path, "", "hand spec file not found")
    data = load_toml(path, HandError)
    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise HandError(path, unknown[0], f"unknown key (allowed: {', '.join(sorted(_KEYS))})")
    if not isinstance(data.get("urdf"), str):
        raise HandError(path, "urdf", "missing or not a string (path of the URDF)")
    pkgs = [usable_path(path.parent / p, HandError, path, f"package_dirs[{i}]")      # (an absolute p: itself)
            for i, p in enumerate(_str_list(path, "package_dirs", data.get("package_dirs", [])))]
    if data["urdf"].startswith("package://"):
        urdf = resolve_package_uri(data["urdf"], pkgs, source=path)
    else:
        urdf = usable_path(path.parent / data["urdf"], HandError, path, "urdf")
    fingers = None
    if "fingers" in data:
        if not isinstance(data["fingers"], dict) or not data["fingers"]:
            raise HandError(path, "fingers", "must be a non-empty table finger -> list of links")
        fingers = {k: _str_list(path, f"fingers.{k}", v, links=True)
                   for k, v in data["fingers"].items()}
    contact = None
    if "contact_links" in data:         # empty: a hand that may touch nothing cannot grasp
        contact = _str_list(path, "contact_links", data["contact_links"], links=True)
    if not isinstance(data.get("frozen", {}), dict):
        raise HandError(path, "frozen", "must be a table joint name -> value [deg]")
    frozen = {}
    for k, v in data.get("frozen", {}).items():
        if not is_finite(v):
            raise HandError(path, f"frozen.{k}", "must be a finite number [deg]")
        frozen[k] = float(v)
    name = data.get("name", path.stem)
    if not isinstance(name, str) or not name:
        raise HandError(path, "name", "must be a non-empty string")
    root = data.get("root")
    if root is not None and not isinstance(root, str):
        raise HandError(path, "root", "must be a string (a link name)")
    if not isinstance(data.get("description", ""), str):
        raise HandError(path, "description", "must be a string")
    return HandSpec(name=name, urdf=urdf, source=path, root=root, fingers=fingers,
                    contact_links=contact, frozen_deg=frozen, package_dirs=pkgs,
                    description=data.get("description", ""))
