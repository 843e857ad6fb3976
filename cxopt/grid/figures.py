"""Figures of a grid run, after the paper's (matplotlib, Agg backend, PNG).

* :func:`finger_map` — figs. 1–2: a finger's collision states over its two joints ("x" in
  collision, "o" boundary ∂Ψ_pyld,i, "·" free).
* :func:`pair_map` — fig. 3: finger-pair self-collision over the two fingers' boundary cells,
  dashed lines between boundary components (palm side first, then fingernail side).
* :func:`sorted_quality` — fig. 4; :func:`contact_counts` — fig. 6 (same order).
* :func:`grasp_3d`, :func:`top_grasps` — 3-D pictures of grasps (fig. 5).
"""

from __future__ import annotations

import math
from pathlib import Path

import coal
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from .search import GridRun  # noqa: E402


def _axis_label(run: GridRun, k: int) -> tuple[str, np.ndarray]:
    c = run.axes.space.coordinates[k]
    vals = run.axes.values[k]
    if c.kind in ("joint", "rotation"):
        return f"{c.name} [deg]", np.degrees(vals)
    return f"{c.name} [mm]", vals * 1e3


def finger_map(run: GridRun, finger: str, path: Path) -> Path:
    """Figs. 1–2 for ``finger``: its first two subspace axes (others projected: a cell shows "o"
    if any cell behind it is boundary, else "x" if any is in collision)."""
    pg = run.parts[finger]
    col, bnd = pg.collision, pg.boundary
    while col.ndim > 2:
        col, bnd = col.any(axis=-1), bnd.any(axis=-1)
    if col.ndim == 1:
        col, bnd = col[:, None], bnd[:, None]
    fig, ax = plt.subplots(figsize=(5, 4.6))
    k0 = pg.sub[0]
    lx, vx = _axis_label(run, k0)
    if len(pg.sub) > 1:
        ly, vy = _axis_label(run, pg.sub[1])
    else:
        ly, vy = "", np.zeros(1)
    X, Y = np.meshgrid(vx, vy, indexing="ij")
    free = ~col
    inner = col & ~bnd
    ax.scatter(X[free], Y[free], marker=".", c="0.6", s=12, label="free")
    ax.scatter(X[inner], Y[inner], marker="x", c="tab:red", s=40, label="in collision")
    ax.scatter(X[bnd], Y[bnd], marker="o", facecolors="none", edgecolors="tab:blue", s=60,
               label="boundary ∂Ψ_pyld")
    ax.set_xlabel(lx)
    ax.set_ylabel(ly)
    proj = " (projected)" if pg.collision.ndim > 2 else ""
    ax.set_title(f"{run.instance.name}: {finger} – payload{proj}\n"
                 f"{int(pg.boundary.sum())} boundary of {pg.collision.size} cells")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=3, fontsize=8, frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _splits(component: np.ndarray) -> list[float]:
    return [i - 0.5 for i in range(1, len(component)) if component[i] != component[i - 1]]


def pair_map(run: GridRun, a: int, b: int, path: Path) -> Path:
    """Fig. 3 for active fingers ``a`` (horizontal) and ``b`` (vertical): "x" where Ψ_self,ab
    holds, "+" where a finger collides with itself/the palm/frozen fingers, "·" free."""
    ta, tb = run.tables[a], run.tables[b]
    pm = run.pair_maps[(a, b)]
    ua, ub = run.joint_inv[a], run.joint_inv[b]
    M = pm[np.ix_(ua, ub)]                              # table rows a × table rows b
    self_hit = np.zeros_like(M, dtype=bool)
    free_rows = set(map(int, run.self_free))
    cand = {(int(r[a]), int(r[b])): i for i, r in enumerate(run.rows)}
    for (i, j), c in cand.items():
        if c not in free_rows and M[i, j] == 0:
            self_hit[i, j] = True
    I, J = np.meshgrid(np.arange(len(ua)), np.arange(len(ub)), indexing="ij")
    fig, ax = plt.subplots(figsize=(5.5, 5))
    ax.scatter(I[M == 0], J[M == 0], marker=".", c="0.6", s=10, label="free")
    ax.scatter(I[M == 1], J[M == 1], marker="x", c="tab:red", s=30, label=f"{ta.finger}–{tb.finger} collision")
    if self_hit.any():
        ax.scatter(I[self_hit], J[self_hit], marker="+", c="tab:orange", s=30, label="other self-collision")
    for x in _splits(ta.component):
        ax.axvline(x, ls="--", c="k", lw=0.8)
    for y in _splits(tb.component):
        ax.axhline(y, ls="--", c="k", lw=0.8)
    ax.set_xlabel(f"{ta.finger} boundary cells (ordered)")
    ax.set_ylabel(f"{tb.finger} boundary cells (ordered)")
    n_free = len(run.self_free)
    ax.set_title(f"self-collision among {len(run.rows)} double contacts: {n_free} free")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3, fontsize=8, frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def sorted_quality(run: GridRun, path: Path) -> Path:
    """Fig. 4: survivors' Q in ascending order."""
    q = np.sort(run.quality)
    fig, ax = plt.subplots(figsize=(6, 3.6))
    ax.plot(np.arange(len(q)), q, ".-", ms=3, lw=0.8)
    ax.set_xlabel("configuration (sorted by quality)")
    ax.set_ylabel(f"{run.instance.quality_measure}")
    ax.set_title(f"sorted qualities of {len(q)} configurations; {int((q <= 0).sum())} with Q = 0")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def contact_counts(run: GridRun, path: Path) -> Path:
    """Fig. 6: number of hand–payload contacts in the order of :func:`sorted_quality`."""
    order = np.argsort(run.quality, kind="stable")
    n = np.array([len(run.contacts[i]) for i in order])
    fig, ax = plt.subplots(figsize=(6, 3.2))
    ax.step(np.arange(len(n)), n, where="mid", lw=1)
    ax.set_xlabel("configuration (sorted by quality)")
    ax.set_ylabel("hand–payload contacts")
    if len(n):
        ax.set_yticks(range(0, int(n.max()) + 1))
    ax.set_title("number of contacts (one per link and payload)")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


