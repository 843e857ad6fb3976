"""The content digest of a batch task: what, besides their names, its instance and formulation hold.

A task's key (:mod:`cxopt.batch.tasks`) names its instance and formulation; :func:`content_digest`
adds their content, so a file edited in place gives new tasks instead of reusing lines solved
for the old content. It is :data:`LENGTH` hex digits of SHA-256 over, in this order:

* the formulation's settings (:attr:`~cxopt.nlp.formulation.Formulation.settings_key`);
* the instance file, parsed (comments and layout do not count);
* the hand's spec file, parsed (when the hand has one), and its URDF's bytes;
* the bytes of each mesh file of a payload or obstacle, then of the URDF's collision geometry.

``name`` and ``description`` of the parsed files are labels, left out. No path is hashed (the
relative paths written in the files are content), so a shipped instance and formulation have
the same digest in any checkout, on any machine with the same packages. cxopt's own code is not
part of it: a new version reuses the lines of an older one (with a digest) as they are.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from ..errors import HandError, InputError, InstanceError
from ..tomlread import load_toml

LENGTH = 12
LABELS = ("name", "description")


def content_digest(instance, formulation) -> str:
    """The digest (see the module doc) of a loaded :class:`~cxopt.instance.Instance` and
    :class:`~cxopt.nlp.formulation.Formulation`; an unreadable file is an ``InputError`` naming it."""
    h = hashlib.sha256()
    for part in _parts(instance, formulation):
        h.update(len(part).to_bytes(8, "little"))   # length-prefixed: no two part lists hash alike
        h.update(part)
    return h.hexdigest()[:LENGTH]


def _parts(instance, formulation) -> list[bytes]:
    if instance.path is None:
        raise InstanceError(instance.name, "", "a batch needs an instance loaded from a file (its content is the key)")
    hand = instance.hand
    parts = [formulation.settings_key.encode(), _toml(Path(instance.path), InstanceError)]
    if hand.spec.source is not None:
        parts.append(_toml(Path(hand.spec.source), HandError))
    parts.append(_bytes(hand.urdf_path, HandError))
    parts += [_bytes(f, InstanceError) for f in _mesh_files(instance)]
    return parts


def _toml(path: Path, error: type[InputError]) -> bytes:
    """A TOML file's content without its labels, as canonical JSON."""
    data = {k: v for k, v in load_toml(path, error).items() if k not in LABELS}
    return json.dumps(data, sort_keys=True, default=str).encode()


def _bytes(path: Path, error: type[InputError]) -> bytes:
    try:
        return Path(path).read_bytes()
    except OSError as exc:
        raise error(path, "", f"cannot read ({exc.strerror or exc})") from None


def _mesh_files(instance) -> list[Path]:
    """The mesh files of the payloads and obstacles, then of the hand's collision geometry
    (Pinocchio names primitives ``BOX``, ``SPHERE``…: not files), in file order, each once."""
    from ..geometry.mesh import TriangleMesh

    shapes = [p.shape for p in instance.payloads] + [o.shape for o in instance.obstacles]
    files = [s.path for s in shapes if isinstance(s, TriangleMesh)]
    for g in instance.hand.collision_model.geometryObjects:
        if Path(g.meshPath).is_absolute() and Path(g.meshPath).is_file():
            files.append(Path(g.meshPath))
    return list(dict.fromkeys(Path(f).resolve() for f in files))
