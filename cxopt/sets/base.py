"""The interface of the CX-space sets (paper sec. III): one class per set, one file per class.

Each set knows which CX coordinates it depends on (the paper's dimensional decomposition,
sec. IV), gives an exact binary test on exact geometry (``contains``, used by the grid baseline
and by verification) and a smooth CasADi expression (``rows``, the column with one label per row;
``smooth``, the column alone). The NLP builder (:func:`cxopt.nlp.build.assemble`) takes each
collision set's ``rows`` as its constraint block and chooses the bounds; the quality and
near-singularity sets it writes per contact slot and with Q_min as a per-solve bound, from the
same surrogate and contact-Jacobian functions (``formulations/optimal.md``).

Sign convention of ``rows``: a column g(x), one row per link, link pair or condition. A set
that is an intersection of its rows (joint limits, quality) is g ≤ 0 in every row inside and
g > 0 in some row outside. A set of what a grasp must avoid (collisions, near-singularity) is the
union of its links', pairs' or contacts' rows: inside is g ≤ 0 in *some* row, outside g > 0 in
every row. The NLP writes such a set's complement Ψ⊥ as g ≥ margin in every row, and the
boundary ∂Ψ of the payload collision set (an active contact) as that link's row = 0.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    from ..configuration import Configuration
    from ..cxspace import CXSpace
    from ..nlp.rows import Rows


class CXSet(ABC):
    """A set Ψ in the CX-space of one instance. ``name`` is unique per instance (e.g.
    ``"payload[index]"``) and names the NLP constraint block and its residuals."""

    name: str

    @abstractmethod
    def depends_on(self, space: "CXSpace") -> list[int]:
        """Indices of the CX coordinates the set depends on (invariant in all others)."""

    @abstractmethod
    def contains(self, cfg: "Configuration") -> bool:
        """Exact binary inclusion test of a CX point (exact URDF and payload geometry)."""

    @abstractmethod
    def rows(self, sym) -> "Rows":
        """Smooth CasADi column g of a symbolic CX point ``sym`` (the module's sign convention),
        one label per row (:class:`cxopt.nlp.rows.Rows`)."""

    def smooth(self, sym):
        """The column g of :meth:`rows` alone, SX shape=(m, 1)."""
        return self.rows(sym).expr
