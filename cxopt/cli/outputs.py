"""Output paths of the commands: checked before the work starts, written with one-line errors.

Every command that writes a file or a folder checks its path with :func:`check_file` or
:func:`check_folder` before any long computation (a bad path is an :class:`InputError`: one
line, exit code 2) and writes it inside :func:`writing`, which turns an ``OSError`` that still
happens (the disk filled up, the folder went away) into the same kind of error.
"""

from __future__ import annotations

import tempfile
from contextlib import contextmanager
from pathlib import Path

from ..errors import InputError
from ..textfile import usable_path


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc)


def _named(path: str | Path, flag: str) -> Path:
    """``path`` as a :class:`Path`: InputError naming ``flag`` if it is empty (``--out ""``, which
    would be the current folder), holds a NUL byte or is refused by the system (a name too long)."""
    if not str(path):
        raise InputError(flag, "", "must not be empty (give a file or folder name)")
    return usable_path(path, InputError, None, flag)


def _probe(folder: Path, flag: str, shown: Path, where: str) -> None:
    """A file can be created in ``folder`` (the only reliable test: as root, ``os.access`` says
    yes to /proc); InputError naming ``flag`` else."""
    try:
        with tempfile.TemporaryFile(dir=folder, prefix=".cxopt-probe-"):
            pass
    except OSError as exc:
        raise InputError(shown, flag, f"cannot write {where} ({_reason(exc)})") from None


def _existing_ancestor(path: Path, flag: str, shown: Path) -> Path:
    """The nearest existing ancestor of ``path``, which must be a writable folder."""
    parent = path.parent
    while not parent.exists():
        if parent == parent.parent:
            break
        parent = parent.parent
    if not parent.is_dir():
        raise InputError(shown, flag, f"cannot write: {parent} is a file, not a folder")
    _probe(parent, flag, shown, f"in {parent}")
    return parent


def check_file(path: str | Path, flag: str, suffixes: tuple[str, ...] = (), *, ignore_case: bool = False,
               replaced: bool = False) -> Path:
    """``path`` as a :class:`Path` if a command can write it (creating missing folders):
    ``suffixes`` (when given) allowed endings; not a folder; an existing file writable, unless
    ``replaced`` (the writer puts a new file in its place, as :func:`cxopt.grasp.write_grasps`
    does: only the folder must be writable); the nearest existing folder above it writable.
    Creates nothing. InputError naming ``flag`` else (an empty path too)."""
    path = _named(path, flag)
    suffix = path.suffix.lower() if ignore_case else path.suffix
    if suffixes and suffix not in suffixes:
        raise InputError(path, flag, f"must end in {' or '.join(suffixes)}")
    if path.is_dir():
        raise InputError(path, flag, "is a folder, not a file")
    if path.exists() and not replaced:
        try:
            with open(path, "ab"):          # writable, and left as it is
                pass
        except OSError as exc:
            raise InputError(path, flag, f"cannot write ({_reason(exc)})") from None
    _existing_ancestor(path, flag, path)
    return path


def check_folder(path: str | Path, flag: str) -> Path:
    """``path`` as a :class:`Path` if a command can write files into it: an existing writable
    folder, or a missing one whose nearest existing ancestor is a writable folder. Creates
    nothing. InputError naming ``flag`` else (an empty path too)."""
    path = _named(path, flag)
    if path.exists() and not path.is_dir():
        raise InputError(path, flag, "is a file, not a folder")
    if path.is_dir():
        _probe(path, flag, path, "in it")
        return path
    _existing_ancestor(path, flag, path)
    return path


@contextmanager
def writing(path: str | Path, flag: str):
    """Run the block that writes ``path``; an ``OSError`` becomes an InputError naming ``flag``."""
    try:
        yield
    except OSError as exc:
        raise InputError(path, flag, f"cannot write ({_reason(exc)})") from None


def write_text(path: str | Path, text: str, flag: str) -> Path:
    """Write ``text`` to ``path`` (folders created), inside :func:`writing`."""
    path = Path(path)
    with writing(path, flag):
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return path


__all__ = ["check_file", "check_folder", "write_text", "writing"]
