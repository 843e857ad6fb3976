"""The physics hold test of one grasp (DexGraspBench / BODex protocol, see :class:`HoldParams`).

1. Build the MuJoCo model (:func:`cxopt.sim.mjcf.build_model`): hand root fixed, every joint a
   position servo targeting the grasp's joint values, each payload a free body at its pose.
2. Reject the grasp if a hand geom penetrates a payload deeper than ``max_penetration``.
3. With ``approach="pregrasp"``, first the hand is set open at the file's pregrasp pose (its
   root moved by the pregrasp's ``wrist``, if any: a kinematic mocap body) and its targets
   ramped to the grasp's joints, the root back to its place. Squeeze: ramp the targets to q + Δq, then settle. Δq presses the grasp's contacts
   ``squeeze_depth`` into the payload on average, along the grasp's internal forces (balanced:
   no net wrench on the payload) or along the contact normals (:mod:`cxopt.sim.squeeze`); or
   the targets are the file's own squeeze pose (``squeeze="file"``).
4. From that settled state, for each of ±x, ±y, ±z: apply force_factor·m newtons to each payload
   for force_time seconds; the direction passes if every payload ends less than
   ``max_displacement`` from and turned less than ``max_rotation_deg`` from its pose in the
   grasp file. The grasp passes if all six do.

:func:`settle` runs steps 1–3 and :func:`push` one force of step 4 (``on_step`` sees every
simulation step: :mod:`cxopt.sim.trace` logs one push with it).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from ..errors import ResultFileError
from ..grasp import Grasp, friction_edges, pose_joints, pregrasp_wrist
from ._mujoco import import_mujoco
from .mjcf import SimModel, build_model
from .params import DIRECTIONS, HoldParams, check_params
from .squeeze import squeeze_targets


@dataclass
class DirectionResult:
    """Outcome of one external force: the worst payload's displacement [m] and rotation [deg]."""

    direction: str
    displacement: float
    rotation_deg: float
    passed: bool


@dataclass
class HoldResult:
    """Outcome of the hold test of one grasp.

    ``status``: ``"held"`` (passed), ``"penetration"`` (rejected before simulating),
    ``"dropped"`` (a direction failed) or ``"unstable"`` (the simulation diverged).
    ``penetration``: deepest initial hand–payload penetration [m] (0 if none).
    ``settle_displacement`` [m] / ``settle_rotation_deg``: drift after squeeze and settle.
    ``squeeze_contacts``: number of contacts the squeeze used; ``squeeze``: how it pressed them
    (``"balanced"``, ``"normals"``, ``"balanced+normals"``, ``"none"`` without contacts:
    :func:`cxopt.sim.squeeze.squeeze_targets`; ``"file"``: the file's squeeze pose; ``""`` when
    rejected before the squeeze);
    ``wall_time``: seconds taken.
    ``mesh_hull_excess`` / ``mesh_hull_deviation`` [m]: a mesh payload's convex pieces, their hull
    volume over the mesh's less one and how far they reach outside its surface (largest of the
    grasp's payloads; 0 for primitives).
    """

    passed: bool
    status: str
    penetration: float
    settle_displacement: float = math.nan
    settle_rotation_deg: float = math.nan
    directions: list[DirectionResult] = field(default_factory=list)
    squeeze_contacts: int = 0
    squeeze: str = ""
    mesh_hull_excess: float = 0.0
    mesh_hull_deviation: float = 0.0
    wall_time: float = 0.0

    def to_dict(self) -> dict:
        """Every field by name; ``directions`` as direction -> {displacement [m], rotation_deg, passed}."""
        d = asdict(self)
        d["directions"] = {r.direction: {"displacement": r.displacement, "rotation_deg": r.rotation_deg,
                                         "passed": r.passed} for r in self.directions}
        return d


def _rotation_deg(q: np.ndarray, q0: np.ndarray) -> float:
    c = abs(float(np.dot(q / np.linalg.norm(q), q0 / np.linalg.norm(q0))))
    return math.degrees(2.0 * math.acos(min(1.0, c)))


def _payload_error(sm: SimModel, qpos: np.ndarray, ref: np.ndarray) -> tuple[float, float]:
    """Worst displacement [m] and rotation [deg] of the payloads from their reference poses."""
    disp, rot = 0.0, 0.0
    for adr in sm.payload_qadr:
        p, p0 = qpos[adr], ref[adr]
        if not np.all(np.isfinite(p)):
            return math.inf, math.inf
        disp = max(disp, float(np.linalg.norm(p[:3] - p0[:3])))
        rot = max(rot, _rotation_deg(p[3:], p0[3:]))
    return disp, rot


def penetration_depth(mujoco, sm: SimModel, data) -> float:
    """Deepest hand–payload penetration [m] at the current state (0 if none)."""
    worst = 0.0
    for geoms in sm.payload_geoms:
        for h in sm.hand_geoms:
            for g in geoms:
                worst = min(worst, mujoco.mj_geomDistance(sm.model, data, h, g, 0.02, None))
    return -worst


