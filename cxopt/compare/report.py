"""A comparison of the two sides on one instance: table (text/Markdown), JSON, plot."""

from __future__ import annotations

import datetime
import os
import platform
from dataclasses import asdict
from pathlib import Path

from .sides import Side


def machine_note(seconds: float) -> str:
    """Two lines for a results page: the machine, Python, today's date and the run's ``seconds``."""
    return (f"Machine: {platform.platform()}, {os.cpu_count()} cores (shared); Python\n"
            f"{platform.python_version()}; run {datetime.date.today().isoformat()}, {seconds:.0f} s in all.")


def _q(v) -> str:
    return "-" if v is None else f"{v:.4f}"


def _mm(rows, attr) -> str:
    return f"{max(getattr(r, attr) for r in rows) * 1e3:.2f}" if rows else "-"


def metric_rows(grid: Side, solver: Side) -> list[list[str]]:
    """[metric, grid, solver] rows of the comparison table."""
    def both(f):
        return [f(grid), f(solver)]

    k = max(grid.settings["top"], solver.settings["top"])
    rows = [
        ["settings", f"resolution {grid.settings['resolution']}",
         f"{solver.settings['starts']} starts, {solver.settings['formulation']}"],
        ["status", *both(lambda s: s.status)],
        ["best Q of the reported grasps", *both(lambda s: _q(s.best_reported_q))],
        ["best verified Q", *both(lambda s: _q(s.best_verified_q))],
        ["distinct verified grasps", *both(lambda s: str(s.distinct))],
        ["verified / checked on exact geometry", *both(lambda s: f"{s.verified} / {s.checked}")],
        [f"largest penetration, best {k} [mm]", *both(lambda s: _mm(s.reported, "penetration"))],
        [f"largest contact gap, best {k} [mm]", *both(lambda s: _mm(s.reported, "gap"))],
        ["wall time [s]", *both(lambda s: f"{s.wall_time:.2f}")],
        ["  of which", ", ".join(f"{k_} {v:.2f}" for k_, v in grid.times.items()),
         ", ".join(f"{k_} {v:.2f}" for k_, v in solver.times.items() if k_ != "total")],
        ["exact set-membership tests", *both(lambda s: str(s.set_tests))],
        ["NLP iterations", "-", str(solver.nlp_iterations) if solver.nlp_iterations is not None else "-"],
    ]
    return rows


def best_k_rows(grid: Side, solver: Side) -> list[list[str]]:
    """[rank, grid Q (verified?), solver Q] rows."""
    n = max(len(grid.reported), len(solver.reported))
    out = []
    for i in range(n):
        g = grid.reported[i] if i < len(grid.reported) else None
        s = solver.reported[i] if i < len(solver.reported) else None
        out.append([str(i + 1),
                    "-" if g is None else f"{g.q:.4f}{'' if g.verified else ' ✗'}",
                    "-" if g is None else f"{g.penetration * 1e3:.2f}",
                    "-" if s is None else f"{s.q:.4f}",
                    "-" if s is None else f"{s.penetration * 1e3:.2f}"])
    return out


def markdown_table(headers: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(headers) + " |", "|" + "|".join(" --- " for _ in headers) + "|"]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])


def to_markdown(instance, grid: Side, solver: Side, plot: str | None = None) -> str:
    """One instance's section: the metrics table, the best-k table and the plot."""
    parts = [f"### {instance.name} ({instance.cx_dim}-D CX-space)", "",
             markdown_table(["", "grid", "solver"], metric_rows(grid, solver)), "",
             markdown_table(["rank", "grid Q (✗: fails verification)", "grid penetration [mm]", "solver Q",
                             "solver penetration [mm]"], best_k_rows(grid, solver))]
    if plot:
        parts += ["", f"![best grasps of {instance.name}]({plot})"]
    return "\n".join(parts) + "\n"


def to_dict(instance, grid: Side, solver: Side) -> dict:
    return {"instance": instance.name, "cx_dim": instance.cx_dim, "grid": asdict(grid), "solver": asdict(solver)}


def plot_best_k(instance, grid: Side, solver: Side, path: Path) -> Path:
    """Q and penetration of the best reported grasps of each side, by rank (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.6))
    w = 0.4
    for side, dx, color in ((grid, -w / 2, "tab:orange"), (solver, w / 2, "tab:blue")):
        x = np.arange(1, len(side.reported) + 1) + dx
        qs = [r.q for r in side.reported]
        pens = [r.penetration * 1e3 for r in side.reported]
        hatch = ["" if r.verified else "//" for r in side.reported]
        bars = a.bar(x, qs, w, color=color, label=side.method)
        for bar, h in zip(bars, hatch):
            bar.set_hatch(h)
        b.bar(x, pens, w, color=color, label=side.method)
    tol = instance.thresholds.penetration_tolerance * 1e3
    b.axhline(tol, color="k", ls="--", lw=1, label=f"tolerance {tol:g} mm")
    a.set_xlabel("rank")
    a.set_ylabel(f"{instance.quality_measure} (hatched: fails verification)")
    b.set_xlabel("rank")
    b.set_ylabel("largest penetration [mm]")
    b.set_yscale("symlog", linthresh=0.01)
    top = max([tol] + [r.penetration * 1e3 for s in (grid, solver) for r in s.reported])
    b.set_ylim(0, top * 30)                                  # room for the legend above the bars
    for ax in (a, b):
        ax.xaxis.get_major_locator().set_params(integer=True)
        ax.legend(fontsize=8, loc="upper right", ncol=3 if ax is b else 1)
    fig.suptitle(f"{instance.name}: best grasps, grid vs solver")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
