"""What a solve returns: :class:`NLPResult` and its :class:`ContactResult` entries."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

CONSTANT_INFEASIBLE = "Infeasible_Constant_Constraint"
NO_CONTACTS = "Infeasible_No_Contacts"
# Ipopt options of the contact-choosing phase of contacts.choose = "both" (the polish decides)
PHASE1_OPTIONS = {"tol": 1e-5, "acceptable_tol": 1e-3, "acceptable_iter": 3, "max_iter": 150}


# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ContactResult:
    """A contact of a solution (smooth model): ``point`` [m] shape=(3,), outward unit payload ``normal``
    shape=(3,), both in the hand root frame, soft-min ``distance`` [m] and mean normal force share
    ``normal_force`` (per unit total normal force)."""

    link: str
    payload: str
    point: np.ndarray
    normal: np.ndarray
    distance: float
    normal_force: float


@dataclass
class NLPResult:
    """Outcome of :meth:`NLP.solve`.

    Attributes:
        success: the last solver's ``stats()['success']`` (and no constant row violated).
        status: the last solver's ``return_status`` (Ipopt's, or the SQP's when it solved the
            start: ``phases[-1]["solver"]``; :data:`CONSTANT_INFEASIBLE` / :data:`NO_CONTACTS`
            when no solver was run).
        x: configuration variables, shape=(n,) (joints [rad], positions [m], quaternions).
        z: the full decision vector (x, wrench scales s, forces, slacks), shape=(layout.n,), for warm restarts.
        q: every joint [rad], shape=(nq,); poses: per payload (position [m] (3,), quaternion wxyz (4,)).
        objective: final objective value; s: wrench scale per payload, shape=(J,) (J payloads);
            q1_lower_bound: max(s/√d − |w|, 0) per payload, shape=(J,) (certified Q1 bound for the
            smooth contacts, see ``formulations/optimal.md``); sigma: σ = s/√d − sqrt(|w|² + δ²)
            itself, shape=(J,) (may be < 0).
        contacts: the active contacts (for ``free_contacts``: those chosen by the solver).
        iterations: solver iterations (summed over phases); wall_time [s] of the whole call.
        residuals: max bound violation per named block, plus ``"q_lim"`` (the configuration
            variables' bounds, as Ipopt returned them: up to its ``bound_relax_factor`` outside;
            ``x`` itself is clipped onto them).
        phases: per solver run (``"complementarity"``, ``"fixed"``...): its ``solver``
            (``"ipopt"``, ``"sqp"``; ``""`` when none ran), status, iterations, time [s].
        stats: raw ``solver.stats()`` of the last run.
        link_distances: (link, payload name) -> the smooth signed distance [m] of its distance
            row at the solution, for every link with a (non-constant) row; empty when Ipopt did
            not run.
    """

    success: bool
    status: str
    x: np.ndarray
    z: np.ndarray
    q: np.ndarray
    poses: list[tuple[np.ndarray, np.ndarray]]
    objective: float
    s: np.ndarray
    q1_lower_bound: np.ndarray
    contacts: list[ContactResult]
    iterations: int
    wall_time: float
    residuals: dict[str, float]
    phases: list[dict] = field(default_factory=list)
    stats: dict = field(default_factory=dict)
    sigma: np.ndarray = field(default_factory=lambda: np.zeros(0))
    link_distances: dict[tuple[str, str], float] = field(default_factory=dict)

    @property
    def max_residual(self) -> float:
        """The largest entry of ``residuals`` (0 when empty; nan when Ipopt did not run)."""
        return max(self.residuals.values(), default=0.0)
