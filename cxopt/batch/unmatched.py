"""The earlier tasks of a batch file that no task of this run has, and which key fields differ.

A rerun reuses a line only when its task key is one of the run's (:mod:`cxopt.batch.tasks`):
another ``--starts``, ``--seed`` or ``--formulation``, or another instance, gives other keys, so
the lines of those tasks stay in the file as they are and this run solves its own. Lines of the
same tasks by name but another content digest are :func:`cxopt.batch.runner.stale_records`'s
(a file edited since); :func:`unmatched` is about the others. A task counts once, by its last
line by name (as :func:`cxopt.batch.skip.skipped_lines` reads the file).
"""

from __future__ import annotations

from .sink import last_index, name_key
from .tasks import KEY_FIELDS, without_digest

NAME_FIELDS = tuple(k for k in KEY_FIELDS if k != "digest")
REASON_FIELDS = ("instance", "formulation", "starts", "seed")   # one value per run (the instances: a set)


def unmatched(lines: list[dict], tasks) -> list[dict]:
    """The tasks of ``lines`` (a batch file's lines) that no task of ``tasks`` has by name, in
    groups by the key fields that differ from this run's: ``{"tasks": n, "differ": {field:
    [values in the file, sorted]}}``, largest group first (then in file order). A task of an
    instance this run does not have differs by ``instance`` alone; one of the run's instances by
    those of ``formulation``, ``starts``, ``seed`` that differ, none when none does (a start
    index beyond ``--starts``, in an edited file)."""
    if not tasks:
        return []
    mine = {without_digest(t.key) for t in tasks}
    run = {"instance": {t.instance for t in tasks}, "formulation": {tasks[0].formulation},
           "starts": {tasks[0].starts}, "seed": {tasks[0].seed}}
    groups: dict[tuple, list[dict]] = {}
    for key in last_index(lines, key=name_key):
        if key in mine:
            continue
        fields = dict(zip(NAME_FIELDS, key))
        differ = ("instance",) if fields["instance"] not in run["instance"] else \
            tuple(f for f in REASON_FIELDS[1:] if fields[f] not in run[f])
        groups.setdefault(differ, []).append(fields)
    out = [{"tasks": len(g), "differ": {f: sorted({r[f] for r in g}, key=str) for f in differ}}
           for differ, g in groups.items()]
    return sorted(out, key=lambda d: -d["tasks"])
