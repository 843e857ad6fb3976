"""``cxopt validate RESULT...``: MuJoCo hold test of grasp files (the ``sim`` extra).

A batch file's lines without a grasp of their own (:func:`cxopt.batch.skip.skipped_lines`) are
never simulated: they are counted per file (``skipped`` in the JSON, a note in the text).
"""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

from ..errors import InputError
from ..grasp import read_grasps
from ..grasp_hand import check_grasp_hand, urdf_warning
from .outputs import check_file, write_text, writing
from .table import format_table


def register(sub):
    p = sub.add_parser(
        "validate", help="physics hold test of grasps in MuJoCo",
        description="Hold test (DexGraspBench/BODex protocol) of every grasp in RESULT.json|.jsonl: hand root "
                    "fixed, joints position-controlled, squeeze, then an external force of 10·m N along ±x, ±y, "
                    "±z for 2 s each; a grasp passes if the payload moves < 5 cm and turns < 15° every time. "
                    "Parameters: cxopt.sim.params.HoldParams (override with --set). Lines of a cxopt batch file "
                    "that hold no grasp (a task that errored, timed out or crashed; the older line of a task "
                    "run again) are skipped and counted.")
    p.add_argument("results", nargs="+", help="grasp files (.json or .jsonl)")
    p.add_argument("--index", type=int, action="append", help="only this grasp (0-based; repeatable)")
    p.add_argument("--verified-only", action="store_true", help="only grasps whose verification passed")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a HoldParams field, e.g. --set kp=5 --set squeeze_depth=0.003")
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.add_argument("--out", help="write the results (per grasp, per instance, parameters) as JSON to FILE")
    p.add_argument("--figure", help="write a bar chart of the success rate per instance (one bar per file) to FILE.png")
    p.add_argument("--quiet", action="store_true", help="no per-grasp progress lines on stderr")
    return p


def _fmt(x: float, scale: float = 1.0, digits: int = 1) -> str:
    """``x * scale`` to ``digits`` decimals ("-" if None or not finite; never "-0.0")."""
    if x is None or not math.isfinite(x):
        return "-"
    text = f"{x * scale:.{digits}f}"
    return text[1:] if text.startswith("-") and float(text) == 0 else text


def _skipped_text(skipped: dict[str, int]) -> str:
    """``2 task errors, 1 superseded record skipped`` (empty when nothing was)."""
    words = {"task_errors": ("task error", "task errors"), "superseded": ("superseded record", "superseded records"),
             "no_pregrasp": ("grasp without a pregrasp pose", "grasps without a pregrasp pose")}
    parts = [f"{n} {words[k][n != 1]}" for k, n in skipped.items() if n]
    return ", ".join(parts) + " skipped" if parts else ""


def _same_file(a: Path, b: Path) -> bool:
    """``a`` and ``b`` name one file (the same path once resolved, or the same existing file)."""
    return a.resolve() == b.resolve() or (a.exists() and b.exists() and os.path.samefile(a, b))


