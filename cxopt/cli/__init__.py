"""The ``cxopt`` command: subcommands that only call the library.

Each subcommand is a module here with ``register(subparsers)`` and ``run(args) -> int``.
Bad input gives one line on stderr and exit code 2 (a bad command line too: :mod:`.parser`;
an ``OSError`` about a file that no check caught too: ``<file>: <reason>``); other cxopt errors
exit code 1; Ctrl-C one line and exit code 130.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from .. import __version__
from ..errors import CxoptError, InputError
from .parser import OneLineParser, os_error_line

SUBCOMMANDS = ("instances", "check", "grid", "solve", "validate", "show", "batch", "compare")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(                 # its subparsers too: argparse errors are one line, exit 2
        prog="cxopt", description="Grasp synthesis for multi-fingered hands in the CX-space.")
    parser.add_argument("--version", action="version", version=f"cxopt {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    parser.subcommand_parsers = {}          # name -> its parser (whose error line names it)
    for name in SUBCOMMANDS:
        module = importlib.import_module(f".{name}", __name__)
        p = module.register(sub)
        p.set_defaults(run=module.run)
        parser.subcommand_parsers[name] = p
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        parser = build_parser()             # imports the subcommands, some the whole solver stack
    except KeyboardInterrupt:
        print("cxopt: interrupted", file=sys.stderr)
        return 130
    except CxoptError as exc:               # read at import: a bad CXOPT_* environment variable
        print(f"cxopt: error: {exc}", file=sys.stderr)
        return getattr(exc, "exit_code", 1)
    args, extra = parser.parse_known_args(argv)
    if extra:                               # an unknown flag: the subcommand's one line, not cxopt's
        where = parser.subcommand_parsers.get(getattr(args, "command", None), parser)
        where.error(f"unrecognized arguments: {' '.join(extra)}")
    if not getattr(args, "run", None):
        parser.print_help()
        return 0
    try:
        return _run(args)
    except InputError as exc:
        print(f"cxopt {args.command}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except CxoptError as exc:
        print(f"cxopt {args.command}: error: {exc}", file=sys.stderr)
        return getattr(exc, "exit_code", 1)
    except KeyboardInterrupt:
        print(f"cxopt {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:                 # the reader of stdout went away (``| head``): no traceback
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())   # nor at the exit's flush
        return 1
    except OSError as exc:                  # a user's path no check caught (a name too long, ...)
        if exc.filename is None:
            raise
        print(f"cxopt {args.command}: error: {os_error_line(exc)}", file=sys.stderr)
        return 2


def _run(args) -> int:
    """The subcommand, with compilations announced on stderr (importing the NLP code is part of
    the command: a Ctrl-C during it is an interrupt like any other)."""
    from ..nlp import compile as nlp_compile

    previous = nlp_compile.COMPILE_NOTICE
    nlp_compile.COMPILE_NOTICE = lambda line: print(line, file=sys.stderr, flush=True)
    try:
        return int(args.run(args) or 0)
    finally:
        nlp_compile.COMPILE_NOTICE = previous


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