def _contacts(mujoco, sm: SimModel, data, grasp: Grasp, params: HoldParams, source):
    """(body id, point [m], payload outward normal, payload index) per contact: the grasp's,
    else detected."""
    m = sm.model
    out = []
    names = [o["name"] for o in grasp.objects]
    for i, c in enumerate(grasp.contacts):
        body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, c.link)
        if body < 0:
            raise ResultFileError(source, f"contacts[{i}].link", f"no link {c.link!r} in {grasp.hand_urdf}")
        n = np.asarray(c.normal, float)
        out.append((body, np.asarray(c.point, float), n / (np.linalg.norm(n) or 1.0), names.index(c.object)))
    if out:
        return out
    fromto = np.zeros(6)
    for k, geoms in enumerate(sm.payload_geoms):
        for h in sm.hand_geoms:
            for g in geoms:
                dist = mujoco.mj_geomDistance(m, data, h, g, params.contact_margin, fromto)
                if dist < params.contact_margin:
                    n = fromto[:3] - fromto[3:]
                    norm = np.linalg.norm(n)
                    if norm < 1e-9:
                        n = fromto[:3] - data.xpos[m.geom_bodyid[g]]
                        norm = np.linalg.norm(n)
                    n = n / (norm or 1.0) * (1.0 if dist >= 0 else -1.0)
                    out.append((int(m.geom_bodyid[h]), fromto[3:].copy(), n, k))
    return out


def squeeze_delta(mujoco, sm: SimModel, data, contacts, grasp: Grasp, params: HoldParams,
                  source=None) -> tuple[np.ndarray, str]:
    """The squeeze's Δq [rad] shape=(n,) for ``contacts`` (of :func:`_contacts`) and the kind
    used (:func:`cxopt.sim.squeeze.squeeze_targets`, ``params.squeeze``); the internal forces
    use the file's ``friction`` and ``quality.friction_edges`` (8 when absent)."""
    jacp = np.zeros((3, sm.model.nv))
    # what the internal forces read (the normals squeeze reads neither); a grasp read from a file
    # was checked as it was read, one built in memory is checked here
    edges = friction_edges(grasp.quality, source) if params.squeeze == "balanced" else 8
    if params.squeeze == "balanced" and not (math.isfinite(grasp.friction) and grasp.friction >= 0):
        raise ResultFileError(source, "friction", f"must be a finite number >= 0, got {grasp.friction!r}")
    # the torque reference of the internal forces: any point (they have no net force), the origin here
    groups = [{"jacobians": [], "normals": [], "points": [], "center": np.asarray(o["position"], float),
               "mu": float(grasp.friction), "n_edges": edges} for o in grasp.objects]
    for body, point, normal, k in contacts:
        mujoco.mj_jac(sm.model, data, jacp, None, point, body)
        groups[k]["jacobians"].append(jacp[:, sm.dofadr].copy())
        groups[k]["normals"].append(normal)
        groups[k]["points"].append(point)
    sq = squeeze_targets(params.squeeze, groups, params.squeeze_depth, len(sm.joints))
    return sq.delta, sq.kind


def file_squeeze(grasp: Grasp, joints: list[str], source=None, where: str = "") -> np.ndarray:
    """The grasp file's squeeze pose [rad] in the order of ``joints`` (:func:`cxopt.grasp.pose_joints`)."""
    return pose_joints(grasp, "squeeze", joints, source, where, "use --set squeeze=balanced")


def file_pregrasp(grasp: Grasp, joints: list[str], source=None, where: str = "") -> np.ndarray:
    """The grasp file's pregrasp pose [rad] in the order of ``joints`` (:func:`cxopt.grasp.pose_joints`)."""
    return pose_joints(grasp, "pregrasp", joints, source, where, "use --set approach=none")


class Settled:
    """The model after the squeeze and settle: ``sm``, ``data`` (its state), ``ref`` the qpos of
    the grasp file, ``state`` that state for :func:`push` to restart from."""

    def __init__(self, mujoco, sm: SimModel, data, ref: np.ndarray):
        self.mujoco, self.sm, self.data, self.ref = mujoco, sm, data, ref
        self.what = mujoco.mjtState.mjSTATE_INTEGRATION
        self.state = np.zeros(mujoco.mj_stateSize(sm.model, self.what))
        mujoco.mj_getState(sm.model, data, self.state, self.what)