def run(args) -> int:
    from ..batch.skip import SUPERSEDED, TASK_ERROR, skipped_lines
    from ..sim._mujoco import import_mujoco
    from ..sim.hold import file_pregrasp, file_squeeze
    from ..sim.batch import params_with, summarize, validate_grasps
    from ..sim.stats import VALIDATE_SCHEMA

    params = params_with(args.overrides)
    out = check_file(args.out, "--out", (".json",)) if args.out is not None else None
    figure = check_file(args.figure, "--figure", (".png",), ignore_case=True) if args.figure is not None else None
    files, empty = [], []
    for path in args.results:
        grasps = read_grasps(path, allow_empty=False)
        if out is not None and _same_file(out, Path(path)):
            raise InputError(out, "--out", f"is the grasp file {path} to test: the results would overwrite it")
        indices = list(range(len(grasps)))
        if args.index:
            for i in args.index:
                if not 0 <= i < len(grasps):
                    raise InputError(path, "--index", f"{i} out of range (the file has {len(grasps)} grasps)")
            indices = list(args.index)
        skip = skipped_lines(path)             # a batch file's task-error placeholders: no grasp to test
        skipped = {name: sum(skip.get(i) == why for i in indices)
                   for name, why in (("task_errors", TASK_ERROR), ("superseded", SUPERSEDED))} | {"no_pregrasp": 0}
        indices = [i for i in indices if i not in skip]
        if not indices:                 # as cxopt show: a file of task errors only has nothing to test
            empty.append(InputError(path, "", f"no grasp left to test ({_skipped_text(skipped)})"))
            continue
        if args.verified_only:
            indices = [i for i in indices if grasps[i].verified]
        if params.approach == "pregrasp":     # a grasp the file gives no open hand for cannot approach
            opened = [i for i in indices if isinstance(grasps[i].pregrasp.get("joints"), dict)]
            skipped["no_pregrasp"] = len(indices) - len(opened)
            indices = opened
            if not indices:
                empty.append(InputError(path, "pregrasp", f"no grasp with a pregrasp pose to approach from "
                                                          f"({_skipped_text(skipped)})"))
                continue
        for i in indices:               # what needs the URDF (and the file's poses), before the first simulation
            where = f"grasp {i}: " if len(grasps) > 1 else ""
            poses = ("squeeze",) * (params.squeeze == "file") + ("pregrasp",) * (params.approach == "pregrasp")
            if "squeeze" in poses:
                file_squeeze(grasps[i], list(grasps[i].joints), path, where)
            if "pregrasp" in poses:
                file_pregrasp(grasps[i], list(grasps[i].joints), path, where)
            check_grasp_hand(grasps[i], path, where, poses)       # the poses' joints within the limits too
        if note := urdf_warning(grasps, indices, path):
            print(f"cxopt validate: warning: {note}", file=sys.stderr)
        files.append((path, grasps, indices, skipped))
    if empty and not files:             # nothing to test in any file
        raise empty[0]
    for e in empty:                     # the other files are tested
        print(f"cxopt validate: note: {e}: skipped", file=sys.stderr)

    def progress(rec):
        if not args.quiet:
            print(f"  grasp {rec['index']} ({rec['instance']}): {rec['status']} in {rec['wall_time']:.2f} s",
                  file=sys.stderr, flush=True)

    docs = []
    for path, grasps, indices, skipped in files:
        records = validate_grasps(grasps, params, Path(path), indices, progress)
        docs.append({"file": str(path), "records": records, "summary": summarize(records), "skipped": skipped})
    doc = {"schema": VALIDATE_SCHEMA, "params": params.to_dict(), "mujoco": import_mujoco().__version__,
           "files": docs}
    text = json.dumps(doc, indent=1, allow_nan=False)
    if out:
        write_text(out, text + "\n", "--out")
    if figure:
        from ..viz.success import success_figure

        with writing(figure, "--figure"):
            success_figure(doc, figure)
    if args.json:
        print(text)
        return 0
    for d in docs:
        rows = [[r["index"], r["instance"], "yes" if r["verified"] else "no", r["status"],
                 _fmt(r["penetration"], 1e3), _fmt(r["worst_displacement"], 1e3), _fmt(r["worst_rotation_deg"]),
                 _fmt(r["wall_time"], 1, 2)] for r in d["records"]]
        note = _skipped_text(d["skipped"])
        print(f"{d['file']}:" + (f" ({note})" if note else ""))
        print(format_table(["#", "instance", "verified", "status", "penetration mm", "max move mm",
                            "max turn °", "time s"], rows))
        inst = d["summary"]["instances"] | {"(all)": d["summary"]["total"]}
        rows = [[name, s["grasps"], s["passed"], _fmt(s["success_rate"], 100, 0) + "%", s["verified"],
                 _fmt(s["verified_success_rate"], 100, 0) + ("%" if s["verified"] else "")]
                for name, s in inst.items()]
        print(format_table(["instance", "grasps", "held", "success", "verified", "verified success"], rows))
    return 0
