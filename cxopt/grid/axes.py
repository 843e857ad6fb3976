"""The grid: N values per free CX coordinate, and cells as index tuples over a subspace.

Joint and position axes are ``linspace(lower, upper, N)`` (both limits included: the paper's
10 × 10 pitch grid is 0°, 10°, …, 90°). Rotation-vector axes are periodic: N values in [-π, π)
(the two ends are the same rotation). A subspace is a sorted list of CX coordinate indices; a
cell of it is a tuple of axis indices, one per coordinate of the subspace.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError

MAX_COUNT = 100000         # values per coordinate (--resolution)
MAX_CELLS = 20_000_000     # the default budget of cells of one decomposed subgrid (cxopt grid --max-cells)


def parse_resolution(text: str, dim: int, names: list[str]) -> list[int]:
    """``"10"`` (every coordinate) or ``"10,5,..."`` (one per coordinate) or ``"name=N,..."``
    (the named ones; the others keep the first bare number, default 10) -> N per coordinate."""
    text = str(text).strip()
    if not text:
        raise InputError("--resolution", "", "empty resolution")
    items = [t.strip() for t in text.split(",") if t.strip()]
    default, per = None, {}
    bare = []
    for it in items:
        if "=" in it:
            name, _, val = it.partition("=")
            name = name.strip()
            if name not in names:
                raise InputError("--resolution", name, f"unknown CX coordinate (have: {', '.join(names)})")
            if name in per:
                raise InputError("--resolution", name, "given twice")
            per[name] = _count(val)
        else:
            bare.append(_count(it))
    if len(bare) == 1:
        default = bare[0]
    elif len(bare) > 1:
        if len(bare) != dim:
            raise InputError("--resolution", "", f"{len(bare)} values for a {dim}-D CX-space")
        return bare
    return [per.get(n, default if default is not None else 10) for n in names]


def _count(val: str) -> int:
    try:
        n = int(val)
    except ValueError:
        raise InputError("--resolution", "", f"not a whole number: {val!r}") from None
    if n < 1 or n > MAX_COUNT:
        raise InputError("--resolution", "", f"must be between 1 and {MAX_COUNT}, got {n}")
    return n


class GridAxes:
    """Axis values of every CX coordinate of ``space`` at resolutions ``counts`` (one per coordinate)."""

    def __init__(self, space, counts: list[int]):
        self.space = space
        self.counts = [int(n) for n in counts]
        values = []
        for c, n in zip(space.coordinates, self.counts):
            if c.kind == "rotation":
                values.append(np.linspace(-np.pi, np.pi, n, endpoint=False))
            elif n == 1 or c.lower == c.upper:
                values.append(np.array([0.5 * (c.lower + c.upper)]) if n == 1 else np.linspace(c.lower, c.upper, n))
            else:
                values.append(np.linspace(c.lower, c.upper, n))
        self.values: list[np.ndarray] = values
        self.periodic = [c.kind == "rotation" for c in space.coordinates]

    def shape(self, sub: list[int]) -> tuple[int, ...]:
        """Shape of the subgrid on coordinates ``sub`` (indices into the space's coordinates): their counts."""
        return tuple(self.counts[k] for k in sub)

    def size(self, sub: list[int]) -> int:
        """Number of cells of the subgrid on coordinates ``sub`` (1 when ``sub`` is empty)."""
        return int(np.prod(self.shape(sub), dtype=np.int64)) if sub else 1

    def cells(self, sub: list[int]) -> np.ndarray:
        """Every cell of subspace ``sub`` in C order, shape=(size, len(sub)) of axis indices."""
        if not sub:
            return np.zeros((1, 0), dtype=np.int64)
        grids = np.indices(self.shape(sub)).reshape(len(sub), -1).T
        return grids.astype(np.int64)

    def point(self, cell_by_coord: dict[int, int]) -> np.ndarray:
        """CX vector x shape=(dim,) with the given coordinates at their axis values, the others nominal."""
        x = self.space.nominal()
        for k, i in cell_by_coord.items():
            x[k] = self.values[k][i]
        return x
