"""How long the grid's quality stage will take, measured on its first candidates and said once.

The quality stage scores every candidate left by the earlier sets (one Q1 each); on a hand of
many joints that can be millions, minutes or hours, and ``--max-combos`` only bounds the
candidates, not their time. :class:`Forecast` times the first :data:`FIRST_SHARE` of them (or
the first :data:`FIRST_SECONDS`, whichever ends first), extrapolates to all of them, and when
that estimate exceeds :data:`NOTICE_SECONDS` calls ``notice`` once with one line. The first
candidates fill the stage's contact caches, so the estimate leans high. It only reads the
clock: what the stage computes, and in which order, is the same with or without it.
"""

from __future__ import annotations

import time

NOTICE_SECONDS = 60.0    # [s] say so when the stage's estimate exceeds this
FIRST_SHARE = 0.01       # estimate after this share of the candidates ...
FIRST_SECONDS = 5.0      # [s] ... or after this long, whichever comes first


def duration(seconds: float) -> str:
    """``42 s``, ``11 min``, ``3.2 h``."""
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


class Forecast:
    """Call :meth:`step` after each of ``total`` items; ``notice(line)`` is called at most once.
    ``threshold`` [s]: :data:`NOTICE_SECONDS` when None (read at construction)."""

    def __init__(self, total: int, notice, threshold: float | None = None):
        self.total = int(total)
        self.notice = notice
        self.threshold = NOTICE_SECONDS if threshold is None else float(threshold)
        self.first = max(1, int(FIRST_SHARE * self.total))
        self.t0 = time.perf_counter()
        self.estimate: float | None = None       # [s] of the whole stage, once measured

    def step(self, done: int) -> None:
        """``done`` items are finished."""
        if self.estimate is not None or self.notice is None:
            return
        elapsed = time.perf_counter() - self.t0
        if done < self.first and elapsed < FIRST_SECONDS:
            return
        self.estimate = elapsed / done * self.total
        if self.estimate > self.threshold and done < self.total:
            self.notice(f"scoring Q of {self.total} candidate combinations will take about "
                        f"{duration(self.estimate)} (at the rate of the first {done}: "
                        f"{1e3 * elapsed / done:.3g} ms each); a lower --resolution leaves fewer, "
                        f"and --max-combos N stops a grid of more than N candidates before this stage")
