"""Shared test helpers."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

# the tests compile only small programmes to C (the paper instance's); larger ones run on
# CasADi's interpreted functions, which give the same values, so a fresh machine does not spend
# minutes in gcc. Set before cxopt is imported (cxopt.nlp.compile reads it once).
os.environ.setdefault("CXOPT_JIT_MAX_INSTRUCTIONS", "250000")

REPO = Path(__file__).resolve().parents[1]


def ycb_dir() -> Path | None:
    """The shared YCB meshes (``../shared/objects/ycb`` beside the repo, or $CXOPT_YCB_DIR)."""
    d = Path(os.environ.get("CXOPT_YCB_DIR", REPO.parent / "shared" / "objects" / "ycb"))
    return d if d.is_dir() else None


@pytest.fixture
def write_toml(tmp_path):
    """Write a TOML text to a temp file and return its path."""
    def _write(text: str, name: str = "inst.toml") -> Path:
        p = tmp_path / name
        p.write_text(text)
        return p
    return _write
