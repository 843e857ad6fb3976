"""The lines of a grasp file that hold no grasp to test: a batch file's placeholders.

A batch file (:mod:`cxopt.batch.sink`) has a line for every task, failures included: a task that
raised, timed out or crashed has a placeholder at the instance's nominal configuration
(:func:`cxopt.batch.work.failure_line`), and a task run again (after a failure, or after its
instance or formulation file changed: another content digest) has its old line before the new
one. Readers of grasps (``cxopt validate``) skip both: :func:`skipped_lines`.
"""

from __future__ import annotations

import json
from pathlib import Path

from .sink import is_failure, last_index, name_key

TASK_ERROR = "task error"
SUPERSEDED = "superseded"


def skipped_lines(path: str | Path) -> dict[int, str]:
    """{grasp index: :data:`TASK_ERROR` | :data:`SUPERSEDED`} of a ``.jsonl`` file already read
    by :func:`cxopt.grasp.read_grasps` (same numbering: its non-blank lines from 0): the lines
    that are not the last of their task by name, whatever their content digest (superseded), and
    the last lines that are task failures. Lines without a ``task`` section (a plain grasp file)
    are never skipped; a ``.json`` file has none to skip."""
    path = Path(path)
    if path.suffix != ".jsonl":
        return {}
    lines = [json.loads(s) for s in path.read_text().splitlines() if s.strip()]
    last = last_index(lines, key=name_key)
    out = {}
    for i, ln in enumerate(lines):
        key = name_key(ln)
        if key is not None and last[key] != i:
            out[i] = SUPERSEDED
        elif is_failure(ln):
            out[i] = TASK_ERROR
    return out

