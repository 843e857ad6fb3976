"""Solver benchmark on YCB object meshes: the Allegro hand against each object, pose free.

    python -m cxopt.pipeline.ycb [--dir ../shared/objects/ycb] [--starts K] [--seed S]
        [--out FILE] [--grasps DIR] [OBJECT ...]

Each ``<dir>/<object>.obj`` (watertight, metres, the scan's own frame) is centred on its
bounding box's centre (written to ``<cache root>/ycb/``) and becomes an instance like
``allegro_mesh``: 16 joints free, the object's position and rotation free in the same box, the
same friction, mass 0.1 kg and the 6-D Q1. The rows are :func:`cxopt.pipeline.bench.bench`'s;
``--grasps DIR`` also writes each object's verified grasps to ``DIR/allegro_ycb_<object>.jsonl``
(for ``cxopt validate``). The table is printed; ``--out`` also writes it.
The meshes are not part of the repository: the command reads them where they are.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import numpy as np

from ..errors import GeometryError, InputError
from ..paths import cache_dir
from .bench import bench, to_markdown
from ..cli.parser import OneLineParser, doc_summary

INSTANCE = """name = {instance}
description = {description}
hand = "allegro"

[joints]
free = "all"

[[payloads]]
name = {name}
shape = "mesh"
file = {mesh}
scale = 1.0
mass = 0.1
position = [0.06, 0.0, 0.07]
free = ["x", "y", "z", "rotation"]
position_lower = [0.03, -0.04, 0.03]
position_upper = [0.10, 0.04, 0.11]

[contact]
friction = 0.5

[quality]
measure = "q1"
"""


def ycb_instance(obj: Path, out_dir: Path) -> Path:
    """Write the centred mesh and the instance of ``obj`` into ``out_dir``; the instance's path."""
    import trimesh

    try:
        mesh = trimesh.load(obj, force="mesh")
    except Exception as e:  # trimesh raises many kinds on a bad file
        raise GeometryError(obj, "", f"not a readable mesh ({e})") from None
    lo, hi = mesh.bounds
    mesh.apply_translation(-0.5 * (np.asarray(lo) + np.asarray(hi)))
    out_dir.mkdir(parents=True, exist_ok=True)
    name = obj.stem
    centred = out_dir / f"{name}.obj"
    mesh.export(centred)
    path = out_dir / f"allegro_ycb_{name}.toml"
    q = json.dumps  # a JSON string is a TOML basic string: quotes and backslashes stay escaped
    safe = re.sub(r"[^A-Za-z0-9_.-]", "_", name)   # an instance's name names files (cxopt.instance.SAFE_NAME);
    path.write_text(INSTANCE.format(              # the payload's keeps the object's
        instance=q(f"allegro_ycb_{safe}"), name=q(name), mesh=q(centred.resolve().as_posix()),
        description=q(f"Allegro right hand, 16 joints free, YCB {name} (centred mesh) pose free (22-D)")))
    return path


def main(argv=None) -> int:
    p = OneLineParser(prog="python -m cxopt.pipeline.ycb", description=doc_summary(__doc__))
    p.add_argument("objects", nargs="*", help="object names (file stems); default: every .obj in --dir")
    p.add_argument("--dir", default="../shared/objects/ycb")
    p.add_argument("--starts", type=int, default=4)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", help="also write the table to FILE (e.g. results/solver_bench_ycb.md)")
    p.add_argument("--grasps", help="also write each object's verified grasps to DIR/allegro_ycb_<object>.jsonl")
    a = p.parse_args(argv)
    d = Path(a.dir)
    files = [d / f"{o}.obj" for o in a.objects] if a.objects else sorted(d.glob("*.obj"))
    missing = [f for f in files if not f.is_file()]
    if not files or missing:
        print(f"cxopt: {missing[0] if missing else d}: no YCB mesh there (--dir)", file=sys.stderr)
        return 2
    out_dir = cache_dir("ycb")
    try:
        paths = [str(ycb_instance(f, out_dir)) for f in files]
        rows = bench(paths, a.starts, a.seed, Path(a.grasps) if a.grasps else None)
    except InputError as e:
        print(f"cxopt: {e}", file=sys.stderr)
        return 2
    for r, f in zip(rows, files):
        r["instance"] = f.stem
    cmd = "python -m cxopt.pipeline.ycb --dir {} --starts {} --seed {}{}{}{}".format(
        a.dir, a.starts, a.seed, f" --grasps {a.grasps}" if a.grasps else "", f" --out {a.out}" if a.out else "",
        "".join(" " + o for o in a.objects))
    text = to_markdown(rows, cmd).replace("# Solver benchmark", "# Solver benchmark on YCB meshes (Allegro)", 1)
    if a.out:
        Path(a.out).write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
