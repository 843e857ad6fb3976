"""Offscreen MuJoCo rendering of a grasp (needs OpenGL: EGL or OSMesa on a headless machine).

``MUJOCO_GL`` defaults to ``egl`` (see :mod:`cxopt.sim._mujoco`). Contacts are red spheres,
the contact normals red arrows pointing into the (translucent) payload, the direction the hand
pushes (the outward normals would be hidden inside the links). Raises :class:`RenderUnavailable` when no OpenGL
context can be made, so callers can fall back to :mod:`cxopt.viz.draw3d`.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import CxoptError
from ..grasp import Grasp
from .scene import HAND_RGBA, OBSTACLE_RGBA, PAYLOAD_RGBA, Scene, rotation

_PRIMITIVES = {"sphere": "SPHERE", "box": "BOX", "cylinder": "CYLINDER", "capsule": "CAPSULE", "ellipsoid": "ELLIPSOID"}


class RenderUnavailable(CxoptError):
    """No offscreen OpenGL context (or no MuJoCo): use the Matplotlib renderer."""


def render_grasp(grasp: Grasp, scene: Scene, direction: np.ndarray, width: int = 640, height: int = 640,
                 source=None) -> np.ndarray:
    """An RGB image shape=(height, width, 3) of ``grasp`` seen from ``direction`` (toward the camera)."""
    from ..sim._mujoco import import_mujoco

    try:
        mujoco = import_mujoco()
    except (CxoptError, RuntimeError) as exc:  # not installed, or an invalid MUJOCO_GL value
        raise RenderUnavailable(f"MuJoCo rendering unavailable ({exc})") from None
    if any(o["shape"] not in (*_PRIMITIVES, "plane") for o in grasp.obstacles):
        raise RenderUnavailable("a mesh or polytope obstacle: drawn by the Matplotlib renderer")
    from ..sim.mjcf import build_model

    sm = build_model(grasp, source=source)
    m = sm.model
    m.vis.global_.offwidth, m.vis.global_.offheight = max(width, 64), max(height, 64)
    hand = set(sm.hand_geoms)
    for g in range(m.ngeom):
        m.geom_rgba[g] = HAND_RGBA if g in hand else PAYLOAD_RGBA
    m.vis.headlight.ambient[:] = 0.45
    m.vis.headlight.diffuse[:] = 0.6
    d = mujoco.MjData(m)
    d.qpos[:] = sm.initial_qpos()
    mujoco.mj_forward(m, d)
    try:
        renderer = mujoco.Renderer(m, height, width)
    except Exception as exc:  # mujoco.FatalError, RuntimeError, AttributeError of a missing GL library
        raise RenderUnavailable(f"no offscreen OpenGL context ({type(exc).__name__}: {exc})") from None
    try:
        lo, hi = scene.bounds()
        span = float(np.max(hi - lo)) or 0.1
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = (lo + hi) / 2
        cam.distance = 2.0 * span
        f = -np.asarray(direction, float) / np.linalg.norm(direction)
        cam.azimuth = math.degrees(math.atan2(f[1], f[0]))
        cam.elevation = math.degrees(math.asin(np.clip(f[2], -1, 1)))
        renderer.enable_segmentation_rendering()
        renderer.update_scene(d, cam)
        background = renderer.render()[..., 0] < 0
        renderer.disable_segmentation_rendering()
        renderer.update_scene(d, cam)
        _add_obstacles(mujoco, renderer.scene, grasp, scene)
        _add_contacts(mujoco, renderer.scene, scene, 0.12 * span)
        img = renderer.render().copy()
        img[background & (img.sum(axis=-1) < 30)] = 255     # white background (keeps contact marks)
        return img
    finally:
        renderer.close()


def _add_obstacles(mujoco, scn, grasp: Grasp, scene: Scene) -> None:
    """The obstacles as decor geoms: a plane as the scene's square patch of it (a 1 mm plate on
    its solid side), the other shapes as MuJoCo's primitives of the same sizes."""
    rgba = np.asarray(OBSTACLE_RGBA, dtype=np.float32)
    patches = [p for p in scene.parts if p.kind == "obstacle"]
    for obj, part in zip(grasp.obstacles, patches):
        if scn.ngeom >= scn.maxgeom:
            return
        if obj["shape"] == "plane":
            V = part.vertices
            e1, e2 = V[1] - V[0], V[3] - V[0]
            h = np.linalg.norm(e1) / 2
            R = np.column_stack([e1 / (2 * h), e2 / (2 * h), np.cross(e1, e2) / (4 * h * h)])
            kind, size, pos = "BOX", [h, h, 0.0005], V.mean(axis=0) - 0.0005 * R[:, 2]
        else:
            kind, size, pos, R = _PRIMITIVES[obj["shape"]], obj["size"], obj["position"], rotation(obj["quaternion"])
        mujoco.mjv_initGeom(scn.geoms[scn.ngeom], getattr(mujoco.mjtGeom, f"mjGEOM_{kind}"),
                            np.array((list(size) + [0.0, 0.0, 0.0])[:3], float), np.asarray(pos, float),
                            np.asarray(R, float).ravel(), rgba)
        scn.ngeom += 1


def _add_contacts(mujoco, scn, scene: Scene, length: float) -> None:
    red = np.array([0.86, 0.08, 0.24, 1.0], dtype=np.float32)
    for p, n in zip(scene.points, scene.normals):
        if scn.ngeom + 2 > scn.maxgeom:
            return
        mujoco.mjv_initGeom(scn.geoms[scn.ngeom], mujoco.mjtGeom.mjGEOM_SPHERE, np.array([0.0035, 0, 0]),
                            np.asarray(p, float), np.eye(3).ravel(), red)
        scn.ngeom += 1
        geom = scn.geoms[scn.ngeom]
        mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3), np.eye(3).ravel(), red)
        mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_ARROW, 0.0012, np.asarray(p, float),
                             np.asarray(p, float) - length * np.asarray(n, float))
        scn.ngeom += 1
