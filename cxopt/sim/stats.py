"""What separates the grasps that hold from those that drop, in a ``cxopt validate --out`` file.

    python -m cxopt.sim.stats results/physics/validate_ycb.json

Reads the validate file and the grasp files it names (for each grasp's exact Q and verified
penetration) and prints: held / tested; the median Q of each group and the Mann–Whitney U test
between them (two-sided); per instance, whether the grasp of best Q holds; how many of the
weakest ten drop; the pushes under which the dropped grasps fail; and how much deeper MuJoCo's
initial penetration is than the grasp file's (a mesh simulated as convex pieces reaches outside
its surface).
"""

from __future__ import annotations

import sys
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..cli.parser import one_line_errors, OneLineParser, doc_summary
from ..errors import ResultFileError
from ..grasp import is_number, read_grasps
from ..textfile import parse_json, read_text, usable_path
from ..values import shown


@dataclass
class HoldStats:
    """Summary of one validate file. ``q_held`` / ``q_dropped``: exact Q of each group;
    ``best_held``: instance → whether its best-Q grasp held; ``failing``: push → dropped grasps
    failing it; ``depth_gap``: MuJoCo's initial penetration minus the file's, per grasp [m];
    ``without_q``: tested grasps without a Q, left out of the rest."""

    q_held: list[float] = field(default_factory=list)
    q_dropped: list[float] = field(default_factory=list)
    best_held: dict[str, tuple[bool, float]] = field(default_factory=dict)
    failing: Counter = field(default_factory=Counter)
    depth_gap: list[float] = field(default_factory=list)
    without_q: int = 0      # tested grasps whose file gives no Q (another planner's): not in the Q statistics

    def mann_whitney(self) -> tuple[float, float]:
        """(U of the held group, two-sided p)."""
        from scipy.stats import mannwhitneyu

        res = mannwhitneyu(self.q_held, self.q_dropped, alternative="two-sided")
        return float(res.statistic), float(res.pvalue)

    def weakest(self, k: int = 10) -> tuple[float, float, int]:
        """(lowest Q, k-th lowest Q, how many of those k dropped)."""
        qs = sorted([(q, True) for q in self.q_held] + [(q, False) for q in self.q_dropped])[:k]
        return qs[0][0], qs[-1][0], sum(not h for _, h in qs)


VALIDATE_SCHEMA = "cxopt.validate/1"        # what cxopt validate --out writes


def _validate_doc(path: Path) -> list:
    """The ``files`` list of a validate file (``schema`` :data:`VALIDATE_SCHEMA`), each entry
    a dict with ``file`` (a string) and ``records`` (a list); ResultFileError otherwise."""
    doc = parse_json(read_text(path, ResultFileError), path, ResultFileError)
    if isinstance(doc, dict) and doc.get("schema") != VALIDATE_SCHEMA:
        raise ResultFileError(path, "schema", f"must be {VALIDATE_SCHEMA!r} (a cxopt validate --out file), "
                                              f"got {shown(doc.get('schema'))}")
    files = doc.get("files") if isinstance(doc, dict) else None
    if not isinstance(files, list):
        raise ResultFileError(path, "files", "not a cxopt validate file (needs a list 'files')")
    for n, entry in enumerate(files):
        if not isinstance(entry, dict) or not isinstance(entry.get("file"), str):
            raise ResultFileError(path, f"files[{n}]", "needs 'file' (a path) and 'records' (a list)")
        if not isinstance(entry.get("records"), list):
            raise ResultFileError(path, f"files[{n}].records", f"must be a list, got {type(entry.get('records')).__name__}")
    return files


def _record(r, n_grasps: int, named: str, path: Path, where: str) -> dict:
    """One hold record, checked for what :func:`hold_stats` reads: ``index`` a grasp of the
    file (0 to ``n_grasps`` - 1), ``passed`` a boolean, ``directions`` (null or a dict of
    push -> {``passed``: boolean}) and ``penetration`` (null or a number [m])."""
    i = r.get("index") if isinstance(r, dict) else None
    if not isinstance(i, int) or isinstance(i, bool) or not 0 <= i < n_grasps:
        raise ResultFileError(path, where, f"index {i!r} is not a grasp of {named}")
    if not isinstance(r.get("passed"), bool):
        raise ResultFileError(path, f"{where}.passed", "missing (true or false)")
    directions = r.get("directions") or {}
    if not isinstance(directions, dict):
        raise ResultFileError(path, f"{where}.directions", f"must be an object (push -> result), got {type(directions).__name__}")
    for d, x in directions.items():
        if not isinstance(x, dict) or not isinstance(x.get("passed"), bool):
            raise ResultFileError(path, f"{where}.directions.{d}", "must be an object with 'passed' (true or false)")
    pen = r.get("penetration")
    if pen is not None and not is_number(pen):
        raise ResultFileError(path, f"{where}.penetration", f"must be a number [m] or null, got {pen!r}")
    return r


