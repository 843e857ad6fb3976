"""The argument parser of every cxopt command: a bad command line is one line on stderr.

argparse's own errors (an unknown flag or command, a missing argument, ``--starts two``, an
invalid choice) print a usage block before the error; :class:`OneLineParser` prints only
``<prog>: error: <message>`` and exits with 2, as cxopt's :class:`~cxopt.errors.InputError`
lines do. Its subparsers (``add_subparsers``) are of the same class, so one parser class covers
``cxopt`` and every subcommand; a ``python -m cxopt.…`` tool can use it as well.
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Callable


class OneLineParser(argparse.ArgumentParser):
    """An :class:`argparse.ArgumentParser` whose errors are one line (``--help`` shows the usage)."""

    def error(self, message: str):
        line = " ".join(str(message).split())          # argparse wraps some messages over lines
        self.exit(2, f"{self.prog}: error: {line} (see {self.prog} --help)\n")


def doc_summary(doc: str | None) -> str:
    """The first paragraph of a docstring on one line: a ``--help`` description that does not
    stop mid-sentence where the docstring's first line wraps."""
    first = (doc or "").strip().split("\n\n")[0]
    first = re.sub(r":\w+:`~?([^`]*)`", r"\1", first).replace("``", "")     # Sphinx roles and literals
    return " ".join(first.split())


def os_error_line(exc: OSError) -> str:
    """``<file>: <reason>`` of an ``OSError`` about a file, on one printable line."""
    from ..values import printable

    return printable(f"{exc.filename}: {exc.strerror or exc}")


def one_line_errors(prog: str, run: Callable[[], int]) -> int:
    """``run()``'s exit code; a :class:`~cxopt.errors.CxoptError` it raises (a bad file, a
    missing URDF link, no MuJoCo), or an ``OSError`` about a file, is one line
    ``<prog>: error: <message>`` on stderr and 2, as ``cxopt`` itself does for bad input (the
    ``python -m cxopt.…`` tools' main)."""
    from ..errors import CxoptError

    try:
        return run()
    except CxoptError as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        if e.filename is None or isinstance(e, BrokenPipeError):
            raise
        print(f"{prog}: error: {os_error_line(e)}", file=sys.stderr)
        return 2