# ---------------------------------------------------------------------------- 3-D pictures
def _sphere(c, r, R=None, n=14):
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, n), np.linspace(0, np.pi, n // 2 + 1))
    P = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], -1) * np.asarray(r)
    if R is not None:
        P = P @ np.asarray(R).T
    return P + c


def _cylinder(M, r, h, n=14):
    u, z = np.meshgrid(np.linspace(0, 2 * np.pi, n), np.array([-h, h]))
    P = np.stack([r * np.cos(u), r * np.sin(u), z], -1)
    return P @ M.rotation.T + M.translation


def _box_faces(M, half):
    s = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * half
    V = s @ M.rotation.T + M.translation
    idx = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]
    return [V[list(f)] for f in idx]


def _draw(ax, geom, M, color, alpha):
    if isinstance(geom, coal.Sphere):
        P = _sphere(M.translation, geom.radius)
        ax.plot_surface(P[..., 0], P[..., 1], P[..., 2], color=color, alpha=alpha, linewidth=0)
    elif isinstance(geom, coal.Ellipsoid):
        P = _sphere(M.translation, np.asarray(geom.radii), M.rotation)
        ax.plot_surface(P[..., 0], P[..., 1], P[..., 2], color=color, alpha=alpha, linewidth=0)
    elif isinstance(geom, (coal.Cylinder, coal.Capsule)):
        P = _cylinder(M, geom.radius, geom.halfLength)
        ax.plot_surface(P[..., 0], P[..., 1], P[..., 2], color=color, alpha=alpha, linewidth=0)
        if isinstance(geom, coal.Capsule):
            for s in (-1, 1):
                c = M.translation + s * geom.halfLength * M.rotation[:, 2]
                Q = _sphere(c, geom.radius)
                ax.plot_surface(Q[..., 0], Q[..., 1], Q[..., 2], color=color, alpha=alpha, linewidth=0)
    elif isinstance(geom, coal.Box):
        ax.add_collection3d(Poly3DCollection(_box_faces(M, np.asarray(geom.halfSide)), facecolor=color,
                                             alpha=alpha, edgecolor="0.4", linewidth=0.3))
    else:   # polytopes, meshes: their vertices
        pts = getattr(geom, "points", None)
        if pts is not None:
            V = np.asarray(pts) @ M.rotation.T + M.translation
            ax.scatter(V[:, 0], V[:, 1], V[:, 2], s=1, c=color)


def grasp_3d(instance, cfg, contacts, path: Path | None = None, title: str = "", ax=None,
             around_payload: float | None = None):
    """Draw the hand's collision shapes, the payloads and the contacts (arrows: outward normals).
    ``around_payload`` [m]: a close-up that far around the payloads, with only the fingers that
    touch them (default: the whole hand)."""
    own = ax is None
    if own:
        fig = plt.figure(figsize=(6, 6))
        ax = fig.add_subplot(projection="3d")
    hand = instance.hand
    C = np.asarray([cfg.payload_placement(j).translation for j in range(len(instance.payloads))])
    reach = (max(p.shape.bounding_radius for p in instance.payloads) + around_payload) if around_payload else None
    touching = {lk for c in contacts for f in [hand.finger_of(c.link)] if f for lk in f.links}
    for gid, obj in enumerate(hand.collision_model.geometryObjects):
        M = cfg.geom_data.oMg[gid]
        if reach is not None and hand.link_of_geometry(gid) not in touching:
            continue      # close-up: only the touching fingers (matplotlib does not clip 3-D surfaces)
        _draw(ax, obj.geometry, M, "tan" if hand.finger_of(hand.link_of_geometry(gid)) else "0.7", 0.55)
    for j, p in enumerate(instance.payloads):
        _draw(ax, p.shape.coal_geometry(), cfg.payload_placement(j), "tab:blue", 0.25)
    for c in contacts:
        pnt, n = np.asarray(c.point), np.asarray(c.normal)
        ax.scatter(*pnt, c="red", s=18)
        ax.quiver(*pnt, *(0.015 * n), color="red", lw=1)
    pts = [cfg.geom_data.oMg[g].translation for g in range(hand.collision_model.ngeoms)]
    pts += [cfg.payload_placement(j).translation for j in range(len(instance.payloads))]
    P = np.asarray(pts)
    lo, hi = P.min(0) - 0.03, P.max(0) + 0.03
    if reach is not None:
        lo, hi = C.min(0) - reach, C.max(0) + reach
    ax.set_xlim(lo[0], hi[0]), ax.set_ylim(lo[1], hi[1]), ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(hi - lo)
    ax.set_xlabel("x [m]"), ax.set_ylabel("y [m]"), ax.set_zlabel("z [m]")
    ax.view_init(elev=18, azim=-70)
    ax.set_title(title, fontsize=9)
    if own:
        fig.tight_layout()
        fig.savefig(path, dpi=120)
        plt.close(fig)
        return path
    return ax


