"""The grid baseline (paper sec. V) on any instance, with the dimensional decomposition (sec. IV).

Pipeline, each stage counted:

1. Ψ_pyld,i of every part on its own subspace (active finger: n_i + m dims; palm and frozen
   fingers: m dims); boundary cells ∂Ψ_pyld,i of the active fingers.
2. Candidates: one boundary cell per active finger, joined on the shared coordinates (the pose),
   where the palm and frozen fingers are free of the payload or touching it (on their boundary).
3. Ψ_self⊥: Ψ_self,i (finger with itself, the palm and the frozen fingers; n_i dims) on the
   candidates' joint cells, Ψ_self,ij (n_i + n_j dims) on the candidates' cell pairs.
4. (``sets="all"``) Ψ_obst⊥ and payload overlaps, Ψ_ds>ds,min at each finger's contact point,
   Ψ_q,lim. The paper's run (``sets="paper"``) shows only Ψ_pyld, Ψ_self and Q.
5. Q (the instance's measure) of each survivor's contacts; survivors sorted by Q.

Sets of many dimensions are evaluated lazily: only on the cells the earlier stages keep.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from itertools import combinations

import numpy as np

from ..configuration import payload_center
from ..errors import CxoptError
from ..sets.contacts import ContactFinder, LinkDistance
from ..sets.joint_limits import JointLimits
from ..sets.obstacles import ObstacleCollision, PayloadPayloadCollision
from ..sets.parts import hand_parts, joint_coords, part_joints
from ..sets.quality import QualityAtLeast
from ..sets.self_collision import FingerPairCollision, FingerSelfCollision
from ..sets.singularity import NearSingularity
from .axes import MAX_CELLS, GridAxes
from .combine import Table, boundary_table, coords_of, join
from .decompose import PartGrid, evaluate_part, joint_q, parts_of, pose_coords, pose_placements
from .forecast import Forecast
from .points import GridPoint

SET_MODES = ("all", "paper")


class GridTooLarge(CxoptError):
    """The requested grid exceeds the cell or combination budget; ``stages``, ``subspaces`` and
    ``times`` hold what was done before stopping. The command line asked for it (``--resolution``
    against ``--max-cells`` / ``--max-combos``), so the CLI exits with 2 as for other bad input."""

    exit_code = 2

    def __init__(self, message: str, stages=None, subspaces=None, times=None):
        super().__init__(message)
        self.stages = list(stages or [])
        self.subspaces = list(subspaces or [])
        self.times = dict(times or {})


@dataclass
class Subspace:
    """One decomposed search: the set, its dimension, the cells of its full subgrid, and how many
    of them were evaluated (exact tests run on distinct cells)."""

    set: str
    coords: list[str]
    full_cells: int
    evaluated: int
    time: float

    @property
    def dim(self) -> int:
        return len(self.coords)


@dataclass
class GridRun:
    """Everything the grid found; see :func:`run_grid`. Survivor arrays are in ``rows`` order;
    ``order`` sorts survivors by Q, best first."""

    instance: object
    axes: GridAxes
    sets_mode: str
    parts: dict[str, PartGrid]
    tables: list[Table]
    rows: np.ndarray                         # (n_candidates, n_active) rows into the tables
    stages: list[tuple[str, int]]
    subspaces: list[Subspace]
    survivors: np.ndarray                    # indices into rows
    self_free: np.ndarray                    # indices into rows free of self-collision
    quality: np.ndarray                      # Q per survivor
    contacts: list[list[LinkDistance]]       # per survivor
    pair_maps: dict[tuple[int, int], np.ndarray] = field(default_factory=dict)  # see pair_map()
    joint_cells: list[np.ndarray] = field(default_factory=list)  # per table: unique joint cells
    joint_inv: list[np.ndarray] = field(default_factory=list)    # per table: row -> joint cell
    times: dict[str, float] = field(default_factory=dict)

    @property
    def order(self) -> np.ndarray:
        """Positions in ``survivors`` (and ``quality``, ``contacts``) by Q, best first (stable), shape=(n,)."""
        return np.argsort(-self.quality, kind="stable")

    @property
    def fingers(self) -> list[str]:
        """The active fingers, one per table, in table order (the columns of ``rows``)."""
        return [t.finger for t in self.tables]

    def count(self, stage: str) -> int:
        """The count ``stages`` records for ``stage`` (cells or candidates left; KeyError if unknown)."""
        return dict(self.stages)[stage]

    def x_of(self, candidate: int) -> np.ndarray:
        """CX vector of candidate ``candidate`` (an index into ``rows``), shape=(dim,)."""
        coords = coords_of(self.tables, self.rows[candidate:candidate + 1])
        return self.axes.point({k: int(v[0]) for k, v in coords.items()})


def _full_grid_cells(axes: GridAxes) -> int:
    return int(np.prod([float(n) for n in axes.counts])) if axes.counts else 1


def run_grid(instance, counts: list[int] | None = None, *, sets: str = "all", max_cells: int = MAX_CELLS,
             max_combos: int = 5_000_000, axes: GridAxes | None = None, progress=None, notice=None) -> GridRun:
    """Run the grid baseline on ``instance`` with ``counts[k]`` values on CX coordinate k (or on
    the given ``axes``, e.g. with edited axis values).

    ``max_cells`` bounds the cells of one decomposed subgrid, ``max_combos`` the candidates
    (:class:`GridTooLarge` beyond). ``progress(msg)`` is called between stages; ``notice(line)``
    at most once, early in the quality stage, when it will take longer than
    :data:`cxopt.grid.forecast.NOTICE_SECONDS` (:class:`~cxopt.grid.forecast.Forecast`).
    """
    from ..cxspace import CXSpace

    if sets not in SET_MODES:
        raise ValueError(f"sets must be one of {SET_MODES}, got {sets!r}")
    say = progress or (lambda msg: None)
    times: dict[str, float] = {}
    axes = axes if axes is not None else GridAxes(CXSpace(instance), counts)
    space = axes.space
    hand = instance.hand
    names = space.names
    tol = instance.thresholds.contact_tolerance
    point = GridPoint(instance)
    pose = pose_coords(space)
    subspaces: list[Subspace] = []

    # 1. Ψ_pyld,i per part ---------------------------------------------------------------
    t0 = time.perf_counter()
    cells = {part: axes.size(joint_coords(space, part_joints(hand, part)) + pose) for part in parts_of(instance)}
    for part, n in cells.items():       # every budget before the pose cells' placements (10⁶ at a 6-D pose)
        if n > max_cells:
            res = axes.counts[0] if len(set(axes.counts)) == 1 else ",".join(map(str, axes.counts))
            raise GridTooLarge(f"Ψ_pyld[{part}] would need {n} cells at --resolution {res} (> --max-cells "
                               f"{max_cells}): lower --resolution or raise --max-cells", [], subspaces, times)
    placements = pose_placements(axes, pose)
    parts: dict[str, PartGrid] = {}
    for part, n in cells.items():
        say(f"payload collision of {part}: {n} cells")
        pg = evaluate_part(instance, axes, part, placements, point)
        parts[part] = pg
        subspaces.append(Subspace(f"payload[{part}]", [names[k] for k in pg.sub], axes.size(pg.sub),
                                  axes.size(pg.sub), pg.time))
    active = [p for p in parts if parts[p].active]
    passive = [p for p in parts if not parts[p].active]
    times["payload"] = time.perf_counter() - t0
    tables = [boundary_table(parts[f]) for f in active]
    stages: list[tuple[str, int]] = [("grid cells (full product)", _full_grid_cells(axes))]
    for f in active:
        stages.append((f"cells of {f}", int(parts[f].collision.size)))
        stages.append((f"in collision {f}", int(parts[f].collision.sum())))
        stages.append((f"boundary {f}", int(parts[f].boundary.sum())))

    # 2. candidates ----------------------------------------------------------------------
    t0 = time.perf_counter()
    try:
        rows = join(tables, axes.counts, max_rows=max_combos)
    except MemoryError as exc:
        raise GridTooLarge(f"{exc} (--max-combos)", stages, subspaces, times) from None
    coords = coords_of(tables, rows)
    keep = np.ones(len(rows), dtype=bool)
    for p in passive:
        pg = parts[p]
        missing = [k for k in pg.sub if k not in coords]
        if missing:   # a passive part's coordinate no active finger shares: any of its cells
            ok = pg.allowed.reshape(axes.shape([k for k in pg.sub if k in coords]) + (-1,)).any(axis=-1) \
                if len(missing) < len(pg.sub) else np.array(pg.allowed.any())
        else:
            ok = pg.allowed
        idx = tuple(coords[k] for k in pg.sub if k in coords)
        keep &= ok[idx] if idx else bool(ok)
    rows = rows[keep]
    coords = {k: v[keep] for k, v in coords.items()}
    stages.append(("every active finger on its boundary", len(rows)))
    times["combine"] = time.perf_counter() - t0
    say(f"{len(rows)} candidates")

    # unique joint cells per table
    joint_cells, joint_inv = [], []
    for f, t in zip(active, tables):
        nj = len(parts[f].joints)
        u, inv = np.unique(t.cells[:, :nj], axis=0, return_inverse=True)
        joint_cells.append(u)
        joint_inv.append(inv.reshape(-1))

    # 3. self-collision ------------------------------------------------------------------
    t0 = time.perf_counter()
    geo_fingers = [f.name for f in hand.fingers if hand_parts(hand)[f.name]]
    frozen = [f for f in geo_fingers if f not in active]
    # constant part: frozen fingers with themselves, the palm and each other, at the nominal q
    point.set_q(instance.q_nominal)
    const = [FingerSelfCollision(instance, f) for f in frozen] + \
        [FingerPairCollision(instance, a, b) for a, b in combinations(frozen, 2)]
    const_hit = any(s.contains(point) for s in const)
    alive = np.ones(len(rows), dtype=bool) & (not const_hit)
    for t_i, f in enumerate(active):
        t1 = time.perf_counter()
        sets_i = [FingerSelfCollision(instance, f)] + [FingerPairCollision(instance, f, g) for g in frozen]
        used = np.unique(joint_inv[t_i][rows[:, t_i]]) if len(rows) else np.zeros(0, dtype=int)
        hit = np.zeros(len(joint_cells[t_i]), dtype=bool)
        for u in used:
            q = joint_q(axes, parts[f].joints, joint_cells[t_i][u])
            hit[u] = any(s.contains_q(q) for s in sets_i)
        alive &= ~hit[joint_inv[t_i][rows[:, t_i]]] if len(rows) else alive
        subspaces.append(Subspace(f"self[{f}]", [names[k] for k in parts[f].joints],
                                  axes.size(parts[f].joints), len(used), time.perf_counter() - t1))
    pair_maps: dict[tuple[int, int], np.ndarray] = {}
    for a, b in combinations(range(len(active)), 2):
        t1 = time.perf_counter()
        s_ab = FingerPairCollision(instance, active[a], active[b])
        na, nb = len(joint_cells[a]), len(joint_cells[b])
        pm = np.full((na, nb), -1, dtype=np.int8)          # -1 not evaluated, 0 free, 1 collision
        ua = joint_inv[a][rows[:, a]]
        ub = joint_inv[b][rows[:, b]]
        key = np.unique(ua * nb + ub) if len(rows) else np.zeros(0, dtype=np.int64)
        ja, jb = parts[active[a]].joints, parts[active[b]].joints
        for kk in key:
            i, j = divmod(int(kk), nb)
            q = joint_q(axes, ja, joint_cells[a][i])
            pm[i, j] = 1 if s_ab.contains_q(joint_q(axes, jb, joint_cells[b][j], base=q)) else 0
        pair_maps[(a, b)] = pm
        if len(rows):
            alive &= pm[ua, ub] == 0
        subspaces.append(Subspace(f"self[{active[a]},{active[b]}]", [names[k] for k in ja + jb],
                                  axes.size(ja + jb), len(key), time.perf_counter() - t1))
    self_free = np.flatnonzero(alive)
    stages.append(("free of self-collision", int(alive.sum())))
    times["self"] = time.perf_counter() - t0
    say(f"{int(alive.sum())} free of self-collision")

    # per-row contacts of the active fingers and per-pose contacts of the passive parts
    finder = ContactFinder(instance, exact_depth=False)
    plinks = hand_parts(hand)
    row_contacts: dict[tuple[int, int], list[LinkDistance]] = {}
    pose_contacts: dict[int, list[LinkDistance]] = {}

    def pose_cell_id(cand: int) -> int:
        if not pose:
            return 0
        idx = tuple(int(coords[k][cand]) for k in pose)
        return int(np.ravel_multi_index(idx, axes.shape(pose)))

    def set_row(t_i: int, r: int) -> None:
        f = active[t_i]
        cell = tables[t_i].cells[r]
        nj = len(parts[f].joints)
        point.set_q(joint_q(axes, parts[f].joints, cell[:nj]))
        if pose:
            pid = int(np.ravel_multi_index(tuple(cell[nj:]), axes.shape(pose)))
            point.set_poses(*placements[pid])

    def contacts_of_row(t_i: int, r: int) -> list[LinkDistance]:
        if (t_i, r) not in row_contacts:
            set_row(t_i, r)
            row_contacts[(t_i, r)] = finder.contacts(point, tol, links=plinks[active[t_i]])
        return row_contacts[(t_i, r)]

    def contacts_of_pose(pid: int) -> list[LinkDistance]:
        if pid not in pose_contacts:
            point.set_q(instance.q_nominal)
            point.set_poses(*placements[pid])
            links = [lk for p in passive for lk in plinks[p]]
            pose_contacts[pid] = finder.contacts(point, tol, links=links) if links else []
        return pose_contacts[pid]

    # 4. the other sets ------------------------------------------------------------------
    if sets == "all":
        t0 = time.perf_counter()
        obst = [(p, k) for p in parts for k in range(len(instance.obstacles))]
        if obst or len(instance.payloads) > 1:
            cache: dict = {}
            osets = {p: [ObstacleCollision(instance, p, k) for k in range(len(instance.obstacles))] for p in parts}
            psets = [PayloadPayloadCollision(instance, a, b) for a, b in combinations(range(len(instance.payloads)), 2)]
            for cand in np.flatnonzero(alive):
                for t_i, f in enumerate(active):
                    r = int(rows[cand, t_i])
                    if ("row", t_i, r) not in cache:
                        set_row(t_i, r)
                        cache[("row", t_i, r)] = any(s.contains(point) for s in osets[f])
                    if cache[("row", t_i, r)]:
                        alive[cand] = False
                pid = pose_cell_id(cand)
                if ("pose", pid) not in cache:
                    point.set_q(instance.q_nominal)
                    if pose:
                        point.set_poses(*placements[pid])
                    cache[("pose", pid)] = any(s.contains(point) for p in passive for s in osets[p]) or \
                        any(s.contains(point) for s in psets)
                if cache[("pose", pid)]:
                    alive[cand] = False
            stages.append(("free of obstacles", int(alive.sum())))
        sing = {f: NearSingularity(instance, f, finder=finder) for f in active}
        sing_cache: dict[tuple[int, int], bool] = {}
        for cand in np.flatnonzero(alive):
            for t_i, f in enumerate(active):
                r = int(rows[cand, t_i])
                if (t_i, r) not in sing_cache:
                    found = contacts_of_row(t_i, r)
                    set_row(t_i, r)
                    best = min(found, key=lambda d: d.distance) if found else None
                    d_s = sing[f].measure(point, best.link, best.hand_point) if best else sing[f].measure(point)
                    sing_cache[(t_i, r)] = d_s <= sing[f].d_min
                if sing_cache[(t_i, r)]:
                    alive[cand] = False
                    break
        stages.append(("not near a singularity", int(alive.sum())))
        say(f"{int(alive.sum())} not near a singularity")
        lim = JointLimits(instance)
        idx = np.flatnonzero(alive)
        Q = np.tile(instance.q_nominal, (len(idx), 1))
        for k in coords:
            c = space.coordinates[k]
            if c.kind == "joint":
                Q[:, c.index] = axes.values[k][coords[k][idx]]
        alive[idx[~lim.contains_batch(Q)]] = False
        stages.append(("within joint limits", int(alive.sum())))
        times["other sets"] = time.perf_counter() - t0

    # 5. quality -------------------------------------------------------------------------
    t0 = time.perf_counter()
    qset = QualityAtLeast(instance, finder=finder)
    survivors = np.flatnonzero(alive)
    quality = np.zeros(len(survivors))
    contacts: list[list[LinkDistance]] = []
    say(f"quality of {len(survivors)} survivors")
    step = max(1, len(survivors) // 10)
    forecast = Forecast(len(survivors), notice)
    for s_i, cand in enumerate(survivors):
        if s_i and s_i % step == 0:
            say(f"quality: {s_i} of {len(survivors)}")
        found = [d for t_i in range(len(active)) for d in contacts_of_row(t_i, int(rows[cand, t_i]))]
        pid = pose_cell_id(cand)
        found += contacts_of_pose(pid)
        centers = [payload_center(p.shape, M) for p, M in zip(instance.payloads, placements[pid][1])]
        quality[s_i] = qset.of_contacts(found, centers)
        contacts.append(found)
        forecast.step(s_i + 1)
    times["quality"] = time.perf_counter() - t0
    stages.append(("with Q > 0", int((quality > 0).sum())))
    stages.append(("with Q = 0", int((quality <= 0).sum())))
    if qset.q_min > 0:
        stages.append((f"with Q >= Q_min ({qset.q_min:g})", int((quality >= qset.q_min).sum())))
    return GridRun(instance, axes, sets, parts, tables, rows, stages, subspaces, survivors, self_free,
                   quality, contacts, pair_maps, joint_cells, joint_inv, times)