def settle(grasp: Grasp, params: HoldParams = HoldParams(),
           source=None) -> tuple[Settled | None, HoldResult]:
    """Steps 1–3 of the protocol: the settled model (None if rejected or unstable) and the
    result so far (penetration, settle drift, squeeze contacts; ``status`` final if rejected)."""
    mujoco = import_mujoco()
    t0 = time.perf_counter()
    sm = build_model(grasp, params, source)
    m = sm.model
    d = mujoco.MjData(m)
    mujoco.mj_resetData(m, d)
    d.qpos[:] = sm.initial_qpos()
    lo, hi = m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1]
    limited = m.actuator_ctrllimited.astype(bool)
    clip = lambda u: np.where(limited, np.clip(u, lo, hi), u)  # noqa: E731
    d.ctrl[:] = clip(sm.q0)
    mujoco.mj_forward(m, d)
    ref = d.qpos.copy()
    hull = dict(mesh_hull_excess=max(sm.mesh_excess, default=0.0),
                mesh_hull_deviation=max(sm.mesh_deviation, default=0.0))

    pen = penetration_depth(mujoco, sm, d)
    if pen > params.max_penetration:
        return None, HoldResult(False, "penetration", pen, **hull, wall_time=time.perf_counter() - t0)

    contacts = _contacts(mujoco, sm, d, grasp, params, source)
    if params.squeeze == "file":
        target, how = clip(file_squeeze(grasp, sm.joints, source)), "file"
    else:
        dq, how = squeeze_delta(mujoco, sm, d, contacts, grasp, params, source)
        target = clip(sm.q0 + dq)
    if params.approach == "pregrasp":          # start open, close to the grasp, then squeeze
        open_q = file_pregrasp(grasp, sm.joints, source)
        root = sm.root_mocap                   # >= 0: the wrist moves (build_model made it a mocap body)
        if root >= 0:
            home, wrist = d.mocap_pos[root].copy(), pregrasp_wrist(grasp)
            d.mocap_pos[root] = home + wrist
        d.qpos[sm.qadr] = open_q
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        n_ramp = max(1, round(params.approach_time / params.timestep))
        for k in range(1, n_ramp + 1):
            d.ctrl[:] = clip(open_q + (sm.q0 - open_q) * (k / n_ramp))
            if root >= 0:                      # the wrist moves back on a straight line with them
                d.mocap_pos[root] = home + wrist * (1 - k / n_ramp)
            mujoco.mj_step(m, d)
    n_ramp = max(1, round(params.squeeze_time / params.timestep))
    for k in range(1, n_ramp + 1):
        d.ctrl[:] = clip(sm.q0 + (target - sm.q0) * (k / n_ramp))
        mujoco.mj_step(m, d)
    mujoco.mj_step(m, d, nstep=max(1, round(params.settle_time / params.timestep)))
    drift = _payload_error(sm, d.qpos, ref)
    result = HoldResult(False, "dropped", pen, drift[0], drift[1], squeeze_contacts=len(contacts), squeeze=how,
                        **hull, wall_time=time.perf_counter() - t0)
    if not np.all(np.isfinite(d.qpos)):
        result.status = "unstable"
        return None, result
    return Settled(mujoco, sm, d, ref), result


def push(st: Settled, direction, params: HoldParams, on_step=None) -> tuple[float, float]:
    """From the settled state, ``force_factor``·m [N] on every payload along ``direction`` for
    ``force_time``; ``on_step(k, data)`` after each step k = 1…; the worst payload's displacement
    [m] and rotation [deg] from the grasp file's poses at the end."""
    mujoco, sm, d = st.mujoco, st.sm, st.data
    mujoco.mj_setState(sm.model, d, st.state, st.what)
    d.xfrc_applied[:] = 0.0
    for body, mass in zip(sm.payload_bodies, sm.masses):
        d.xfrc_applied[body, :3] = params.force_factor * mass * np.asarray(direction)
    n_force = max(1, round(params.force_time / params.timestep))
    if on_step is None:
        mujoco.mj_step(sm.model, d, nstep=n_force)
    else:
        for k in range(1, n_force + 1):
            mujoco.mj_step(sm.model, d)
            on_step(k, d)
    return _payload_error(sm, d.qpos, st.ref)


def hold_test(grasp: Grasp, params: HoldParams = HoldParams(), source=None) -> HoldResult:
    """Run the hold test of ``grasp`` (``source`` names its file in errors; ``params`` out of
    their types or ranges are an :class:`~cxopt.errors.InputError`, :func:`check_params`)."""
    check_params(params, "params")
    t0 = time.perf_counter()
    st, result = settle(grasp, params, source)
    if st is None:
        result.wall_time = time.perf_counter() - t0
        return result
    unstable = False
    for name, direction in DIRECTIONS.items():
        disp, rot = push(st, direction, params)
        unstable |= not math.isfinite(disp)
        ok = disp < params.max_displacement and rot < params.max_rotation_deg
        result.directions.append(DirectionResult(name, disp, rot, bool(ok)))
    result.passed = all(r.passed for r in result.directions)
    result.status = "held" if result.passed else ("unstable" if unstable else "dropped")
    result.wall_time = time.perf_counter() - t0
    return result
