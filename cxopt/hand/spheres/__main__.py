"""``python -m cxopt.hand.spheres [--report]``: see :func:`cxopt.hand.spheres.cli.main`."""

from .cli import main

if __name__ == "__main__":
    raise SystemExit(main())
