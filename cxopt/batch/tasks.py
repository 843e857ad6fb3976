"""Batch tasks: one (instance, formulation, starts K, seed S, start index i) each.

A task's :attr:`Task.key` identifies its lines in the batch's JSON Lines file: a resumed batch
skips every key whose last line is done and runs again those whose last line is a failure
(:mod:`cxopt.batch.runner`). The key holds the names as given — the instance's own name and the
``formulation`` argument (a shipped name or the path as typed) — and ``digest``, a hash of what
they hold (:func:`cxopt.batch.digest.content_digest`): a formulation or instance file edited in
place gives new keys, so its tasks are solved again rather than taken from lines of the old
content. Lines written before the digest was part of the key have none: their key holds None
there and matches no task (:func:`key_of`). Another ``starts`` or ``seed`` is another key too:
a rerun with them reuses none of the earlier lines (:mod:`cxopt.batch.unmatched` counts those).
``source`` is what loads the instance (a shipped name or a ``.toml`` path), not part of the key.
"""

from __future__ import annotations

from dataclasses import dataclass

KEY_FIELDS = ("instance", "formulation", "starts", "seed", "digest", "index")
GROUP_FIELDS = KEY_FIELDS[:-1]               # a key without ``index``: one summary row each
OPTIONAL_FIELDS = ("digest",)                # absent from lines of older versions


@dataclass(frozen=True)
class Task:
    """Solve start ``index`` of the ``starts`` warm starts (seed ``seed``) of an instance;
    ``digest``: the instance and formulation content (:mod:`cxopt.batch.digest`)."""

    instance: str
    source: str
    formulation: str
    starts: int
    seed: int
    index: int
    digest: str = ""

    @property
    def key(self) -> tuple:
        """The task's identity in the batch file, the values of :data:`KEY_FIELDS` in order (module doc)."""
        return (self.instance, self.formulation, self.starts, self.seed, self.digest, self.index)

    @property
    def label(self) -> str:
        """Short name of the task (error messages, Dask keys): ``<instance>/<formulation>/K<starts>/S<seed>/#<i>``."""
        return f"{self.instance}/{self.formulation}/K{self.starts}/S{self.seed}/#{self.index}"

    def fields(self) -> dict:
        """The key fields as a dict (the ``task`` section of a line)."""
        return dict(zip(KEY_FIELDS, self.key))


def key_of(task_section: dict) -> tuple:
    """The key of a line's ``task`` section (KeyError if a field is missing; a missing
    :data:`OPTIONAL_FIELDS` field is None)."""
    return tuple(task_section.get(k) if k in OPTIONAL_FIELDS else task_section[k] for k in KEY_FIELDS)


def without_digest(key: tuple) -> tuple:
    """A key with its ``digest`` left out: the same task by name, whatever the content."""
    i = KEY_FIELDS.index("digest")
    return key[:i] + key[i + 1:]


def make_tasks(instances: dict[str, str], formulation: str, starts: int, seed: int,
               digests: dict[str, str] | None = None) -> list[Task]:
    """Every task of a batch, instance by instance, start by start.

    ``instances`` maps each instance name to its source (shipped name or path); ``digests``
    each name to its content digest (default: ``""``).
    """
    digests = digests or {}
    return [Task(name, src, formulation, int(starts), int(seed), i, digests.get(name, ""))
            for name, src in instances.items() for i in range(int(starts))]
