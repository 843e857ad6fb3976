"""Reading an input file: one error line for a path no file can have, for a file that is missing,
unreadable or not UTF-8, and for JSON that is not valid or not valid Unicode text."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from .errors import InputError


def usable_path(path: str | Path, error: type[InputError], source: str | Path | None = None, key: str = "") -> Path:
    """``path`` as a :class:`Path` if the system can look it up (whether or not it exists):
    ``error`` (an InputError class) naming ``source`` and ``key`` (without ``source``: the path
    itself) if it holds a NUL byte or the system refuses it (a name too long, a folder on the
    way that cannot be searched, a symbolic link loop). Checking a user's path with it first
    keeps ``is_file()`` and ``resolve()`` from raising."""
    path = Path(path)
    where, what = (path, "") if source is None else (source, f"{path}: ")
    if "\x00" in str(path):
        raise error(where, key, f"{what}a path cannot hold a NUL byte")
    try:
        path.stat()
    except (FileNotFoundError, NotADirectoryError):
        pass
    except OSError as exc:
        raise error(where, key, f"{what}{exc.strerror or exc}") from None
    return path


def read_text(path: str | Path, error: type[InputError]) -> str:
    """The UTF-8 text of ``path``; ``error`` (an InputError class) naming the file if no file
    can have that name (:func:`usable_path`), it is not a file, cannot be read, or is not
    UTF-8 (with the byte and its line)."""
    path = usable_path(path, error)
    if not path.is_file():
        raise error(path, "", "is a directory, not a file" if path.is_dir() else "file not found")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise error(path, "", f"cannot read ({exc.strerror or exc})") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise error(path, "", f"not UTF-8 text (byte 0x{data[exc.start]:02x} on line {line})") from None


_SURROGATE_ESCAPE = re.compile(r"\\u[dD][89a-fA-F]")    # how JSON writes a UTF-16 surrogate


def parse_json(text: str, path: str | Path, error: type[InputError], key: str = "") -> Any:
    """``text`` (the content of ``path``, or of its line ``key``) as JSON; ``error`` naming
    ``path`` and ``key`` (without ``key``: the line of the fault) if it is not valid JSON, is
    nested too deeply for the parser, or holds a string that is not valid Unicode text (a lone
    UTF-16 surrogate, ``"\\ud800"``: named by its key inside, e.g. ``objects[0].name``), or
    has an object with a key twice (the reader would keep the last one silently)."""
    try:
        data = json.loads(text, object_pairs_hook=_unique_keys)
    except _DuplicateKey as exc:
        raise error(path, key, f"an object has the key {exc.args[0]!r} twice") from None
    except json.JSONDecodeError as exc:
        raise error(path, key or f"line {exc.lineno}", f"not valid JSON ({exc.msg})") from None
    except RecursionError:
        raise error(path, key, "nested too deeply (more levels of lists and objects than the reader takes)") from None
    except ValueError:              # Python reads no integer of more than 4300 digits
        raise error(path, key, "holds an integer of more than 4300 digits") from None
    if _SURROGATE_ESCAPE.search(text):
        bad = surrogate_key(data)
        if bad is not None:
            where = f"{key}: {bad}" if key and bad else key or bad
            raise error(path, where, "not valid Unicode text (a lone UTF-16 surrogate such as \\ud800)")
    return data


class _DuplicateKey(ValueError):
    """An object of a JSON text with a key twice (``args[0]``)."""


def _unique_keys(pairs: list) -> dict:
    """A JSON object's (key, value) pairs as a dict; :class:`_DuplicateKey` if a key repeats."""
    out = dict(pairs)
    if len(out) != len(pairs):
        seen = set()
        raise _DuplicateKey(next(k for k, _ in pairs if k in seen or seen.add(k)))
    return out


def surrogate_key(data: Any) -> str | None:
    """The dotted key (``objects[0].name``; ``""``: ``data`` itself) of the first string in
    ``data`` (values and object keys, depth first) holding a lone surrogate, None if none does."""
    stack = [(data, "")]
    while stack:                    # no recursion: the data may be as deep as the parser allows
        value, key = stack.pop()
        if isinstance(value, str):
            if not _encodes(value):
                return key
        elif isinstance(value, dict):
            items = [(f"{key}.{k}" if key else k, k, v) for k, v in value.items()]
            bad = next((name for name, k, _ in items if not _encodes(k)), None)
            if bad is not None:
                return bad
            stack.extend((v, name) for name, _, v in reversed(items))
        elif isinstance(value, list):
            stack.extend((v, f"{key}[{i}]") for i, v in reversed(list(enumerate(value))))
    return None


def _encodes(text: str) -> bool:
    try:
        text.encode("utf-8")
        return True
    except UnicodeEncodeError:
        return False
