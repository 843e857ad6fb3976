"""Two ``cxopt validate --out`` files of the same grasps side by side (e.g. started at the grasp
and approached from the pregrasp, or a run against an earlier one).

    python -m cxopt.sim.versus A.json B.json

Per grasp file named in both (by its path as written), over the grasps tested in both (by
index): how many, how many hold in A and in B, how many end the same way, the grasps whose
failing pushes differ (A's, then B's), the median settle drift [mm] of each and the largest of
a grasp held in both, and the largest difference in settle drift [m].
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ..cli.parser import one_line_errors, OneLineParser, doc_summary
from .stats import _validate_doc, records


def _records(path: Path) -> dict[str, dict[int, dict]]:
    """file as written -> index -> the full record (checked by :func:`cxopt.sim.stats.records`)."""
    out: dict[str, dict[int, dict]] = {}
    for n, entry in enumerate(_validate_doc(path)):
        recs = records(entry, sys.maxsize, path, f"files[{n}]")   # any index >= 0, each once
        out[entry["file"]] = {r["index"]: r for r in recs}
    return out


def _fails(r: dict) -> list[str]:
    return sorted(d for d, x in (r.get("directions") or {}).items() if not x["passed"])


def _drift(r: dict) -> float:
    v = r.get("settle_displacement")
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else float("nan")


def versus(a: str | Path, b: str | Path) -> list[str]:
    """The lines of the comparison (module doc)."""
    A, B = _records(Path(a)), _records(Path(b))
    lines, tot = [], {"n": 0, "held_a": 0, "held_b": 0, "same": 0}
    for name in [f for f in A if f in B]:
        both = sorted(set(A[name]) & set(B[name]))
        ra, rb = [A[name][i] for i in both], [B[name][i] for i in both]
        held_a, held_b = sum(r["passed"] for r in ra), sum(r["passed"] for r in rb)
        same = sum(x["passed"] == y["passed"] for x, y in zip(ra, rb))
        moved = [f"{i} ({','.join(_fails(x)) or '-'} / {','.join(_fails(y)) or '-'})"
                 for i, x, y in zip(both, ra, rb) if _fails(x) != _fails(y)]
        da, db = np.array([_drift(r) for r in ra]), np.array([_drift(r) for r in rb])
        gap = np.nanmax(np.abs(da - db)) if both and not np.all(np.isnan(da - db)) else float("nan")
        med = lambda d: f"{1e3 * np.nanmedian(d):.3f}" if len(d) and not np.all(np.isnan(d)) else "-"  # noqa: E731
        held = np.array([x["passed"] and y["passed"] for x, y in zip(ra, rb)], bool)
        top = lambda d: f"{1e3 * np.nanmax(d[held]):.2f}" if held.any() else "-"  # noqa: E731
        lines.append(f"{name}: {len(both)} in both, held {held_a} / {held_b}, the same outcome {same}; "
                     f"failing pushes differ: {', '.join(moved) or 'none'}; settle drift median "
                     f"{med(da)} / {med(db)} mm, largest of a grasp held in both {top(da)} / {top(db)} mm, "
                     f"largest difference {gap:.2g} m")
        for k, v in (("n", len(both)), ("held_a", held_a), ("held_b", held_b), ("same", same)):
            tot[k] += v
    lines.append(f"all: {tot['n']} in both, held {tot['held_a']} / {tot['held_b']}, the same outcome {tot['same']}")
    return lines


def main(argv=None) -> int:
    p = OneLineParser(prog="python -m cxopt.sim.versus", description=doc_summary(__doc__))
    p.add_argument("a", help="a cxopt validate --out file")
    p.add_argument("b", help="another, of the same grasp files")
    args = p.parse_args(argv)
    return one_line_errors(p.prog, lambda: print("\n".join(versus(args.a, args.b))) or 0)


if __name__ == "__main__":
    sys.exit(main())
