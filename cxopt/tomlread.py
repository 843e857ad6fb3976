"""Strict reading of TOML tables: every key checked, every error naming file and key."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from .errors import InputError
from .textfile import read_text
from .values import is_finite, reach_problem, shown


def load_toml(path: Path, error: type[InputError]) -> dict:
    """Parse a TOML file; a missing or malformed file (or one nested deeper than the parser
    goes) raises ``error`` naming it."""
    text = read_text(path, error)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(path, "", f"not valid TOML ({exc})") from None
    except RecursionError:
        raise error(path, "", "nested too deeply (more levels of arrays and tables than the reader takes)") from None
    except ValueError:              # Python reads no integer of more than 4300 digits
        raise error(path, "", "holds an integer of more than 4300 digits") from None


class Table:
    """A TOML table being read: knows its file, its dotted prefix and the keys allowed in it."""

    def __init__(self, data: Any, path: Path, prefix: str, error: type[InputError]):
        self.path, self.prefix, self.error = path, prefix, error
        if not isinstance(data, dict):
            raise error(path, prefix, "must be a table")
        self.data = data

    def key(self, name: str) -> str:
        return f"{self.prefix}.{name}" if self.prefix else name

    def fail(self, name: str, problem: str):
        raise self.error(self.path, self.key(name), problem)

    def allow(self, *names: str) -> None:
        """Reject any key not in ``names``."""
        for k in self.data:
            if k not in names:
                self.fail(k, f"unknown key (allowed here: {', '.join(names)})")

    def has(self, name: str) -> bool:
        return name in self.data

    def str(self, name: str, default: Any = ..., choices: tuple[str, ...] | None = None) -> str:
        value = self._get(name, default)
        if not isinstance(value, str):
            self.fail(name, f"must be a string, got {type(value).__name__}")
        if choices is not None and value not in choices:
            self.fail(name, f"must be one of {', '.join(choices)}, got {value!r}")
        return value

    def num(self, name: str, default: Any = ..., *, positive=False, nonnegative=False) -> float:
        value = self._get(name, default)
        return self._check_num(name, value, positive, nonnegative)

    def vec(self, name: str, length: int | None = None, default: Any = ..., *, positive=False,
            reach: bool = False) -> list[float]:
        """A list of numbers (``length`` of them when given; each > 0 if ``positive``; each a
        coordinate within :data:`~cxopt.values.MAX_LENGTH` [m] if ``reach``)."""
        value = self._get(name, default)
        if not isinstance(value, list):
            self.fail(name, f"must be a list of numbers, got {type(value).__name__}")
        if length is not None and len(value) != length:
            self.fail(name, f"must have {length} numbers, got {len(value)}")
        out = []
        for i, v in enumerate(value):
            out.append(self._check_num(f"{name}[{i}]", v, positive, False))
            if reach and (problem := reach_problem(out[-1])):
                self.fail(f"{name}[{i}]", problem)
        return out

    def str_list(self, name: str, default: Any = ...) -> list[str]:
        value = self._get(name, default)
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            self.fail(name, "must be a list of strings")
        return list(value)

    def table(self, name: str, default: Any = ...) -> "Table":
        return Table(self._get(name, default), self.path, self.key(name), self.error)

    def tables(self, name: str) -> list["Table"]:
        value = self._get(name, [])
        if not isinstance(value, list):
            self.fail(name, "must be an array of tables ([[...]])")
        return [Table(v, self.path, f"{self.key(name)}[{i}]", self.error) for i, v in enumerate(value)]

    def _get(self, name: str, default: Any) -> Any:
        if name in self.data:
            return self.data[name]
        if default is ...:
            self.fail(name, "missing")
        return default

    def _check_num(self, name, value, positive, nonnegative) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(name, f"must be a number, got {type(value).__name__}")
        if not is_finite(value):         # NaN, inf, or an integer no float holds
            self.fail(name, f"must be a finite number, got {shown(value)}")
        if positive and value <= 0:
            self.fail(name, f"must be > 0, got {value}")
        if nonnegative and value < 0:
            self.fail(name, f"must be >= 0, got {value}")
        return float(value)
