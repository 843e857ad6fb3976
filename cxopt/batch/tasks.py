"""Batch tasks: one (instance, formulation, starts K, seed S, start index i) each.

A task's :attr:`Task.key` identifies its lines in the batch's JSON Lines file: a resumed batch
skips every key whose last line is done and runs again those whose last line is a failure
(:mod:`cxopt.batch.runner`). The key holds the ``formulation`` argument as given (a shipped name
or the path as typed), not the file's content: a formulation file fixed in place keeps its key. ``source`` is what loads the instance (a shipped name or a
``.toml`` path); ``instance`` is the instance's own name, used in the key.
"""

from __future__ import annotations

from dataclasses import dataclass

KEY_FIELDS = ("instance", "formulation", "starts", "seed", "index")


@dataclass(frozen=True)
class Task:
    """Solve start ``index`` of the ``starts`` warm starts (seed ``seed``) of an instance."""

    instance: str
    source: str
    formulation: str
    starts: int
    seed: int
    index: int

    @property
    def key(self) -> tuple:
        return (self.instance, self.formulation, self.starts, self.seed, self.index)

    @property
    def label(self) -> str:
        return f"{self.instance}/{self.formulation}/K{self.starts}/S{self.seed}/#{self.index}"

    def fields(self) -> dict:
        """The key fields as a dict (the ``task`` section of a line)."""
        return dict(zip(KEY_FIELDS, self.key))


def key_of(task_section: dict) -> tuple:
    """The key of a line's ``task`` section (KeyError if a field is missing)."""
    return tuple(task_section[k] for k in KEY_FIELDS)


def make_tasks(instances: dict[str, str], formulation: str, starts: int, seed: int) -> list[Task]:
    """Every task of a batch, instance by instance, start by start.

    ``instances`` maps each instance name to its source (shipped name or path).
    """
    return [Task(name, src, formulation, int(starts), int(seed), i)
            for name, src in instances.items() for i in range(int(starts))]
