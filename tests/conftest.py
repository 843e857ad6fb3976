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


_CUBE_DAE = """<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
<asset><unit name="meter" meter="1"/><up_axis>Z_UP</up_axis></asset>
<library_geometries><geometry id="cube"><mesh>
<source id="p"><float_array id="pa" count="24">-1 -1 -1 1 -1 -1 1 1 -1 -1 1 -1 -1 -1 1 1 -1 1 1 1 1 -1 1 1</float_array>
<technique_common><accessor source="#pa" count="8" stride="3"><param name="X" type="float"/>
<param name="Y" type="float"/><param name="Z" type="float"/></accessor></technique_common></source>
<vertices id="v"><input semantic="POSITION" source="#p"/></vertices>
<triangles count="12"><input semantic="VERTEX" source="#v" offset="0"/>
<p>0 2 1 0 3 2 4 5 6 4 6 7 0 1 5 0 5 4 1 2 6 1 6 5 2 3 7 2 7 6 3 0 4 3 4 7</p></triangles>
</mesh></geometry></library_geometries>
<library_visual_scenes><visual_scene id="s"><node id="n"><instance_geometry url="#cube"/></node>
</visual_scene></library_visual_scenes><scene><instance_visual_scene url="#s"/></scene></COLLADA>
"""


@pytest.fixture
def cube_dae():
    """Write a COLLADA (.dae) cube of corners ±1 (mesh units) to a path; returns the path."""
    def _write(path: Path) -> Path:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(_CUBE_DAE)
        return path
    return _write
