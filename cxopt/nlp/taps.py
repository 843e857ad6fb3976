"""Geometry sampled at the iterate: spline data as inputs of the programme's functions.

A mesh payload's smooth distance is a tensor cubic B-spline (:class:`~cxopt.geometry.mesh.TriangleMesh`).
Inside CasADi expressions its second and third derivatives would go through generic call-node
AD (one derivative-function call per direction and point: ~0.25 s per Hessian on the Allegro
with 617 sphere centres). Instead, each set of points p where the programme reads the spline is
a *tap*: the expression is the spline's Taylor model of order r ≤ 3 about a data point ȳ,

    s(p) = Σ_{|α| ≤ r} ∂^α s(ȳ) (p − ȳ)^α / α!,

with ȳ, the 20 partials ∂^α s(ȳ) (|α| ≤ 3) and the grid's corners as extra inputs of the
functions (:data:`N_DATA` a point). Every function is called with ȳ = clamp(p(x)) at its own x
(:class:`TapData`, numpy, :class:`~cxopt.geometry._spline.TensorSpline`), where the model and its
derivatives up to order r in x equal the spline's: values, gradients, Jacobians and the
Lagrangian's Hessian are exact, and the compiled C holds no constant of the mesh. Maths and
measurements: ``formulations/geometry.md`` ("Mesh, in the NLP: taps").
"""

from __future__ import annotations

import casadi as ca
import numpy as np

N_DATA = 29   # per tap point: ȳ (3), the value and partials of order ≤ 3 (20), the grid's corners (3 + 3)


class Taps:
    """Registry of the taps of one symbolic programme (``SymbolicPoint.taps``).

    A tap's points may depend on earlier taps' data (a weighted centre whose weights come from
    distances read through taps): each tap has a *level*, one more than the deepest tap its
    points read, and the data are computed level by level."""

    def __init__(self):
        self._items: list[tuple[object, ca.SX, ca.SX, int]] = []   # (shape, data (29, k), points (3, k), level)
        # every callback made, kept alive here: CasADi functions hold callbacks by reference only
        self._data: list[TapData] = []

    def __bool__(self) -> bool:
        return bool(self._items)

    def add(self, shape, points: ca.SX) -> ca.SX:
        """Register ``shape``'s spline read at ``points`` shape=(3, k) (in its frame, on its grid);
        returns the data symbols, shape=(29, k): rows ȳ (3), the partials
        (:data:`~cxopt.geometry._spline.ORDERS`), the grid's lower and upper corners."""
        level = 0
        for lv in sorted(self.levels, reverse=True):
            if ca.depends_on(points, self._symbols(lv)):
                level = lv + 1
                break
        data = ca.SX.sym(f"tap{len(self._items)}", N_DATA, points.shape[1])
        self._items.append((shape, data, points, level))
        return data

    @property
    def levels(self) -> list[int]:
        return sorted({it[3] for it in self._items})

    def _of(self, level: int):
        return [it for it in self._items if it[3] == level]

    def _symbols(self, level: int) -> ca.SX:
        return ca.vertcat(*[ca.vec(d) for _, d, _, _ in self._of(level)])

    @property
    def symbols(self) -> ca.SX:
        """Every tap's data symbols, one column, level by level."""
        return ca.vertcat(*[self._symbols(lv) for lv in self.levels]) if self._items else ca.SX(0, 1)

    def values(self, inputs: list, args: list) -> ca.MX:
        """The data of every tap (ordered as :attr:`symbols`) as an MX expression of ``args``, the
        MX counterparts of the SX ``inputs`` that the taps' points are expressions of."""
        syms, vals = [], []
        for lv in self.levels:
            items = self._of(lv)
            where = ca.Function(f"tap_points_{lv}", [*inputs, *syms], [ca.vertcat(*[ca.vec(p) for _, _, p, _ in items])])
            layout = [(shape, p.shape[1]) for shape, _, p, _ in items]
            data = next((d for d in self._data if d.layout == layout), None)
            if data is None:   # a new level, or taps added since an earlier function was made
                data = TapData(f"tap_data_{lv}", layout)
                self._data.append(data)
            vals.append(data(where(*args, *vals)))
            syms.append(self._symbols(lv))
        return ca.vertcat(*vals)

    def close(self, name: str, inputs: list, outputs: list, names_in=None, names_out=None) -> ca.Function:
        """``ca.Function(name, inputs, outputs)`` with every tap's data computed from the inputs
        (an MX function around the SX one; a plain SX function when no output reads a tap)."""
        sym = self.symbols
        if not self._items or not any(ca.depends_on(o, sym) for o in outputs if o.numel()):
            return _function(name, inputs, outputs, names_in, names_out)
        inner = ca.Function(name + "_sx", [*inputs, sym], outputs)
        args = [ca.MX.sym(f"i{i}", s.sparsity()) for i, s in enumerate(inputs)]
        return _function(name, args, inner(*args, self.values(inputs, args)), names_in, names_out)


