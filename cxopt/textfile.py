"""Reading an input file's text: one error line for a file that is missing, unreadable or not UTF-8."""

from __future__ import annotations

from pathlib import Path

from .errors import InputError


def read_text(path: str | Path, error: type[InputError]) -> str:
    """The UTF-8 text of ``path``; ``error`` (an InputError class) naming the file if it is not a
    file, cannot be read, or is not UTF-8 (with the byte and its line)."""
    path = Path(path)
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