def verifications_of(run: GridRun, k: int, known: list[dict] | None = None) -> list[dict]:
    """The verification dicts (``passed``, ``max_penetration`` [m], ``reasons``) of the ``k``
    best survivors, best first: ``known`` ones (e.g. of the written grasps) as given, the rest
    verified on exact geometry here."""
    from ..cxspace import CXSpace
    from ..sets.verify import Verifier

    out = list(known or [])[:k]
    order = run.order[:k]
    if len(out) < len(order):
        space, verifier = CXSpace(run.instance), Verifier(run.instance)
        out += [verifier.verify(space.point(run.x_of(int(run.survivors[s_i])))).to_dict()
                for s_i in order[len(out):]]
    return out


def _unverified(ver: dict) -> str:
    """A second title line ``not verified: <first reason>`` for a failed verification, else ``""``."""
    return "" if ver.get("passed") else f"\nnot verified: {(ver.get('reasons') or ['?'])[0]}"


def top_grasps(run: GridRun, path: Path, k: int = 10, view=(18, -70),
               verifications: list[dict] | None = None) -> Path:
    """The ``k`` best configurations side by side (to judge them by eye, as the paper did);
    a configuration that fails verification (``verifications``, best first) is titled so."""
    from ..cxspace import CXSpace
    space = CXSpace(run.instance)
    order = run.order[:k]
    verifications = verifications_of(run, k, verifications)
    cols = min(5, max(1, len(order)))
    rows = max(1, math.ceil(len(order) / cols))
    fig = plt.figure(figsize=(3.2 * cols, 3.4 * rows))
    for i, s_i in enumerate(order):
        ax = fig.add_subplot(rows, cols, i + 1, projection="3d")
        cfg = space.point(run.x_of(int(run.survivors[s_i])))
        cs = [c.contact(run.instance.payloads[c.payload].name) for c in run.contacts[s_i]]
        mark = "" if verifications[i].get("passed") else "  (not verified)"
        grasp_3d(run.instance, cfg, cs, title=f"#{i + 1}  Q = {run.quality[s_i]:.3f}{mark}", ax=ax,
                 around_payload=0.03)
        ax.view_init(*view)
        ax.set_xticklabels([]), ax.set_yticklabels([]), ax.set_zticklabels([])
        ax.set_xlabel(""), ax.set_ylabel(""), ax.set_zlabel("")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_figures(run: GridRun, directory: Path, top: int = 10, verifications: list[dict] | None = None) -> list[Path]:
    """Every figure of a run into ``directory``: fig1_<finger>.png …, fig3_<a>_<b>.png,
    fig4_quality.png, fig6_contacts.png, best_grasp.png, top_grasps.png. The grasp figures say
    which shown configuration fails verification on exact geometry (``verifications``: those of
    the best survivors, best first, as known; the rest are verified here)."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    out = []
    for f in run.fingers:
        out.append(finger_map(run, f, directory / f"fig1-2_{f}.png"))
    for (a, b) in run.pair_maps:
        if len(run.tables[a].cells) * len(run.tables[b].cells) > 1_000_000 or len(run.rows) > 200_000:
            continue   # too many cells to draw
        out.append(pair_map(run, a, b, directory / f"fig3_{run.fingers[a]}_{run.fingers[b]}.png"))
    out.append(sorted_quality(run, directory / "fig4_quality.png"))
    out.append(contact_counts(run, directory / "fig6_contacts.png"))
    if len(run.survivors):
        from ..cxspace import CXSpace
        s_i = int(run.order[0])
        cfg = CXSpace(run.instance).point(run.x_of(int(run.survivors[s_i])))
        cs = [c.contact(run.instance.payloads[c.payload].name) for c in run.contacts[s_i]]
        verifications = verifications_of(run, top, verifications)
        out.append(grasp_3d(run.instance, cfg, cs, directory / "best_grasp.png",
                            title=f"{run.instance.name}: best grid grasp, Q = {run.quality[s_i]:.4f}"
                                  f"{_unverified(verifications[0])}"))
        out.append(top_grasps(run, directory / "top_grasps.png", k=top, verifications=verifications))
    return out
