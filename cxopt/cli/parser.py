"""The argument parser of every cxopt command: a bad command line is one line on stderr.

argparse's own errors (an unknown flag or command, a missing argument, ``--starts two``, an
invalid choice) print a usage block before the error; :class:`OneLineParser` prints only
``<prog>: error: <message>`` and exits with 2, as cxopt's :class:`~cxopt.errors.InputError`
lines do. Its subparsers (``add_subparsers``) are of the same class, so one parser class covers
``cxopt`` and every subcommand; a ``python -m cxopt.…`` tool can use it as well.
"""

from __future__ import annotations

import argparse


class OneLineParser(argparse.ArgumentParser):
    """An :class:`argparse.ArgumentParser` whose errors are one line (``--help`` shows the usage)."""

    def error(self, message: str):
        line = " ".join(str(message).split())          # argparse wraps some messages over lines
        self.exit(2, f"{self.prog}: error: {line} (see {self.prog} --help)\n")
