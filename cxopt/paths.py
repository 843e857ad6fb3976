"""Where the repository's data folders are (``instances/``, ``formulations/``, ``results/``)
and where cxopt keeps its caches.

cxopt is installed from its source tree (``pip install -e .``), so the data folders sit beside
the package; ``CXOPT_INSTANCES_DIR`` and ``CXOPT_FORMULATIONS_DIR`` point elsewhere when set.
Every cache (compiled NLPs, sphere sets, sphere pairs, mesh distance grids, generated hands,
YCB instances) is a folder of :func:`cache_root`, keyed by content, so it is safe to delete.
"""

from __future__ import annotations

import os
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]


def instances_dir() -> Path:
    return Path(os.environ.get("CXOPT_INSTANCES_DIR", REPO_ROOT / "instances"))


def formulations_dir() -> Path:
    return Path(os.environ.get("CXOPT_FORMULATIONS_DIR", REPO_ROOT / "formulations"))


def results_dir() -> Path:
    return REPO_ROOT / "results"


def cache_root() -> Path:
    """``$CXOPT_CACHE_DIR``, else ``$XDG_CACHE_HOME/cxopt`` (``~/.cache/cxopt``)."""
    base = os.environ.get("CXOPT_CACHE_DIR")
    if base:
        return Path(base)
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "cxopt"


def cache_dir(kind: str) -> Path:
    """The cache folder of one kind (``"nlp"``, ``"spheres"``, ``"sdf"``, ...): ``<cache root>/kind``."""
    return cache_root() / kind