def _function(name, inputs, outputs, names_in, names_out) -> ca.Function:
    if names_in is None:
        return ca.Function(name, inputs, list(outputs))
    return ca.Function(name, inputs, list(outputs), names_in, names_out)


class TapData(ca.Callback):
    """``points`` (one column, 3 per tap point) -> data (:data:`N_DATA` per point, one column):
    the CasADi-callable numeric side of :class:`Taps`. Keeps its last few results (Ipopt reads
    f, g, their derivatives and the Hessian at one iterate)."""

    def __init__(self, name: str, layout: list[tuple[object, int]]):
        ca.Callback.__init__(self)
        self.layout = layout
        self._n = sum(k for _, k in layout)
        rows: dict[int, list[int]] = {}      # rows of each shape's points: one spline call per shape
        shapes: dict[int, object] = {}
        start = 0
        for shape, k in layout:
            rows.setdefault(id(shape), []).extend(range(start, start + k))
            shapes[id(shape)] = shape
            start += k
        self._groups = [(shapes[i], np.array(r, dtype=int)) for i, r in rows.items()]
        self._memo: dict[bytes, np.ndarray] = {}
        self.construct(name, {"enable_fd": False})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(3 * self._n, 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(N_DATA * self._n, 1)

    # The data's derivative in the points is declared zero: the model's derivatives with the
    # data held fixed are the spline's (module docstring), so CasADi's own derivatives of a
    # closed function (e.g. Ipopt's final multipliers) come out exact as well.
    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        x = ca.MX.sym("x", 3 * self._n, 1)
        out = ca.MX.sym("out", N_DATA * self._n, 1)
        return ca.Function(name, [x, out], [ca.MX(N_DATA * self._n, 3 * self._n)], inames, onames, opts)

    # CasADi's buffer interface: the arguments and results as memoryviews of its own memory (no
    # DM built or read: ~18 k numbers a call on the Allegro with 617 sphere centres)
    def has_eval_buffer(self):
        return True

    def eval_buffer(self, arg, res):
        x = np.frombuffer(arg[0], dtype=np.float64)
        key = x.tobytes()
        out = self._memo.get(key)
        if out is None:
            out = self.evaluate(x)
            if len(self._memo) >= 4:
                self._memo.pop(next(iter(self._memo)))
            self._memo[key] = out
        np.frombuffer(res[0], dtype=np.float64)[:] = out
        return 0

    def evaluate(self, x: np.ndarray) -> np.ndarray:
        """Data of every point, shape=(N_DATA * n,), from points ``x``, shape=(3 * n,); one spline
        evaluation per shape."""
        P = x.reshape(-1, 3)
        out = np.empty((len(P), N_DATA))
        out[:, :3] = P
        for shape, rows in self._groups:
            lo, hi = shape.grid_bounds()
            out[rows, 3:23] = shape.spline_derivatives(P[rows])
            out[rows, 23:26], out[rows, 26:29] = lo, hi
        return out.reshape(-1)

