"""Formulation files: declarative TOML saying how the NLP is assembled from the CX-space sets.

A formulation names, for each set of the paper's eq. (2), whether it is a hard constraint, an
elastic penalty or absent; what the objective is; its weights; how the active contact set is
chosen; the solver (Ipopt, or an SQP tried first: :mod:`cxopt.nlp.sqp`) and its options
(Ipopt's with overrides for programmes that read a mesh). Files live in
:func:`cxopt.paths.formulations_dir` (``<name>.toml`` with its maths in ``<name>.md`` beside it).
Every key is checked: a bad file raises :class:`~cxopt.errors.FormulationError` naming the file
and the key.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ..errors import FormulationError
from ..paths import formulations_dir
from ..textfile import usable_path
from ..tomlread import Table, load_toml
from . import dense_sqp, sqp

CONTACT_CHOICES = ("warm_start", "complementarity", "both")
SET_MODES = ("hard", "penalty", "off")
SINGULARITY_MODES = ("hard", "barrier", "off")
QUALITY_MODES = ("objective", "constraint", "off")
HESSIANS = ("exact", "limited-memory")
# the first solver of each start: Ipopt, CasADi's sqpmethod (cxopt.nlp.sqp), cxopt's dense SQP
METHODS = ("ipopt", "sqp", "dense_sqp")
MAX_FIXED_POSE_COMBINATIONS = 1_000_000   # a draw costs ~0.15–0.3 ms (collision, quality): 10⁶ take minutes
# the linear solvers of CasADi's Ipopt: mumps and spral built in; HSL's need its library (libhsl,
# not on PyPI or Debian) at run time, else the first solve ends Invalid_Option, which cxopt reports
# as this file's error; pardiso is left out (without its library CasADi's Ipopt crashed)
LINEAR_SOLVERS = ("mumps", "spral", "ma27", "ma57", "ma77", "ma86", "ma97")
# [smoothing] ranges [m] (and counts): beyond them the sphere sets, the pruning samples or the soft
# minima take hours or all the memory, or degenerate (a sphere-set target above a link's size)
SMOOTHING_RANGES = {
    # softmin: at 3 mm the soft minimum's bias (≤ τ·log k) already puts a frozen link pair of the
    # paper instance below its self-collision margin, so no start could be solved
    "softmin": (0.0, 0.001), "contact_point_softmin": (0.0, 0.01),
    # ε of the cone per unit total normal force, ε [m] of the relaxed complementarity: beyond these
    # every start fails (a cone of 10⁶ holds no force)
    "cone_epsilon": (0.0, 0.1), "complementarity": (0.0, 0.01),
    "sphere_error": (2.5e-4, 0.02), "sphere_fine": (1e-4, 0.02),   # a box's two-sided set at 0.5 mm
    # takes minutes (Utah-MIT palm), at 0.1 mm hours; a capsule's inscribed one at 0.1 mm seconds
    "prune_samples": (1, 100_000),
}


@dataclass(frozen=True)
class Weights:
    """Objective weights (dimensionless unless stated; see the formulation pages).

    quality: weight of −σ (the certified Q1 lower bound); singularity: barrier weight;
    force: Tikhonov weight on Σ|f|²; proximity: weight of Σ((x − x_start)/range)²;
    penalty: weight of the elastic slacks [1/m] of sets in ``"penalty"`` mode;
    complementarity: weight [1/m] of Σ d_l φ̄_l when the solver chooses the contacts.
    """

    quality: float = 1.0
    singularity: float = 1e-3
    force: float = 1e-4
    proximity: float = 0.0
    penalty: float = 1000.0
    complementarity: float = 300.0


@dataclass(frozen=True)
class Smoothing:
    """Smoothing of the NLP's geometry.

    softmin: temperature τ [m] of the soft minimum over spheres (bias ≤ τ·log k);
    contact_point_softmin: τ [m] of the weights that place a sphere-set contact's point and
    normal on a payload other than a sphere (0: ``softmin``'s); the distance keeps ``softmin``;
    sphere_error, sphere_fine: sphere-set targets [m] of box-like and capsule-like links
    (:mod:`cxopt.nlp.spheres`);
    prune_distance: self-collision sphere pairs farther apart than margin + this [m] in every
    sampled configuration are dropped; prune_samples: number of those samples;
    cone_epsilon: ε of the smoothed friction cone (per unit total normal force);
    (ranges: :data:`SMOOTHING_RANGES`);
    complementarity: ε [m] of the relaxed complementarity rows d_l·φ̄_l ≤ ε (the penalty
    weight ``weights.complementarity`` drives the products to 0; the polish makes contacts exact);
    clearance_curvature: the self-collision and obstacle rows' second derivatives enter the
    Hessian (off by default: exact while those rows are inactive, and far cheaper);
    singularity_curvature: the same for the hard singularity rows d_s² ≥ d_s,min² (on by
    default; off, the Hessian drops ~80 % of its instructions on the Allegro).
    """

    softmin: float = 2e-4
    contact_point_softmin: float = 0.0
    sphere_error: float = 0.002
    sphere_fine: float = 0.0005
    prune_distance: float = 0.01
    prune_samples: int = 3000
    cone_epsilon: float = 1e-3
    complementarity: float = 1e-4
    clearance_curvature: bool = False
    singularity_curvature: bool = True


@dataclass(frozen=True)
class Formulation:
    """A parsed formulation file (see ``formulations/*.md``)."""

    name: str
    path: Path | None
    description: str
    contacts: str = "warm_start"
    payload: str = "hard"
    self_collision: str = "hard"
    obstacles: str = "hard"
    singularity: str = "barrier"
    quality: str = "objective"
    quality_floor: float = 0.01
    weights: Weights = field(default_factory=Weights)
    smoothing: Smoothing = field(default_factory=Smoothing)
    ipopt: dict = field(default_factory=dict)
    # options of one retry from the same start when the first solve fails (empty: no retry)
    ipopt_retry: dict = field(default_factory=lambda: dict(RETRY_DEFAULT))
    # over ipopt / ipopt_retry in a programme that reads a mesh (its spline through taps)
    ipopt_mesh: dict = field(default_factory=dict)
    ipopt_retry_mesh: dict = field(default_factory=dict)
    # the warm starter's draws at a fixed payload pose (None: as at each sampled free pose)
    fixed_pose_combinations: int | None = None
    # "sqp" / "dense_sqp": each start solved first by CasADi's sqpmethod (options: sqp) or by
    # cxopt's dense SQP (options: sqp, its own), by Ipopt if that fails
    solver: str = "ipopt"
    sqp: dict = field(default_factory=dict)
    # a formulation (name or path) that solves a start again when this one's grasp does not verify
    # or its exact quality is under max(Q_min, quality_floor) (cxopt.pipeline.run); "": none
    fallback: str = ""

    @property
    def key(self) -> str:
        """Content hash of what shapes the compiled programme (weights and Ipopt options are
        solve-time parameters): two formulations with the same key share a compiled NLP."""
        d = self._settings()
        for k in ("weights", "ipopt", "ipopt_retry", "ipopt_mesh", "ipopt_retry_mesh", "quality_floor",
                  "fixed_pose_combinations", "solver", "sqp", "fallback"):
            d.pop(k, None)
        d["smoothing"].pop("complementarity")
        return _content_hash(d)

    @property
    def settings_key(self) -> str:
        """Content hash of every setting, :attr:`key`'s and the solve-time ones (weights,
        ``quality_floor``, the solver and its options, the warm start's
        ``fixed_pose_combinations``): two
        formulations with the same settings key give the same grasps. ``name``, ``description``
        and ``path`` are labels, not settings."""
        return _content_hash(self._settings())

    def _settings(self) -> dict:
        d = asdict(self)
        for k in ("path", "name", "description"):
            d.pop(k)
        # unset keys: the hashes of the settings before these keys existed (batch files keep their digests)
        if d["fixed_pose_combinations"] is None:
            d.pop("fixed_pose_combinations")
        if d["solver"] == "ipopt" and not d["sqp"]:
            d.pop("solver"), d.pop("sqp")
        if d["smoothing"]["singularity_curvature"] or d["singularity"] != "hard":   # no rows: no effect
            d["smoothing"].pop("singularity_curvature")
        if not d["fallback"]:
            d.pop("fallback")
        else:       # what the fallback gives is part of this formulation's grasps
            d["fallback"] = load_formulation(d["fallback"]).settings_key
        return d

    def ipopt_for(self, mesh: bool) -> dict:
        """Ipopt options of a first solve; ``mesh``: the programme reads a mesh."""
        return {**self.ipopt, **self.ipopt_mesh} if mesh else dict(self.ipopt)

    def retry_for(self, mesh: bool) -> dict:
        """Options of the retry after a failed first solve (over :meth:`ipopt_for`'s; empty: no
        retry); ``mesh``: the programme reads a mesh."""
        return {**self.ipopt_retry, **self.ipopt_retry_mesh} if mesh else dict(self.ipopt_retry)

    @property
    def free_contacts(self) -> bool:
        """The solver chooses contacts (complementarity rows are part of the NLP)."""
        return self.contacts in ("complementarity", "both")


def _content_hash(d: dict) -> str:
    """16 hex digits of SHA-1 over ``d`` as canonical JSON (the same in every process)."""
    return hashlib.sha1(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()[:16]


def formulation_names() -> list[str]:
    """Shipped formulation names (``*.toml`` stems of :func:`cxopt.paths.formulations_dir`)."""
    folder = formulations_dir()
    return sorted(p.stem for p in folder.glob("*.toml")) if folder.is_dir() else []


def resolve_formulation_path(name_or_path: str | Path) -> Path:
    text = str(name_or_path)
    path = usable_path(text, FormulationError)       # first: the shipped candidate has the same name
    candidate = formulations_dir() / f"{text}.toml"
    if candidate.is_file():
        return candidate
    if path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise FormulationError(path, "", "formulation file not found")
        return path
    raise FormulationError(text, "", f"no such formulation (shipped: {', '.join(formulation_names())}; "
                                     "or give a .toml path)")


def load_formulation(name_or_path: "str | Path | Formulation", _nested: bool = False) -> Formulation:
    """A formulation by shipped name or path (a :class:`Formulation` passes through).
    ``_nested``: loaded as another's ``solver.fallback`` (its own fallback read, not loaded)."""
    if isinstance(name_or_path, Formulation):
        return name_or_path
    path = resolve_formulation_path(name_or_path)
    top = Table(load_toml(path, FormulationError), path, "", FormulationError)
    top.allow("name", "description", "contacts", "sets", "objective", "weights", "smoothing", "ipopt", "ipopt_retry",
               "ipopt_mesh", "ipopt_retry_mesh", "warm_start", "solver", "sqp")
    contacts = top.table("contacts", {})
    contacts.allow("choose")
    sets = top.table("sets", {})
    sets.allow("payload", "self", "obstacles", "singularity", "quality")
    objective = top.table("objective", {})
    objective.allow("quality_floor")
    warm = top.table("warm_start", {})
    warm.allow("fixed_pose_combinations")
    solver = top.table("solver", {})
    solver.allow("method", "fallback")
    d = Formulation("", None, "")
    method = solver.str("method", d.solver, choices=METHODS)
    sqp_table = top.table("sqp", {})
    w = _weights(top.table("weights", {}))
    s = _smoothing(top.table("smoothing", {}))
    form = Formulation(
        name=top.str("name", path.stem), path=path.resolve(), description=top.str("description", ""),
        contacts=contacts.str("choose", d.contacts, choices=CONTACT_CHOICES),
        payload=sets.str("payload", d.payload, choices=SET_MODES),
        self_collision=sets.str("self", d.self_collision, choices=SET_MODES),
        obstacles=sets.str("obstacles", d.obstacles, choices=SET_MODES),
        singularity=sets.str("singularity", d.singularity, choices=SINGULARITY_MODES),
        quality=sets.str("quality", d.quality, choices=QUALITY_MODES),
        quality_floor=objective.num("quality_floor", d.quality_floor, nonnegative=True),
        weights=w, smoothing=s, ipopt=_ipopt(top.table("ipopt", {})),
        ipopt_retry=_ipopt(top.table("ipopt_retry", dict(RETRY_DEFAULT))),
        ipopt_mesh=_ipopt(top.table("ipopt_mesh", {})), ipopt_retry_mesh=_ipopt(top.table("ipopt_retry_mesh", {})),
        fixed_pose_combinations=_whole(warm, "fixed_pose_combinations", 1, MAX_FIXED_POSE_COMBINATIONS),
        solver=method, sqp=_sqp_options(sqp_table, dense_sqp if method == "dense_sqp" else sqp),
        fallback=_fallback(solver, path, _nested))
    if form.sqp and form.solver == "ipopt":
        top.fail("sqp", "options of an SQP that solver.method = \"ipopt\" never runs: set solver.method = \"sqp\" or \"dense_sqp\"")
    if form.quality == "off" and form.free_contacts:
        top.fail("contacts.choose", f"{form.contacts!r} chooses contacts by their forces, which "
                                    "sets.quality = \"off\" leaves out: choose \"warm_start\"")
    if not _objective_terms(form):
        top.fail("weights", "the objective is empty (every term off or weighted 0): give a weight, "
                            "e.g. weights.proximity")
    return form


def _sqp_options(t: Table, module) -> dict:
    """The ``[sqp]`` table checked key by key by ``module``'s ``option_problem``
    (:mod:`cxopt.nlp.sqp`'s for CasADi's sqpmethod, :mod:`cxopt.nlp.dense_sqp`'s for cxopt's)."""
    for k, v in t.data.items():
        problem = module.option_problem(k, v)
        if problem:
            t.fail(k, problem)
    return dict(t.data)


def _fallback(solver: Table, path: Path, nested: bool) -> str:
    """``solver.fallback``: a shipped formulation's name, or a ``.toml`` path read from the file's
    folder (kept absolute), of a formulation that loads and has no fallback of its own; "" when
    unset. In a file loaded as another's fallback (``nested``) the value is only read: a fallback
    there is refused by the file that named it."""
    name = solver.str("fallback", "")
    if not name or nested:
        return name
    is_path = name.endswith(".toml") or "/" in name
    if is_path:
        target = (path.parent / name).resolve()         # an absolute name stays itself
        if not target.is_file():
            solver.fail("fallback", f"{name!r}: no such file (a path is read from the file's folder, {path.parent})")
    elif name in formulation_names():
        target = resolve_formulation_path(name).resolve()
    else:
        solver.fail("fallback", f"{name!r} is no shipped formulation ({', '.join(formulation_names())}; "
                                "or give a .toml path)")
    if target == path.resolve():
        solver.fail("fallback", "names this formulation itself")
    try:
        fb = load_formulation(target, _nested=True)
    except FormulationError as exc:
        solver.fail("fallback", f"{name!r} does not load: {exc}")
    if fb.fallback:
        solver.fail("fallback", f"{name!r} has a fallback of its own ({fb.fallback!r}): one level only")
    return str(target) if is_path else name


def _objective_terms(form: Formulation) -> list[str]:
    """The objective's terms that ``form`` switches on with a weight > 0 (``formulations/optimal.md``)."""
    w = form.weights
    on = {"quality": form.quality == "objective" and w.quality > 0,
          "force": form.quality != "off" and w.force > 0,
          "singularity": form.singularity == "barrier" and w.singularity > 0,
          "proximity": w.proximity > 0,
          "penalty": "penalty" in (form.payload, form.self_collision, form.obstacles) and w.penalty > 0,
          "complementarity": form.free_contacts and form.quality != "off" and w.complementarity > 0}
    return [k for k, v in on.items() if v]


def _whole(t: Table, key: str, lo: int, hi: int) -> int | None:
    """A whole number from ``lo`` to ``hi`` at ``key``, or None when the key is absent."""
    from ..values import whole_number_problem

    if key not in t.data:
        return None
    problem = whole_number_problem(t.data[key], lo, hi)
    if problem:
        t.fail(key, problem)
    return int(t.data[key])


def _weights(t: Table) -> Weights:
    d = Weights()
    t.allow(*asdict(d))
    return Weights(**{k: t.num(k, v, nonnegative=True) for k, v in asdict(d).items()})


def _smoothing(t: Table) -> Smoothing:
    d = Smoothing()
    t.allow(*asdict(d))
    vals = {k: t.num(k, v, positive=k not in ("prune_distance", "contact_point_softmin"), nonnegative=True)
            for k, v in asdict(d).items() if not isinstance(v, bool)}
    for k, v in asdict(d).items():
        if isinstance(v, bool):
            vals[k] = t.data.get(k, v)
            if not isinstance(vals[k], bool):
                t.fail(k, f"must be true or false, got {vals[k]!r}")
    n = vals["prune_samples"]
    if isinstance(t.data.get("prune_samples", 0), float):   # 3000.0 too: a count, as every count key
        t.fail("prune_samples", f"must be a whole number, got {t.data['prune_samples']!r}")
    for k, (lo, hi) in SMOOTHING_RANGES.items():
        if not lo <= vals[k] <= hi:             # softmin's 0 is already out (positive)
            t.fail(k, f"must be between {lo:g} and {hi:g}{'' if k == 'prune_samples' else ' [m]'}, "
                      f"got {vals[k]:g}")
    vals["prune_samples"] = int(n)
    return Smoothing(**vals)


_IPOPT_FORCED = ("print_level", "sb")
# a failed adaptive-μ solve (typically Maximum_Iterations_Exceeded, cycling on a degenerate force
# block) is retried once with a monotone barrier started small
RETRY_DEFAULT = {"mu_strategy": "monotone", "mu_init": 0.01, "max_iter": 150}


def _ipopt(t: Table) -> dict:
    """Ipopt options, each checked by Ipopt (:mod:`cxopt.nlp.ipopt_check`: known, of its type,
    in its range), then passed through (print options are forced by the solver)."""
    from .ipopt_check import check_options

    out = {}
    for k, v in t.data.items():
        if k in _IPOPT_FORCED:
            t.fail(k, "is set by cxopt (the solver is always silent)")
        if isinstance(v, bool) or not isinstance(v, (int, float, str)):
            t.fail(k, f"must be a number or a string, got {type(v).__name__}")
        if k == "hessian_approximation" and v not in HESSIANS:
            t.fail(k, f"must be one of {', '.join(HESSIANS)}, got {v!r}")
        if k == "linear_solver" and v not in LINEAR_SOLVERS:
            t.fail(k, f"must be one of {', '.join(LINEAR_SOLVERS)} (HSL's ma* need its library), got {v!r}")
        out[k] = v
    check_options(out, t.fail)
    return out
