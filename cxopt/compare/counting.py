"""Counting exact set-membership tests, for comparing the grid and the solver fairly.

Inside ``with count_set_tests() as counts:`` every exact test of a CX-space set is counted per
set class: ``contains`` of every :class:`~cxopt.sets.base.CXSet` subclass (one test),
``JointLimits.contains_batch`` (one per row), ``QualityAtLeast.of_wrenches`` (one Q ≥ Q_min
test: the exact Q of some contacts; the warm start's cheap upper bounds on Q are not counted)
and ``NearSingularity.measure`` (one d_s > d_s,min test). A test made inside another
(e.g. ``contains`` calling ``measure``) counts once. The methods are wrapped for the duration of
the block only, in this process, without changing the sets' modules.
"""

from __future__ import annotations

import functools
from collections import Counter
from contextlib import contextmanager

from ..sets.base import CXSet
from ..sets.joint_limits import JointLimits
from ..sets.quality import QualityAtLeast
from ..sets.singularity import NearSingularity


def _subclasses(cls) -> list[type]:
    out = []
    for sub in cls.__subclasses__():
        out += [sub] + _subclasses(sub)
    return out


def _methods() -> list[tuple[type, str]]:
    import cxopt.sets  # noqa: F401  (every set class defined)

    found = [(c, "contains") for c in _subclasses(CXSet) if "contains" in c.__dict__]
    return found + [(JointLimits, "contains_batch"), (QualityAtLeast, "of_wrenches"), (NearSingularity, "measure")]


@contextmanager
def count_set_tests():
    """Yield a :class:`collections.Counter` {set class name: exact tests} filled during the block."""
    counts: Counter = Counter()
    depth = [0]
    saved = []

    def wrap(cls, name, orig):
        @functools.wraps(orig)
        def counted(self, *args, **kwargs):
            if depth[0] == 0:
                n = len(args[0]) if name == "contains_batch" else 1
                counts[type(self).__name__] += n
            depth[0] += 1
            try:
                return orig(self, *args, **kwargs)
            finally:
                depth[0] -= 1
        return counted

    for cls, name in _methods():
        orig = cls.__dict__[name]
        saved.append((cls, name, orig))
        setattr(cls, name, wrap(cls, name, orig))
    try:
        yield counts
    finally:
        for cls, name, orig in reversed(saved):
            setattr(cls, name, orig)
