"""Per-instance summary of a batch's lines, and the diversity of its grasps.

Diversity, two ways: *distinct* grasps — verified attempts taken in start order, each kept
unless it is :func:`~cxopt.pipeline.same_grasp` as one kept before (the same payload poses, and
the same joints or the same contacts; of two the better stays:
:func:`~cxopt.pipeline.distinct.representatives`); *contact sets* — the number of different
sets of (link, object) contacts among the verified attempts. Best and median Q are over the distinct grasps.
``task_time`` is the sum of the tasks' wall times [worker·s] (the "total task time" column);
``grasps_per_second`` is distinct grasps per worker-second. Each task counts once, by its last
line (:func:`cxopt.batch.sink.latest`: a failed task run again has two), so the time of a
superseded failure is not in ``task_time``.
"""

from __future__ import annotations

from statistics import median

from .sink import latest
from .tasks import GROUP_FIELDS, key_of


def is_verified(line: dict) -> bool:
    return bool(line.get("verification", {}).get("passed", False))


def distinct_lines(lines: list[dict]) -> list[dict]:
    """The distinct verified lines, in start order (see the module doc)."""
    from ..pipeline.distinct import grasp_point, representatives

    ok = sorted((ln for ln in lines if is_verified(ln)), key=lambda ln: ln["task"]["index"])
    rep = representatives([grasp_point(joints=ln["joints"], objects=ln["objects"], contacts=ln.get("contacts", []))
                           for ln in ok], [float(ln["quality"]["value"]) for ln in ok])
    return [ln for i, ln in enumerate(ok) if rep[i] == i]


def contact_sets(lines: list[dict]) -> set[frozenset]:
    """The different (link, object) contact sets among the verified lines."""
    return {frozenset((c["link"], c["object"]) for c in ln.get("contacts", [])) for ln in lines if is_verified(ln)}


def instance_summary(lines: list[dict]) -> dict:
    """Summary of the lines of one (instance, formulation, starts, seed, digest)."""
    group = key_of(lines[0]["task"])[:-1]
    distinct = distinct_lines(lines)
    qs = [float(ln["quality"]["value"]) for ln in distinct]
    task_time = float(sum(ln["task"]["wall_time"] for ln in lines))
    return {**dict(zip(GROUP_FIELDS, group)),
            "measure": lines[0].get("quality", {}).get("measure"),
            "attempts": len(lines),
            "verified": sum(map(is_verified, lines)),
            "failed_tasks": sum(ln["task"]["status"] != "done" for ln in lines),
            "distinct": len(distinct),
            "contact_sets": len(contact_sets(lines)),
            "best_q": max(qs) if qs else None,
            "median_q": median(qs) if qs else None,
            "task_time": task_time,
            "grasps_per_second": len(distinct) / task_time if task_time > 0 else 0.0}


def summarise(lines: list[dict]) -> list[dict]:
    """One :func:`instance_summary` per (instance, formulation, starts, seed, digest), in
    first-seen order, of the last line of each task (lines without a digest, of older versions:
    digest None)."""
    groups: dict[tuple, list[dict]] = {}
    for ln in latest(lines):
        groups.setdefault(key_of(ln["task"])[:-1], []).append(ln)
    return [instance_summary(g) for g in groups.values()]


def format_summary(rows: list[dict]) -> str:
    """The summary as a text table."""
    from ..cli.table import format_table

    def q(v):
        return "-" if v is None else f"{v:.4f}"

    body = [[r["instance"], r["formulation"], r["seed"], r["attempts"], r["verified"], r["failed_tasks"],
             r["distinct"], r["contact_sets"], q(r["best_q"]), q(r["median_q"]),
             f"{r['task_time']:.1f}", f"{r['grasps_per_second']:.3f}"] for r in rows]
    return format_table(["instance", "formulation", "seed", "attempts", "verified", "failed", "distinct",
                         "contact sets", "best Q", "median Q", "total task time [s]", "grasps/s"], body)
