"""The whole pipeline: warm starts → local NLP solves → verification on exact geometry → grasps.

    report = run(instance, "optimal", starts=8, seed=0)
    report.grasps          # verified, distinct grasps, best Q first (cxopt.grasp.Grasp)
    report.attempts        # one Attempt per start: Ipopt status, iterations, time, outcome

No grasp is reported that did not pass :class:`~cxopt.sets.verify.Verifier` (joint limits,
self-collision, obstacles, penetration ≤ tolerance, contacts on contact links, singularity,
exact Q > 0 and ≥ Q_min), whose NLP-active contacts are not within the contact tolerance of the
surface, or that repeats another grasp (:func:`~cxopt.pipeline.distinct.same_grasp`: the same
joints or the same contacts; of two the better is returned). A solution (converged, or at
Ipopt's iteration limit) whose faults all come from active contacts off the exact surface by
more than the tolerance, from links deeper in a payload than the tolerance or from links that
may not touch within the tolerance of one (sphere sets approximate box-like links to 2 mm;
exact Q then misses such a contact, one too deep penetrates, one kept at its clearance in the
smooth model touches) is solved again from itself with those links' distance rows shifted by
−(exact − smooth) (:meth:`cxopt.nlp.solve.NLP.solve` ``offsets``), then verified again, at most
``REFINE_ROUNDS`` times; so is a solution at Ipopt's iteration limit that has no fault on exact
geometry and meets the NLP's quality row (``adequate``'s σ ≥ Q_min) to ``STALLED_QUALITY``. A
start that fails with a palm contact among its active contacts is solved once more without it. :class:`Pipeline` solves one start at a time (what ``cxopt batch`` distributes);
:func:`run` loops over the starts and removes duplicates.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from functools import cached_property

from ..configuration import Configuration
from ..cxspace import CXSpace
from ..errors import InputError
from ..grasp import Grasp, make_grasp
from ..instance import Instance, as_instance
from ..nlp.build import build_nlp
from ..nlp.compile import use_jit
from ..nlp.ipopt_check import check_linear_solvers
from ..nlp.result import CONSTANT_INFEASIBLE, NO_CONTACTS
from ..nlp.formulation import Formulation, load_formulation
from ..sets import as_contacts, hand_parts
from ..sets.parts import PALM
from ..sets.quality import QualityAtLeast
from ..sets.verify import Verifier
from ..sim.pregrasp import PregraspChecker, pregrasp_record
from .distinct import grasp_point, representatives
from .loads import grasp_loads
from ..values import whole_number_problem
from .warmstart import WarmStart, WarmStarter, WarmStartSettings


DUPLICATE = "duplicate of a grasp already returned"   # the reason of a repeated grasp, then its start
CONTACT_GAP = "active contact"   # the reason an active contact is off the exact surface starts so
# the refinement starts at the converged point: a small barrier keeps Ipopt from leaving it
REFINE_OPTIONS = {"mu_init": 1e-5}
REFINE_ROUNDS = 2        # exact-distance refinements per start at most
# a point at the iteration limit without faults is solved once more only when its σ ≥ Q_min row
# (block "quality", adequate) holds to this: unmet (by 0.005–0.06 on the paper instance, whose
# contact pairs fall short of Q_min) the re-solves only repeat the limit (formulations/optimal.md)
STALLED_QUALITY = 1e-4


MAX_STARTS = 100_000       # the warm starter samples ~100 candidates a start: 10⁷ starts is all the memory


def check_starts_seed(starts, seed, names: tuple[str, str] = ("starts", "seed")) -> tuple[int, int]:
    """``(starts, seed)`` as ints if ``starts`` is a whole number from 1 to :data:`MAX_STARTS` and
    ``seed`` one ≥ 0 (a bool or a float is not); else :class:`~cxopt.errors.InputError` naming
    ``names`` (the CLI passes its flags)."""
    for value, name, lo, hi in ((starts, names[0], 1, MAX_STARTS), (seed, names[1], 0, None)):
        problem = whole_number_problem(value, lo, hi)
        if problem:
            raise InputError(name, "", problem)
    return int(starts), int(seed)


@dataclass
class Attempt:
    """One start: its index, the last solver's ``status``/``success`` (Ipopt's, or the SQP's:
    :attr:`solver_status`), ``iterations``, solve ``time`` [s],
    ``verified`` and the ``reasons`` it failed (empty when verified), exact ``quality``, and the
    ``grasp`` record (always present: failed attempts carry ``verification.passed = False``);
    ``verify_time`` [s]: the exact checks and contact loads (a refinement solve is in ``time``);
    ``start_score``: the warm start's ranking score, the exact Q of its near-contacts (:class:`WarmStart`);
    ``configuration``: the solution's :class:`~cxopt.configuration.Configuration` (after any
    refinement; the one verified and recorded in ``grasp``);
    ``duplicate_of``: the start whose grasp this one repeats (then not ``verified``)."""

    index: int
    status: str
    success: bool
    iterations: int
    time: float
    verified: bool
    reasons: list[str]
    quality: float
    start_score: float
    grasp: Grasp
    verify_time: float = 0.0
    configuration: Configuration = field(repr=False, default=None)
    duplicate_of: int | None = None

    @property
    def solver_status(self) -> str:
        """``status``, marked `` (SQP)`` or `` (dense SQP)`` when an SQP gave it (else Ipopt did,
        or no solver ran), and ``, fallback <formulation>`` when the fallback formulation solved
        the start again (:meth:`Pipeline.attempt`)."""
        solvers = self.grasp.solver.get("solvers") or [""]
        mark = {"sqp": " (SQP)", "dense_sqp": " (dense SQP)"}.get(solvers[-1], "")
        fell = ", fallback " + self.grasp.solver["formulation"] if "fallback_from" in self.grasp.solver else ""
        return self.status + mark + fell

    @property
    def passed(self) -> bool:
        """Passed verification, a duplicate included."""
        return self.verified or self.duplicate_of is not None


@dataclass
class SolveReport:
    """Outcome of :func:`run`: verified distinct ``grasps`` (best first), every attempt, timings [s]."""

    instance: str
    formulation: str
    seed: int
    grasps: list[Grasp]
    attempts: list[Attempt]
    timings: dict[str, float] = field(default_factory=dict)
    note: str = ""

    @property
    def verified_fraction(self) -> float:
        """Verified attempts over all attempts, in [0, 1] (duplicates count as not verified; 0 without attempts)."""
        return sum(a.verified for a in self.attempts) / len(self.attempts) if self.attempts else 0.0


class Pipeline:
    """Warm starts (built once, deterministic in ``seed``) and the solve + verification of each.

    The compiled NLP and the verifier are built once and reused for every start.
    """

    def __init__(self, instance: Instance | str | os.PathLike, formulation: str | os.PathLike | Formulation = "optimal",
                 starts: int = 8, seed: int = 0,
                 *, warm_start: WarmStartSettings | None = None, jit: bool | None = None):
        self.n_starts, self.seed = check_starts_seed(starts, seed)      # before any work
        form = load_formulation(formulation)
        check_linear_solvers(form)                                       # a bad file fails here too
        if form.fallback:
            check_linear_solvers(load_formulation(form.fallback))
        self.instance = as_instance(instance)
        if warm_start is not None and not isinstance(warm_start, WarmStartSettings):
            raise InputError(None, "warm_start", f"must be a WarmStartSettings or None, got {type(warm_start).__name__}")
        use_jit(jit)                                                     # a bad value fails here too
        self.formulation_name, self.formulation = formulation, form
        if warm_start is None:     # the formulation's (its [warm_start]), else the defaults
            warm_start = WarmStartSettings.of(form)
        self.warm_start_settings, self.jit = warm_start, jit
        self.timings: dict[str, float] = {}

    @cached_property
    def starts(self) -> list[WarmStart]:
        """The warm starts, best score first (built on first use; at most ``n_starts``, fewer when fewer are found)."""
        t0 = time.perf_counter()
        self.warm_starter = WarmStarter(self.instance, self.warm_start_settings)
        ws = self.warm_starter.starts(self.n_starts, self.seed)
        self.timings["warm_start"] = time.perf_counter() - t0
        return ws

    @cached_property
    def nlp(self):
        """The compiled :class:`~cxopt.nlp.solve.NLP` of the instance and formulation (built on first use)."""
        t0 = time.perf_counter()
        nlp = build_nlp(self.instance, self.formulation_name, jit=self.jit)
        self.timings["build"] = time.perf_counter() - t0
        return nlp

    @cached_property
    def fallback(self) -> "Pipeline | None":
        """The formulation's ``solver.fallback`` on the same starts, CX-space and verifier (None
        without one); its programme is built when a start first needs it."""
        form = self.formulation
        if not form.fallback:
            return None
        fb = Pipeline(self.instance, form.fallback, self.n_starts, self.seed, warm_start=self.warm_start_settings,
                      jit=self.jit)
        # shared, built once; the floor too, so the fallback's own palm re-solve sees it
        fb.__dict__.update(starts=self.starts, verifier=self.verifier, space=self.space, quality_floor=self.quality_floor)
        return fb

    @cached_property
    def quality_floor(self) -> float | None:
        """The exact quality a grasp needs under a formulation with a fallback and no quality set
        in its programme: max(Q_min, ``quality_floor``) (None otherwise: the verifier's Q > 0,
        ≥ Q_min). The fallback's pipeline is given this one's (:attr:`fallback`)."""
        form = self.formulation
        if not form.fallback or form.quality != "off":
            return None
        return max(self.instance.thresholds.q_min, form.quality_floor)

    @cached_property
    def verifier(self) -> Verifier:
        """The exact-geometry :class:`~cxopt.sets.verify.Verifier` of the instance (built once)."""
        return Verifier(self.instance)

    @cached_property
    def pregrasp_checker(self) -> PregraspChecker:
        """The pregrasp poses' exact tests, sharing the verifier's contact finder and sets."""
        return PregraspChecker(self.instance, self.verifier.finder, self.verifier.sets)

    @cached_property
    def space(self) -> CXSpace:
        """The instance's CX-space: maps a warm start's ``x`` shape=(dim,) to a configuration."""
        return CXSpace(self.instance)

    def _check(self, res):
        """(configuration, verification, reasons, exact distance [m] per active contact)."""
        inst = self.instance
        cfg = Configuration(inst, res.q, res.poses)
        if res.success:
            reasons = []
        elif res.status in (CONSTANT_INFEASIBLE, NO_CONTACTS):       # decided before Ipopt ran
            reasons = [f"{res.status} (before Ipopt ran): {res.stats.get('reason', '')}"]
        else:
            reasons = [f"Ipopt: {res.status}"]     # a failed SQP solve is always solved again by Ipopt
        ver = self.verifier.verify(cfg)
        reasons += ver.reasons
        names = [p.name for p in inst.payloads]
        exact = {}
        for c in res.contacts:
            d = self.verifier.finder.link_distance(cfg, c.link, names.index(c.payload)).distance
            exact[(c.link, c.payload)] = d
            if abs(d) > inst.thresholds.contact_tolerance:
                reasons.append(f"{CONTACT_GAP} {c.link} is {d * 1e3:.2f} mm from {c.payload} (exact geometry)")
        return cfg, ver, reasons, exact

    def _refinable(self, res, ver, exact: dict, restart: bool = True) -> bool:
        """Ipopt converged (or ran out of iterations) and every fault follows from the sphere
        sets' error, which a shifted distance row corrects: active contacts off the exact
        surface (then the quality may fail too: the exact measure does not see a contact beyond
        the tolerance), links deeper in a payload than the tolerance and links that may not
        touch within the tolerance of one, each with a distance row of its own; or Ipopt ran
        out of iterations at a point without any fault on exact geometry whose quality row
        σ ≥ Q_min, if any, holds to :data:`STALLED_QUALITY` (solved once more from there, when
        ``restart``: once an attempt; every such re-solve that verified converged the first time). An
        active contact off the exact surface must
        hold its smooth row (to the tolerance plus its link's sphere-set error): a gap where
        the row itself is unmet (Ipopt stopped short of it) is no sphere-set error. The refined
        solve is verified like any other (its own Ipopt status included)."""
        inst = self.instance
        tol = inst.thresholds.contact_tolerance
        gaps = {key for key, d in exact.items() if abs(d) > tol}
        errors = self.nlp.problem.sym.sphere_errors
        if any(abs(c.distance) > tol + errors.get(c.link, 0.0) for c in res.contacts
               if (c.link, c.payload) in gaps):
            return False
        deep = {(d.link, inst.payloads[d.payload].name) for d in ver.penetrating + ver.touching}
        converged = bool(res.success) or res.status == "Maximum_Iterations_Exceeded"
        allowed = ("quality", "penetration", "contact_link") if gaps else ("penetration", "contact_link")
        stalled = restart and self._stalled(res, ver)
        return (converged and (bool(gaps | deep) or stalled) and all(k in allowed for k in ver.kinds)
                and all(key in gaps or self.nlp.payload_row(*key) is not None for key in deep))

    @staticmethod
    def _stalled(res, ver) -> bool:
        """At the iteration limit without any fault on exact geometry, the quality row (if any)
        met to :data:`STALLED_QUALITY`: a point to solve once more from."""
        return (res.status == "Maximum_Iterations_Exceeded" and not ver.kinds
                and res.residuals.get(QualityAtLeast.name, 0.0) <= STALLED_QUALITY)

    def _offsets(self, res, cfg, ver, exact: dict, held: dict) -> dict:
        """(link, payload name) -> δ = exact − smooth distance [m] at ``res``, for every active
        contact, and for each link that penetrates or may not touch but does (or was held
        before; never loosened: δ ≤ 0)."""
        names = [p.name for p in self.instance.payloads]
        offsets = {(c.link, c.payload): exact[(c.link, c.payload)] - c.distance for c in res.contacts}
        others = set(held) | {(d.link, names[d.payload]) for d in ver.penetrating + ver.touching}
        for link, payload in sorted(others - set(offsets)):
            smooth = res.link_distances.get((link, payload))
            if smooth is not None:
                d = self.verifier.finder.link_distance(cfg, link, names.index(payload)).distance
                offsets[(link, payload)] = min(d - smooth, 0.0)
        return offsets

    def attempt(self, i: int, loads: bool = True) -> Attempt:
        """Solve start ``i`` (0 ≤ i < len(starts)) and verify the result on exact geometry. A
        solution whose faults all follow from the sphere sets' error (:meth:`_refinable`) is
        solved again with the distance rows of the active contacts and of the penetrating links
        shifted by exact − smooth (:meth:`_offsets`), and verified again; at most
        :data:`REFINE_ROUNDS` times (a contact that moves meets another part of the sphere set).
        A start that fails with a palm contact among its active contacts is solved once more
        from the same point without it (:meth:`_without_palm`); the attempt then reports that
        solve, its time and iterations counting both, and the grasp record the first
        (``solver["first_try"]``).
        ``loads``: a verified grasp's contact loads too (else :meth:`add_loads` later)."""
        n = len(self.starts)
        if whole_number_problem(i, 0, n - 1):
            raise InputError(None, "i", f"must be a start index, a whole number 0 ≤ i < {n}, got {i!r}")
        w = self.starts[i]
        a = self._attempt(i, w.contacts)
        rest = self._without_palm(w.contacts)
        if not a.verified and rest is not None:
            first = {"active_contacts": a.grasp.solver["active_contacts"], "status": a.status,
                     "iterations": a.iterations, "time": a.time, "reasons": a.reasons}
            a = _after(a, self._attempt(i, rest), "first_try", first)
        if not a.verified and self.fallback is not None:
            a = self._fall_back(i, a)
        if loads:
            self.add_loads(a)
        return a

    def _fall_back(self, i: int, a: Attempt) -> Attempt:
        """Start ``i`` solved again by the fallback formulation (its own retries, refinements and
        palm re-solve included) after attempt ``a`` failed; the attempt reports that solve, its
        time and iterations counting both, and the grasp record the first
        (``solver["fallback_from"]``). The fallback pipeline has this one's :attr:`quality_floor`
        (:attr:`fallback`): its grasps must meet it too."""
        fb = self.fallback
        b = fb.attempt(i, loads=False)
        if "build" in fb.timings:       # built on first need: one-off, listed with this build
            self.timings["build"] = self.timings.get("build", 0.0) + fb.timings.pop("build")
        first = {"formulation": a.grasp.solver["formulation"], "status": a.status,
                 "solvers": a.grasp.solver.get("solvers", []), "iterations": a.iterations, "time": a.time,
                 "reasons": a.reasons, **({"first_try": a.grasp.solver["first_try"]}
                                          if "first_try" in a.grasp.solver else {})}
        return _after(a, b, "fallback_from", first)

    @cached_property
    def _palm_links(self) -> set[str]:
        return set(hand_parts(self.instance.hand).get(PALM, []))

    def _without_palm(self, contacts) -> tuple | None:
        """The start's contacts without the palm's, when it has one and each payload keeps two
        (else None). A palm contact pins the payload's pose against the palm's large face; on
        the YCB meshes most starts with one stopped at Ipopt's iteration limit, and from the same
        point without it most converged and verified (``formulations/optimal.md``, "A palm
        contact that fails")."""
        rest = tuple(c for c in contacts if c.link not in self._palm_links)
        if len(rest) == len(contacts):
            return None
        if any(sum(c.payload == j for c in rest) < 2 for j in range(len(self.instance.payloads))):
            return None
        return rest

    def _attempt(self, i: int, contacts) -> Attempt:
        """Start ``i`` solved with the active ``contacts``, verified and refined (see :meth:`attempt`)."""
        inst, w = self.instance, self.starts[i]
        res = self.nlp.solve(self.space.point(w.x), contacts=contacts)
        t0 = time.perf_counter()
        cfg, ver, reasons, exact = self._check(res)
        solve_time, iterations, offsets = res.wall_time, res.iterations, {}
        solvers = [ph["solver"] for ph in res.phases if ph["solver"]]      # every run, refinements too
        rounds, restarted = 0, False
        while rounds < REFINE_ROUNDS and self._refinable(res, ver, exact, restart=not restarted):
            restarted = restarted or self._stalled(res, ver)
            offsets = self._offsets(res, cfg, ver, exact, offsets)
            t1 = time.perf_counter()
            again = self.nlp.solve(res, REFINE_OPTIONS, contacts=contacts, offsets=offsets)
            t0 += time.perf_counter() - t1            # verify_time: checks and loads, not this solve
            solve_time, iterations = solve_time + again.wall_time, iterations + again.iterations
            solvers += [ph["solver"] for ph in again.phases if ph["solver"]]
            res, rounds = again, rounds + 1
            cfg, ver, reasons, exact = self._check(res)
        if not reasons and self.quality_floor is not None and ver.quality < self.quality_floor:
            reasons.append(_under_floor(ver.quality, self.quality_floor))
        one = len(inst.payloads) == 1
        refined = {(lk if one else f"{lk}|{pl}"): round(v * 1e3, 4) for (lk, pl), v in offsets.items()}
        solver = {"method": "nlp", "formulation": self.nlp.formulation.name, "status": res.status,
                  "solvers": solvers,
                  "success": bool(res.success), "iterations": int(iterations), "time": float(solve_time),
                  "seed": self.seed, "start": i, "objective": float(res.objective),
                  **({"refined_offsets_mm": refined, "refinements": rounds} if rounds else {}),
                  "residuals": {k: float(v) for k, v in res.residuals.items()},
                  "active_contacts": [c.link for c in res.contacts],
                  "coordinates": self.space.names,
                  "path": [w.x.tolist(), self.space.coordinates_of(res.q, res.poses).tolist()]}
        verification = {**ver.to_dict(), "passed": not reasons, "reasons": reasons,
                        "checked_on": "exact geometry (coal)"}
        grasp = make_grasp(cfg, as_contacts(inst, ver.contacts),
                           {"measure": inst.quality_measure, "value": float(ver.quality)}, verification, solver)
        return Attempt(i, res.status, bool(res.success), int(iterations), float(solve_time), not reasons,
                       reasons, float(ver.quality), float(w.score), grasp, time.perf_counter() - t0, cfg)

    def add_loads(self, a: Attempt) -> None:
        """The contact loads and the pregrasp pose of a verified attempt, into its grasp record
        (its ``verify_time`` counts them)."""
        if not a.verified:
            return
        t0 = time.perf_counter()
        # verified: with the 6-D measure every payload's Q1 > 0 on the grasp's contacts
        a.grasp.loads = grasp_loads(self.instance, a.configuration, a.grasp.contacts,
                                    force_closure=self.instance.quality_measure == "q1")
        a.grasp.pregrasp = pregrasp_record(a.configuration, a.grasp.contacts, self.pregrasp_checker)
        a.verify_time += time.perf_counter() - t0


def _under_floor(q: float, floor: float) -> str:
    return f"quality {q:.4f} under max(Q_min, quality_floor) = {floor:.4f}"


def _after(a: Attempt, b: Attempt, key: str, record: dict) -> Attempt:
    """Attempt ``b``, a second solve of ``a``'s start, reporting both: ``record`` (what ``a`` was)
    in ``b``'s grasp record under ``key``, the times and iterations summed."""
    b.grasp.solver[key] = record
    b.iterations, b.time = a.iterations + b.iterations, a.time + b.time
    b.verify_time += a.verify_time
    b.grasp.solver.update(iterations=b.iterations, time=b.time)
    return b


def run(instance: Instance | str | os.PathLike, formulation: str | os.PathLike | Formulation = "optimal",
        starts: int = 8, seed: int = 0, *, warm_start: WarmStartSettings | None = None,
        jit: bool | None = None) -> SolveReport:
    """Solve ``instance`` from up to ``starts`` warm starts and verify every solution (module doc).

    Args:
        instance: a loaded :class:`~cxopt.instance.Instance`, or a shipped instance name
            (``"paper_utah_mit_sphere"``) or the path of an instance ``.toml``.
        formulation: a shipped formulation name (``"optimal"``, ``"adequate"``,
            ``"free_contacts"``), the path of a formulation ``.toml``, or a loaded
            :class:`~cxopt.nlp.formulation.Formulation`.
        starts: number of warm starts to solve from, a whole number ≥ 1 (fewer are solved when
            the warm starter finds fewer distinct samples near contact; ``SolveReport.note``
            says why when it finds none).
        seed: seed of the warm starts' random samples, a whole number ≥ 0; the same seed gives
            the same starts and grasps.
        warm_start: settings of the warm starter (default: :class:`WarmStartSettings` with the
            formulation's ``[warm_start]`` ``fixed_pose_combinations``; given, they replace both).
        jit: compile the NLP's functions to C (None: the ``CXOPT_JIT`` environment variable,
            default on).

    Returns:
        A :class:`SolveReport`: ``grasps`` (verified, distinct :class:`~cxopt.grasp.Grasp`
        records, best quality first), ``attempts`` (one :class:`Attempt` per start, failed ones
        with their reasons), ``timings`` [s] (``warm_start``, ``build``, ``solve``, ``verify``,
        ``total``; ``build`` is 0 when no programme was built: there was no start) and ``note``.

    Raises:
        InputError: ``starts`` or ``seed`` is not a whole number in range, ``warm_start`` or
            ``jit`` of another type;
            :class:`~cxopt.errors.InstanceError` / :class:`~cxopt.errors.FormulationError`: a bad
            instance or formulation file (both checked before any work).
    """
    t_all = time.perf_counter()
    pipe = Pipeline(instance, formulation, starts, seed, warm_start=warm_start, jit=jit)
    attempts = [pipe.attempt(i, loads=False) for i in range(len(pipe.starts))]
    passed = [a for a in attempts if a.verified]
    rep = representatives([grasp_point(a.grasp) for a in passed], [a.quality for a in passed])
    for a, r in zip(passed, rep):
        if passed[r] is not a:      # the same grasp as a better (or earlier) one
            a.verified, a.duplicate_of = False, passed[r].index
            a.reasons.append(f"{DUPLICATE} (start {a.duplicate_of})")
            a.grasp.verification.update(passed=False, reasons=a.reasons)
    for a in attempts:
        pipe.add_loads(a)             # the distinct grasps' (a repeat's would be thrown away)
    grasps = sorted((a.grasp for a in attempts if a.verified), key=lambda g: -g.quality["value"])
    timings = {"build": 0.0, **pipe.timings, "solve": sum(a.time for a in attempts),
               "verify": sum(a.verify_time for a in attempts), "total": time.perf_counter() - t_all}
    note = "" if pipe.starts else f"no warm start: {pipe.warm_starter.no_start_reason()}"
    return SolveReport(pipe.instance.name, formulation, seed, grasps, attempts, timings, note)


def solve(instance: Instance | str | os.PathLike, formulation: str | os.PathLike | Formulation = "optimal",
          starts: int = 8, seed: int = 0) -> list[Grasp]:
    """Verified, distinct grasps of ``instance``, best quality first: :func:`run`'s ``grasps``.

    Args:
        instance: a loaded :class:`~cxopt.instance.Instance`, a shipped instance name or an
            instance ``.toml`` path.
        formulation: a shipped formulation name, a formulation ``.toml`` path or a
            :class:`~cxopt.nlp.formulation.Formulation`.
        starts: number of warm starts, a whole number ≥ 1.
        seed: seed of the warm starts, a whole number ≥ 0.

    Returns:
        A list of :class:`~cxopt.grasp.Grasp` (joints [rad], payload poses [m] and contacts in
        the hand root frame, quality, verification, solver record; ``write_grasps`` saves them),
        possibly empty when no start verified (``run`` tells why).

    Raises:
        InputError (and its subclasses): bad arguments or input files, as :func:`run`.
    """
    return run(instance, formulation, starts, seed).grasps
