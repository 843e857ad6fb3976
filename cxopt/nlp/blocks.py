"""Named blocks of the NLP: constraint rows and variable groups, addressed by name.

A :class:`Block` is a named column of constraint rows with default bounds and one label per
row; a :class:`VarGroup` a named slice of the decision vector. :class:`Layout` stacks them and
gives each its row (or column) range. Nothing outside this package addresses rows by index:
callers use names (``nlp.block("payload[thumb|ball]")``, ``nlp.block("wrench[ball]").row("3.fz")``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np


@dataclass
class Block:
    """Constraint rows lb ≤ expr ≤ ub.

    Attributes:
        name: unique name (a set's ``name`` for set blocks, e.g. ``"self[index,thumb]"``).
        expr: SX column, shape=(m, 1).
        labels: one per row (a link, a link pair, ``"3.fz"``...).
        lb, ub: default bounds, shape=(m,) (solve-time bounds may differ, e.g. active contacts).
        kind: ``"set"`` (a term of eq. 2), ``"surrogate"`` (the quality model's rows) or
            ``"auxiliary"`` (quaternion norms, epigraph rows).
        penalised: the rows are elastic (slack variables, penalty in the objective).
        curvature: the rows' second derivatives enter the Lagrangian's Hessian (False: Ipopt
            sees them as locally linear — exact wherever their multipliers vanish, i.e. while
            they are inactive, which is the usual case for clearance rows).
        x_jacobian: ∂expr/∂x in the variable group ``"x"`` (the configuration), shape=(m, n_x),
            where the set writes its gradients out (:attr:`cxopt.nlp.rows.Rows.jacobian`);
            None: CasADi differentiates ``expr``. The other groups (slacks) are always AD's.
        rows: the block's row range in the stacked constraint vector (set by :class:`Layout`).
    """

    name: str
    expr: ca.SX
    labels: list[str]
    lb: np.ndarray
    ub: np.ndarray
    kind: str = "set"
    penalised: bool = False
    curvature: bool = True
    x_jacobian: ca.SX | None = None
    rows: range = field(default_factory=lambda: range(0))

    def __post_init__(self):
        m = len(self.labels)
        self.lb = np.broadcast_to(np.asarray(self.lb, float), (m,)).copy()
        self.ub = np.broadcast_to(np.asarray(self.ub, float), (m,)).copy()

    def __len__(self) -> int:
        return len(self.labels)

    def row(self, label: str) -> int:
        """Global row index of the row labelled ``label``."""
        return self.rows[self.labels.index(label)]


@dataclass
class VarGroup:
    """Decision variables: ``sym`` SX column with labels and default bounds; ``cols`` its range."""

    name: str
    sym: ca.SX
    labels: list[str]
    lb: np.ndarray
    ub: np.ndarray
    cols: range = field(default_factory=lambda: range(0))

    def __post_init__(self):
        m = len(self.labels)
        self.lb = np.broadcast_to(np.asarray(self.lb, float), (m,)).copy()
        self.ub = np.broadcast_to(np.asarray(self.ub, float), (m,)).copy()

    def __len__(self) -> int:
        return len(self.labels)


@dataclass
class Constant:
    """A row that depends on no variable (e.g. two frozen links): checked, not given to Ipopt."""

    block: str
    label: str
    value: float
    lb: float
    ub: float


class Layout:
    """Stacked blocks and variable groups, by name, in insertion order."""

    def __init__(self, is_constant):
        self._is_constant = is_constant
        self.blocks: dict[str, Block] = {}
        self.groups: dict[str, VarGroup] = {}
        self.constants: list[Constant] = []
        self.m = 0
        self.n = 0

    def add_group(self, group: VarGroup) -> VarGroup:
        if group.name in self.groups:
            raise ValueError(f"duplicate variable group {group.name!r}")
        group.cols = range(self.n, self.n + len(group))
        self.n += len(group)
        self.groups[group.name] = group
        return group

    def add_block(self, block: Block) -> Block | None:
        """Add ``block``; rows that depend on no variable become :class:`Constant` records.
        Returns the block (None when every row was constant)."""
        if block.name in self.blocks:
            raise ValueError(f"duplicate constraint block {block.name!r}")
        keep = []
        for i, label in enumerate(block.labels):
            e = block.expr[i]
            if self._is_constant(e):
                self.constants.append(Constant(block.name, label, float(ca.evalf(e)), block.lb[i], block.ub[i]))
            else:
                keep.append(i)
        if not keep:
            return None
        if len(keep) < len(block):
            jac = None if block.x_jacobian is None else ca.vertcat(*[block.x_jacobian[i, :] for i in keep])
            block = Block(block.name, ca.vertcat(*[block.expr[i] for i in keep]), [block.labels[i] for i in keep],
                          block.lb[keep], block.ub[keep], block.kind, block.penalised, block.curvature, jac)
        block.rows = range(self.m, self.m + len(block))
        self.m += len(block)
        self.blocks[block.name] = block
        return block

    # ------------------------------------------------------------------ stacked
    def g(self) -> ca.SX:
        return ca.vertcat(*[b.expr for b in self.blocks.values()]) if self.blocks else ca.SX(0, 1)

    def z(self) -> ca.SX:
        return ca.vertcat(*[v.sym for v in self.groups.values()]) if self.groups else ca.SX(0, 1)

    def written_jacobian(self, block: Block) -> ca.SX | None:
        """∂expr/∂z, shape=(m, n), of a block with its ``x_jacobian``: those columns for the group
        ``"x"``, AD's for the others (its slacks, if penalised); None for a block without."""
        if block.x_jacobian is None:
            return None
        cols = [block.x_jacobian if name == "x" else
                (ca.jacobian(block.expr, v.sym) if ca.depends_on(block.expr, v.sym) else ca.SX(len(block), len(v)))
                for name, v in self.groups.items()]
        return ca.horzcat(*cols)

    def curvature_mask(self) -> np.ndarray:
        """1 for rows whose curvature enters the Hessian, 0 otherwise, shape=(m,)."""
        out = np.ones(self.m)
        for b in self.blocks.values():
            if not b.curvature:
                out[b.rows.start:b.rows.stop] = 0.0
        return out

    def default_bounds(self):
        """(lbx, ubx, lbg, ubg) from the blocks' and groups' defaults."""
        lbx = np.concatenate([v.lb for v in self.groups.values()]) if self.groups else np.zeros(0)
        ubx = np.concatenate([v.ub for v in self.groups.values()]) if self.groups else np.zeros(0)
        lbg = np.concatenate([b.lb for b in self.blocks.values()]) if self.blocks else np.zeros(0)
        ubg = np.concatenate([b.ub for b in self.blocks.values()]) if self.blocks else np.zeros(0)
        return lbx, ubx, lbg, ubg

    def residuals(self, g: np.ndarray, lbg: np.ndarray, ubg: np.ndarray) -> dict[str, float]:
        """Largest bound violation per block (0 when satisfied), at constraint values ``g``."""
        out = {}
        viol = np.maximum(np.maximum(lbg - g, g - ubg), 0.0)
        for name, b in self.blocks.items():
            out[name] = float(viol[b.rows].max()) if len(b) else 0.0
        return out
