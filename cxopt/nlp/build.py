"""Assembling the NLP of an instance and a formulation (maths: ``formulations/optimal.md``).

One compiled programme per (instance, formulation structure, K slots): every contact-capable
(link, payload) pair is a *candidate*; K force slots per payload are bound to candidates by
one-hot parameters, so a contact set only changes bounds and parameters — an active contact's
distance row gets ub = 0 (∂Ψ_pyld equality), its slot's forces and cone rows are freed; unused
slots keep their forces at 0 (which Ipopt removes). Starts with different contact sets share one
compiled solver; :func:`build_nlp` caches it. When the solver chooses the contacts
(``free_contacts``) every candidate is a slot of its own.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..sets import (FingerPairCollision, FingerSelfCollision, ObstacleCollision,
                    PayloadCollision, PayloadPayloadCollision, QualityAtLeast, instance_sets)
from . import rows as R
from .blocks import Block, Layout, VarGroup
from .compile import make_solver
from .formulation import Formulation, load_formulation
from .surrogate import WrenchSurrogate
from .symbolic import SymbolicPoint

INF = np.inf


@dataclass
class Problem:
    """The symbolic programme and everything needed to solve and read it (built once).

    Attributes:
        instance, formulation, sym (:class:`~cxopt.nlp.symbolic.SymbolicPoint`), surrogate.
        layout: variable groups and constraint blocks by name.
        f: objective (SX); p: parameter column; params: name -> range in p (``x_ref``,
            ``barrier`` (one switch per slot), ``selection`` (the slots' one-hot vectors),
            ``weights`` (:data:`WEIGHT_ORDER`: the formulation's)).
        candidates: (link, payload index) pairs that may carry a contact.
        payload_rows: (link, payload) -> (block name, label) of its distance row.
        slots: K bound slots per payload, or None (one slot per candidate).
        relaxed: (block, label, lower bound) of self-collision rows whose bound was lowered
            (links that sit side by side closer than margin + sphere error, see
            :func:`_relax_by_samples`).
    """

    instance: object
    formulation: Formulation
    sym: SymbolicPoint
    surrogate: WrenchSurrogate
    layout: Layout
    f: ca.SX
    p: ca.SX
    params: dict[str, range]
    candidates: list[tuple[str, int]]
    payload_rows: dict[tuple[str, int], tuple[str, str]]
    slots: int | None
    q_min: float
    relaxed: list = field(default_factory=list)
    build_time: float = 0.0


def default_slots(instance) -> int:
    """K bound slots per payload: one per finger with a free joint, one more (≥ 2)."""
    return max(2, len(instance.active_fingers) + 1)


def assemble(instance, form: Formulation, slots: int | None = None) -> Problem:
    """Build the symbolic programme (no solver). ``slots``: K per payload for fixed contacts
    (default :func:`default_slots`); ignored when the solver chooses the contacts."""
    sm = form.smoothing
    th = instance.thresholds
    sym = SymbolicPoint(instance, tau=sm.softmin, sphere_error=sm.sphere_error, sphere_fine=sm.sphere_fine,
                        prune_distance=sm.prune_distance, prune_samples=sm.prune_samples,
                        tau_point=sm.contact_point_softmin)
    hand = instance.hand
    J = len(instance.payloads)
    candidates = [(lk, j) for j in range(J) for lk in hand.contact_links if lk in sym.spheres]
    K = None if form.free_contacts else (slots or default_slots(instance))

    def gram_det(link, j):
        if form.singularity == "off":
            return ca.SX(1.0)
        d2 = R.contact_jacobian_measure(sym, link, j)
        return ca.SX(1.0) if d2 is None else d2

    sur = WrenchSurrogate.build(sym, candidates, K, sm.cone_epsilon, gram_det)
    sym.quality = sur

    # ---------------------------------------------------------------- variables
    z_all = ca.vertcat(sym.x, sur.s, ca.vec(sur.w), sur.force_variables)
    lay = Layout(lambda e: not ca.depends_on(e, z_all))
    lay.add_group(VarGroup("x", sym.x, sym.names, [v.lower for v in sym.variables],
                           [v.upper for v in sym.variables]))
    # |f| ≤ √(1+μ²)·φ and Σφ = 1 bound every feasible force, scale and centre; explicit (loose)
    # bounds keep infeasible iterates from wandering off (Ipopt then reports infeasibility)
    fmax = 2.0 * math.sqrt(1.0 + instance.friction ** 2)
    lay.add_group(VarGroup("s", sur.s, [p.name for p in instance.payloads], -2.0 * fmax, 2.0 * fmax))
    axes = ["fx", "fy", "fz", "tx", "ty", "tz"][:sur.d]
    lay.add_group(VarGroup("w", ca.vec(sur.w), [f"{p.name}.{a}" for p in instance.payloads for a in axes],
                           -2.0 * fmax, 2.0 * fmax))
    lay.add_group(VarGroup("f", sur.force_variables, sur.force_labels(), 0.0, 0.0))
    t = None
    if J > 1 and form.quality == "objective":
        t = ca.SX.sym("t")
        lay.add_group(VarGroup("t", t, ["min_quality"], -INF, INF))

    # ---------------------------------------------------------------- set blocks
    payload_rows = {}
    relaxed: list[tuple[str, str, float]] = []
    penalised: list[Block] = []
    q_min = max(th.q_min, form.quality_floor) if form.quality == "constraint" else 0.0

    def add(name, rows: R.Rows, lb, ub, mode="hard", kind="set", curvature=True):
        if mode == "off" or len(rows) == 0:
            return None
        b = lay.add_block(Block(name, rows.expr, rows.labels, lb, ub, kind, mode == "penalty", curvature,
                                rows.jacobian))
        if b is not None and b.penalised:
            penalised.append(b)
        return b

    # each collision set's own smooth rows (CXSet.rows); the bounds are the formulation's
    for s in instance_sets(instance):
        if isinstance(s, PayloadCollision):
            rows = s.rows(sym)
            # links that may not touch keep clear of the verifier's contact band
            clear = 1.1 * th.contact_tolerance
            add(s.name, rows, np.array([0.0 if lk in hand.contact_links else clear for lk in rows.labels]),
                INF, form.payload)
            for lk in rows.labels:
                payload_rows[(lk, s.payload)] = (s.name, lk)
        elif isinstance(s, (FingerSelfCollision, FingerPairCollision)) and form.self_collision != "off":
            rows = s.rows(sym)
            b = add(s.name, rows, th.self_margin + np.array(rows.extra), INF, form.self_collision,
                    curvature=sm.clearance_curvature)
            if b is not None:
                relaxed += _relax_by_samples(sym, b, th.self_margin)
            for c in lay.constants:  # frozen link pairs: the same artefact, one value
                if c.block == s.name and th.self_margin <= c.value < c.lb:
                    c.lb = c.value - 1e-4
                    relaxed.append((c.block, c.label, c.lb))
        elif isinstance(s, ObstacleCollision) and form.obstacles != "off":
            rows = s.rows(sym)
            # the sphere sets' error as margin: the exact links then clear the obstacle
            add(s.name, rows, np.array(rows.extra), INF, form.obstacles, curvature=sm.clearance_curvature)
        elif isinstance(s, PayloadPayloadCollision) and form.obstacles != "off":
            # payloads keep apart by more than the contact band (their contact carries no force here)
            add(s.name, s.rows(sym), 1.1 * th.contact_tolerance, INF, form.obstacles,
                curvature=sm.clearance_curvature)
        elif isinstance(s, QualityAtLeast) and form.quality == "constraint":
            # σ_j ≥ Q_min, the set's rows Q_min − σ_j ≤ 0 with Q_min as a bound set per solve
            add(s.name, R.Rows.of([sur.value(j) for j in range(J)], [p.name for p in instance.payloads]), q_min, INF)
        # JointLimits: variable bounds; NearSingularity: per contact slot (the bound candidate's
        # contact-Jacobian measure, the set's rows per slot), below
    sym.save_pruning()
    if form.singularity == "hard":
        add("singular", sur.singularity_rows(th.singularity_min), -INF, INF,  # lb = 0 for used slots
            curvature=sm.singularity_curvature)

    # ---------------------------------------------------------------- auxiliary and surrogate rows
    for p in instance.payloads:
        qi = sym.quaternion_indices(p.name)
        if qi:
            add(f"quaternion[{p.name}]", R.Rows.of([ca.sumsqr(sym.x[qi]) - 1.0], ["norm"]), 0.0, 0.0, kind="auxiliary")
    if form.quality != "off":
        for j, p in enumerate(instance.payloads):
            add(f"wrench[{p.name}]", sur.wrench_rows(j), 0.0, 0.0, kind="surrogate")
            add(f"force_sum[{p.name}]", sur.force_sum_rows(j), 0.0, 0.0, kind="surrogate")
        add("cone", sur.cone_rows(relaxed=False), -INF, INF, kind="surrogate")
        if form.free_contacts:
            add("cone_relaxed", sur.cone_rows(relaxed=True), -INF, INF, kind="surrogate")
            add("complementarity", sur.complementarity_rows(), -INF, INF, kind="surrogate")
        if t is not None:
            add("quality_min", R.Rows.of([sur.value(j) - t for j in range(J)], [p.name for p in instance.payloads]),
                0.0, INF, kind="auxiliary")

    # ---------------------------------------------------------------- elastic slacks
    slack_terms = []
    for b in penalised:
        lo = ca.SX.sym(f"slo_{len(slack_terms)}", len(b), 1)
        hi = ca.SX.sym(f"shi_{len(slack_terms)}", len(b), 1)
        lay.add_group(VarGroup(f"slack_lo[{b.name}]", lo, b.labels, 0.0, INF))
        lay.add_group(VarGroup(f"slack_hi[{b.name}]", hi, b.labels, 0.0, INF))
        b.expr = b.expr + lo - hi
        slack_terms.append(ca.sum1(lo) + ca.sum1(hi))

    # ---------------------------------------------------------------- parameters and objective
    x_ref = ca.SX.sym("x_ref", sym.n, 1)
    n_slots = len(sur.slots)
    w_bar = ca.SX.sym("barrier", n_slots, 1)
    sel = sur.selection_parameters
    wq, wf, ws, wp, wpen, wc = (ca.SX.sym(f"w_{n}") for n in WEIGHT_ORDER)
    weights = ca.vertcat(wq, wf, ws, wp, wpen, wc)
    n0 = sym.n + n_slots + sel.numel()
    params = {"x_ref": range(0, sym.n), "barrier": range(sym.n, sym.n + n_slots),
              "selection": range(sym.n + n_slots, n0), "weights": range(n0, n0 + len(WEIGHT_ORDER))}
    # weights are parameters: changing one never recompiles (see Problem.weight_vector)
    f = ca.SX(0)
    if form.quality == "objective":
        f = f - wq * (t if t is not None else sur.value(0))
    if form.quality != "off":
        f = f + wf * sur.force_norm2()
    if form.singularity == "barrier" and n_slots:
        bar = ca.vertcat(*[-ca.log(c.gram_det + th.singularity_min ** 2) for c in sur.slots])
        f = f + ws * ca.dot(w_bar, bar)
    if sym.n:
        scale = np.array([_range(v) for v in sym.variables])
        f = f + wp * ca.sumsqr((sym.x - x_ref) / ca.DM(scale))
    if slack_terms:
        f = f + wpen * sum(slack_terms)
    if form.free_contacts and form.quality != "off":
        # penalised complementarity Σ d_l φ̄_l (exact-penalty style; the rows d_l φ̄_l ≤ ε bound it)
        f = f + wc * ca.sum1(sur.complementarity_rows().expr)
    return Problem(instance, form, sym, sur, lay, f, ca.vertcat(x_ref, w_bar, sel, weights), params, candidates,
                   payload_rows, K, q_min, relaxed)


WEIGHT_ORDER = ("quality", "force", "singularity", "proximity", "penalty", "complementarity")


def weight_vector(weights) -> np.ndarray:
    """The ``weights`` parameters, shape=(6,), from a :class:`~cxopt.nlp.formulation.Weights`."""
    return np.array([getattr(weights, k) for k in WEIGHT_ORDER], float)


def nominal_x(sym) -> np.ndarray:
    """The instance's nominal configuration as NLP variables, shape=(n,)."""
    inst = sym.instance
    out = np.zeros(sym.n)
    for k, v in enumerate(sym.variables):
        if v.kind == "joint":
            out[k] = inst.q_nominal[v.index]
        else:
            p = inst.payload(v.owner)
            out[k] = (p.position if v.kind == "position" else p.quaternion)[v.index]
    return out


def _relax_by_samples(sym, block: Block, margin: float) -> list[tuple[str, str, float]]:
    """Self-collision rows whose links never come within ``margin`` in the sampled
    configurations (nominal included) but sit closer than the row's bound (margin + sphere
    error) — neighbouring links side by side —: lower the bound to their sampled minimum
    minus 0.1 mm, so the sphere-set error cannot make the nominal hand infeasible."""
    from .pruning import sample_configurations

    Q = sample_configurations(sym.instance, min(sym.prune_samples, 1000))
    X = np.tile(nominal_x(sym), (len(Q), 1))
    for k, v in enumerate(sym.variables):
        if v.kind == "joint":
            X[:, k] = Q[:, v.index]
    f = sym.taps.close("rows", [sym.x], [block.expr]).map(len(Q))
    low = np.array(f(X.T)).reshape(len(block), len(Q)).min(axis=1)
    out = []
    for i, v in enumerate(low):
        if margin <= v < block.lb[i]:
            block.lb[i] = v - 1e-4
            out.append((block.name, block.labels[i], float(block.lb[i])))
    return out


def _range(v) -> float:
    """Scale of a variable for the proximity term: its bound range (1 if unbounded/degenerate)."""
    span = v.upper - v.lower
    return span if math.isfinite(span) and span > 1e-9 else 1.0


# ---------------------------------------------------------------------------------------------
_CACHE: "OrderedDict[tuple, object]" = OrderedDict()
_CACHE_SIZE = 16


def build_nlp(instance, formulation: "str | Formulation" = "optimal", contacts=None, *,
              slots: int | None = None, jit: bool | None = None, cache: bool = True):
    """The NLP of ``instance`` under ``formulation``, ready to solve, with default ``contacts``.

    Args:
        instance: a loaded :class:`~cxopt.instance.Instance`, or a shipped instance name or
            ``.toml`` path (loaded with :func:`~cxopt.instance.load_instance`).
        formulation: a shipped name (``"optimal"``, ``"adequate"``, ``"free_contacts"``), a
            ``.toml`` path or a :class:`~cxopt.nlp.formulation.Formulation`.
        contacts: the default active contact set for :meth:`NLP.solve` — (link, payload name)
            pairs, link names (single payload), or grasp-file / coal contacts; see
            :func:`cxopt.nlp.solve.contact_set`. Ignored for ``contacts.choose =
            "complementarity"``.
        slots: K, the most contacts per payload the fixed-contact programme takes (default
            :func:`default_slots`, or more if ``contacts`` has more); a solve with more contacts
            builds (once) a bigger variant.
        jit: compile the NLP's functions to C (``None``: the ``CXOPT_JIT`` environment variable,
            default on); falls back to interpreted functions if compilation fails.
        cache: reuse the compiled programme of an earlier call with the same instance object,
            formulation content, ``jit`` and slot count (a contact set within the slots never
            forces a rebuild; one with more contacts on a payload builds, once, a bigger variant).
    """
    from ..errors import InputError
    from ..instance import as_instance
    from ..values import whole_number_problem
    from .compile import use_jit as resolve_jit
    from .ipopt_check import check_linear_solvers
    from .solve import NLP, contact_set

    instance = as_instance(instance)
    form = load_formulation(formulation)
    check_linear_solvers(form)
    use_jit = resolve_jit(jit)
    problem = None if slots is None else whole_number_problem(slots, 1)
    if problem:
        raise InputError(None, "slots", f"{problem} (or None: the default)")
    K = None
    if not form.free_contacts:
        per_payload = [sum(1 for c in contact_set(instance, contacts) if c[1] == j) for j in range(len(instance.payloads))]
        K = max([slots or default_slots(instance), *per_payload])
    nlp = NLP(compiled_nlp(instance, form, K, use_jit, cache), contacts, formulation=form, jit=use_jit, cache=cache)
    nlp._solver(None)    # the first solver made (and an SQP formulation's Ipopt options checked) here
    return nlp


def compiled_nlp(instance, form: Formulation, slots: int | None, jit: bool, cache: bool = True):
    """The (cached) compiled programme for ``slots`` bound slots per payload (None: free contacts)."""
    import time

    key = (id(instance), form.key, slots, jit)
    compiled = _CACHE.get(key) if cache else None
    if compiled is None or compiled.problem.instance is not instance:
        t0 = time.perf_counter()
        problem = assemble(instance, form, slots)
        problem.build_time = time.perf_counter() - t0
        compiled = make_solver(problem, jit)
        if cache:
            _CACHE[key] = compiled
            while len(_CACHE) > _CACHE_SIZE:
                _CACHE.popitem(last=False)
    else:
        _CACHE.move_to_end(key)
    return compiled


def clear_cache() -> None:
    """Forget every compiled programme."""
    _CACHE.clear()
