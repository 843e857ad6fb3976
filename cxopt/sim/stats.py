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

import argparse
import json
import sys
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import CxoptError, ResultFileError
from ..grasp import read_grasps


@dataclass
class HoldStats:
    """Summary of one validate file. ``q_held`` / ``q_dropped``: exact Q of each group;
    ``best_held``: instance → whether its best-Q grasp held; ``failing``: push → dropped grasps
    failing it; ``depth_gap``: MuJoCo's initial penetration minus the file's, per grasp [m]."""

    q_held: list[float] = field(default_factory=list)
    q_dropped: list[float] = field(default_factory=list)
    best_held: dict[str, tuple[bool, float]] = field(default_factory=dict)
    failing: Counter = field(default_factory=Counter)
    depth_gap: list[float] = field(default_factory=list)

    def mann_whitney(self) -> tuple[float, float]:
        """(U of the held group, two-sided p)."""
        from scipy.stats import mannwhitneyu

        res = mannwhitneyu(self.q_held, self.q_dropped, alternative="two-sided")
        return float(res.statistic), float(res.pvalue)

    def weakest(self, k: int = 10) -> tuple[float, float, int]:
        """(lowest Q, k-th lowest Q, how many of those k dropped)."""
        qs = sorted([(q, True) for q in self.q_held] + [(q, False) for q in self.q_dropped])[:k]
        return qs[0][0], qs[-1][0], sum(not h for _, h in qs)


def hold_stats(validate_file: str | Path) -> HoldStats:
    """:class:`HoldStats` of a ``cxopt validate --out`` file; :class:`ResultFileError` on bad input."""
    path = Path(validate_file)
    if not path.is_file():
        raise ResultFileError(path, "", "file not found")
    try:
        doc = json.loads(path.read_text())
        files = doc["files"]
    except (OSError, json.JSONDecodeError, KeyError, TypeError) as exc:
        raise ResultFileError(path, "files", f"not a cxopt validate file ({exc.__class__.__name__})") from None
    out = HoldStats()
    for n, entry in enumerate(files):
        where = f"files[{n}]"
        try:
            named, records = Path(entry["file"]), entry["records"]
        except (KeyError, TypeError):
            raise ResultFileError(path, where, "needs 'file' and 'records'") from None
        # as cxopt validate was given it: from where it ran, else from the validate file's folder
        grasps = read_grasps(named if named.is_absolute() or named.is_file() else path.parent / named)
        best: dict[str, tuple[float, bool]] = {}
        for k, r in enumerate(records):
            i = r.get("index") if isinstance(r, dict) else None
            if not isinstance(i, int) or not 0 <= i < len(grasps):
                raise ResultFileError(path, f"{where}.records[{k}]", f"index {i!r} is not a grasp of {entry['file']}")
            if not isinstance(r.get("passed"), bool):
                raise ResultFileError(path, f"{where}.records[{k}].passed", "missing (true or false)")
            g = grasps[i]
            q = float(g.quality.get("value", np.nan))
            (out.q_held if r["passed"] else out.q_dropped).append(q)
            if q > best.get(g.instance, (-np.inf, False))[0]:
                best[g.instance] = (q, bool(r["passed"]))
            if not r["passed"]:
                out.failing.update(d for d, x in (r.get("directions") or {}).items() if not x["passed"])
            depth = g.verification.get("max_penetration")
            if r.get("penetration") is not None and depth is not None:
                out.depth_gap.append(float(r["penetration"]) - float(depth))
        out.best_held.update({name: (held, q) for name, (q, held) in best.items()})
    return out


def format_stats(s: HoldStats) -> str:
    n = len(s.q_held) + len(s.q_dropped)
    lines = [f"held {len(s.q_held)} of {n}"]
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
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("file", help="a cxopt validate --out file (.json)")
    a = p.parse_args(argv)
    try:
        print(format_stats(hold_stats(a.file)))
    except CxoptError as e:
        print(f"cxopt: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