def records(entry: dict, n_grasps: int, path: Path, where: str) -> list[dict]:
    """The records of one ``files`` entry (``where``: its key), each checked by :func:`_record`;
    ResultFileError if two test the same grasp (the same ``index``)."""
    out, seen = [], {}
    for k, r in enumerate(entry["records"]):
        r = _record(r, n_grasps, entry["file"], path, f"{where}.records[{k}]")
        if r["index"] in seen:
            raise ResultFileError(path, f"{where}.records[{k}].index", f"grasp {r['index']} is also tested by "
                                  f"records[{seen[r['index']]}] (one record per grasp)")
        seen[r["index"]] = k
        out.append(r)
    return out


def _grasp_file(named: Path, validate_file: Path, key: str) -> Path:
    """A grasp file as ``cxopt validate`` was given it (a path from where it ran): itself when
    absolute or found from here, else from the validate file's folder or one of its parents (the
    folder it ran in, e.g. the repository root for ``results/physics/validate.json``)."""
    if named.is_absolute() or named.is_file():
        return named
    for folder in (validate_file.parent, *validate_file.resolve().parent.parents):
        if (folder / named).is_file():
            return folder / named
    raise ResultFileError(validate_file, key, f"grasp file {str(named)!r} not found from here, nor from "
                                              f"{validate_file.parent} or a folder above it")


def hold_stats(validate_file: str | Path) -> HoldStats:
    """:class:`HoldStats` of a ``cxopt validate --out`` file; :class:`ResultFileError` on bad input."""
    path = Path(validate_file)
    out = HoldStats()
    for n, entry in enumerate(_validate_doc(path)):
        where = f"files[{n}]"
        named = usable_path(entry["file"], ResultFileError, path, f"{where}.file")
        grasps = read_grasps(_grasp_file(named, path, f"{where}.file"))   # quality.value, max_penetration: numbers or null
        best: dict[str, tuple[float, bool]] = {}
        for r in records(entry, len(grasps), path, where):
            g = grasps[r["index"]]
            if g.quality.get("value") is None:
                out.without_q += 1
                continue
            q = float(g.quality["value"])
            (out.q_held if r["passed"] else out.q_dropped).append(q)
            if q > best.get(g.instance, (-np.inf, False))[0]:
                best[g.instance] = (q, r["passed"])
            if not r["passed"]:
                out.failing.update(d for d, x in (r.get("directions") or {}).items() if not x["passed"])
            depth = g.verification.get("max_penetration")
            if r.get("penetration") is not None and depth is not None:
                out.depth_gap.append(float(r["penetration"]) - float(depth))
        out.best_held.update({name: (held, q) for name, (q, held) in best.items()})
    return out


def format_stats(s: HoldStats) -> str:
    n = len(s.q_held) + len(s.q_dropped)
    lines = [f"held {len(s.q_held)} of {n}" + (f" ({s.without_q} tested grasps without a Q left out)"
                                              if s.without_q else "")]
    if s.q_held and s.q_dropped:
        U, p = s.mann_whitney()
        lines.append(f"median Q: held {np.median(s.q_held):.3f}, dropped {np.median(s.q_dropped):.3f}; "
                     f"Mann-Whitney U = {U:.0f}, two-sided p = {p:.3f}")
    if n:
        lo, hi, dropped = s.weakest(min(10, n))
        lines.append(f"the {min(10, n)} weakest (Q {lo:.3f}-{hi:.3f}): {dropped} dropped")
    misses = [f"{name} (Q {q:.4f})" for name, (held, q) in sorted(s.best_held.items()) if not held]
    lines.append(f"best-Q grasp holds for {len(s.best_held) - len(misses)} of {len(s.best_held)} instances"
                 + (f"; not for {', '.join(misses)}" if misses else ""))
    if s.failing:
        lines.append("dropped grasps failing each push: " + ", ".join(f"{d} {c}" for d, c in sorted(s.failing.items())))
    if s.depth_gap:
        lines.append(f"MuJoCo's initial penetration minus the file's: median {1e3 * np.median(s.depth_gap):.2f} mm, "
                     f"max {1e3 * max(s.depth_gap):.2f} mm")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = OneLineParser(prog="python -m cxopt.sim.stats", description=doc_summary(__doc__))
    p.add_argument("file", help="a cxopt validate --out file (.json)")
    a = p.parse_args(argv)
    return one_line_errors(p.prog, lambda: print(format_stats(hold_stats(a.file))) or 0)


if __name__ == "__main__":
    sys.exit(main())
