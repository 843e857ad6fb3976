"""Pictures of grasps: one grasp, or a grid of several from a batch, to a PNG file.

``renderer``: ``"mujoco"`` (offscreen OpenGL, :mod:`cxopt.viz.render_mj`), ``"matplotlib"``
(:mod:`cxopt.viz.draw3d`, no OpenGL) or ``"auto"`` (MuJoCo if it can render here, else
Matplotlib). The view is :func:`cxopt.viz.scene.view_direction` unless ``view`` = (azimuth,
elevation) [deg] is given (Matplotlib's convention: the camera's direction from the target).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..grasp import Grasp, pregrasp_wrist
from ._mpl import import_pyplot
from .draw3d import draw_scene
from .scene import grasp_scene, view_direction

RENDERERS = ("auto", "mujoco", "matplotlib")


def direction_of(view: tuple[float, float]) -> np.ndarray:
    """Unit vector toward the camera of Matplotlib's (azimuth, elevation) [deg]."""
    az, el = map(math.radians, view)
    return np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])


def _title(index: int, grasp: Grasp, pose: str = "") -> str:
    q = grasp.quality.get("value")
    bits = [f"#{index} {grasp.instance}", "verified" if grasp.verified else "not verified"]
    if isinstance(q, (int, float)):
        bits.append(f"Q={q:.3g}")
    if pose == "pregrasp" and (wrist := pregrasp_wrist(grasp)).any():
        pose = f"pregrasp pose, wrist moved {np.linalg.norm(wrist) * 1e3:.3g} mm"
    elif pose:
        pose = f"{pose} pose"
    return " · ".join(bits + ([pose] if pose else []))


def grasp_picture(grasps: list[Grasp], indices: list[int], out: str | Path, renderer: str = "auto",
                  view: tuple[float, float] | None = None, cell: float = 4.0, source=None, pose: str = "") -> str:
    """Draw ``grasps[i]`` for i in ``indices`` (a grid if several) into ``out``; returns the
    renderer used (``"mujoco"`` or ``"matplotlib"``). ``pose`` names the pose the grasps' joints
    are at in the titles ("": the grasp's own)."""
    if renderer not in RENDERERS:
        raise InputError(source, "--renderer", f"must be one of {', '.join(RENDERERS)}")
    if view is not None and not all(math.isfinite(a) for a in view):
        raise InputError(source, "--view", f"azimuth and elevation must be finite numbers [deg], got {view[0]:g} {view[1]:g}")
    plt = import_pyplot()
    n = len(indices)
    cols = min(n, 3) if n > 1 else 1
    rows = math.ceil(n / cols)
    fig = plt.figure(figsize=(cell * cols, cell * rows + 0.3))
    used = "matplotlib" if renderer == "matplotlib" else None
    for k, i in enumerate(indices):
        g = grasps[i]
        scene = grasp_scene(g, source)
        d = direction_of(view) if view else view_direction(scene)
        img = None
        if used != "matplotlib":
            from .render_mj import RenderUnavailable, render_grasp

            try:
                img = render_grasp(g, scene, d, 600, 600, source)
                used = "mujoco"
            except RenderUnavailable:
                if renderer == "mujoco":
                    raise
                used = "matplotlib"
        r, c = divmod(k, cols)
        rect = [c / cols, 1 - (r + 1) / rows, 1 / cols, 0.94 / rows]
        if img is not None:
            ax = fig.add_axes(rect)
            ax.imshow(img)
            ax.set_axis_off()
            ax.set_title(_title(i, g, pose), fontsize=8)
        else:
            ax = fig.add_axes(rect, projection="3d")
            draw_scene(ax, scene, d, title=_title(i, g, pose))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return used or "matplotlib"
