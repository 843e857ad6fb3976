"""The cxopt exception tree.

Every error cxopt raises on purpose derives from :class:`CxoptError`. Errors about user input
carry the file, the key and the problem, so the CLI can print one clear line and exit with 2.
"""

from __future__ import annotations

from pathlib import Path

from .values import printable


class CxoptError(Exception):
    """Base class of every cxopt error."""


class InputError(CxoptError):
    """Bad user input: a file, the key inside it and what is wrong with it; the message is one
    printable line (a NUL byte, a newline or a lone surrogate in a name or a path is escaped).

    Attributes:
        path: the offending file (or a name when there is no file).
        key: dotted key inside the file (``"payloads[0].size"``), or ``""`` for the whole file.
        problem: what is wrong, in a few words.
    """

    exit_code = 2

    def __init__(self, path: str | Path | None, key: str, problem: str):
        self.path = str(path) if path is not None else "<input>"
        self.key = key
        self.problem = problem
        where = f"{self.path}: {key}" if key else self.path
        super().__init__(printable(f"{where}: {problem}"))


class InstanceError(InputError):
    """An instance file (TOML) is malformed or inconsistent."""


class HandError(InputError):
    """A URDF or hand spec cannot be loaded or is inconsistent."""


class GeometryError(InputError):
    """A shape is ill-defined (negative size, degenerate polytope, unreadable mesh)."""


class FormulationError(InputError):
    """A formulation file is malformed."""


class ResultFileError(InputError):
    """A grasp/result file (JSON or JSON Lines) is malformed."""


class SolverError(CxoptError):
    """A solver failed; carries the solver's own status string and raw stats.

    Attributes:
        status: the solver's return status (e.g. Ipopt's ``"Infeasible_Problem_Detected"``).
        stats: the raw stats dictionary of the solver, when available.
    """

    def __init__(self, message: str, status: str = "", stats: dict | None = None):
        self.status = status
        self.stats = stats or {}
        super().__init__(f"{message} (status: {status})" if status else message)


class VerificationError(CxoptError):
    """A grasp failed verification on exact geometry; ``reasons`` lists why."""

    def __init__(self, reasons: list[str]):
        self.reasons = list(reasons)
        super().__init__("; ".join(self.reasons))
