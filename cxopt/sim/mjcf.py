"""A MuJoCo model of a grasp file's hand and payloads, built with ``mujoco.MjSpec``.

The hand comes from its URDF (collision geometry only: visuals are stripped, ``package://`` and
relative mesh paths resolved), its root link fixed to the world, static bodies kept (no fusing)
so every URDF link is a MuJoCo body of the same name. Every hand joint gets a position actuator
(gain ``kp``), every payload a free body at its pose in the grasp with its shape and mass. The
hand root frame is MuJoCo's world frame.
"""

from __future__ import annotations

import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import HandError, ResultFileError
from ..grasp import Grasp, pregrasp_wrist
from ..hand.resources import resolve_package_uri
from ._mujoco import import_mujoco
from .meshfiles import mesh_as_obj, mujoco_decodes
from .params import HoldParams
from .payload import payload_geometry

PAYLOAD_PREFIX = "payload:"


@dataclass
class SimModel:
    """A compiled model and the indices the protocol needs.

    ``joints``: hand joint names in actuator order; ``qadr``/``dofadr`` their qpos/qvel
    addresses, shape=(n,); ``q0`` the grasp's joint values [rad], shape=(n,); ``payload_bodies``
    body ids per object; ``payload_geoms`` geom ids per object; ``hand_geoms`` every hand geom id;
    ``payload_qadr`` the 7 qpos addresses (position, wxyz quaternion) of each payload's free joint;
    ``masses`` [kg] per object; ``mesh_excess`` hull excess of a mesh payload's pieces (0 if exact),
    ``mesh_deviation`` [m] how far their hulls reach outside its surface (0 if exact);
    ``root_mocap``: the mocap index of the hand root when it moves (an approach with the
    pregrasp's ``wrist``; it is then MuJoCo's mocap body, kinematic, at the world origin), −1
    when it is fixed.
    """

    model: object
    joints: list[str]
    qadr: np.ndarray
    dofadr: np.ndarray
    q0: np.ndarray
    payload_names: list[str]
    payload_bodies: list[int]
    payload_geoms: list[list[int]]
    payload_qadr: list[np.ndarray]
    hand_geoms: list[int]
    masses: list[float]
    mesh_excess: list[float]
    mesh_deviation: list[float]
    root_mocap: int = -1

    def initial_qpos(self) -> np.ndarray:
        """The grasp's configuration as a MuJoCo qpos, shape=(nq,) (payload poses from ``qpos0``;
        ``qpos0`` itself must keep the hand joints at 0: it is MuJoCo's joint reference)."""
        qpos = np.array(self.model.qpos0, dtype=float)
        qpos[self.qadr] = self.q0
        return qpos


def urdf_for_mujoco(urdf: Path, mesh_folder: Path, source=None) -> str:
    """The URDF text with visuals removed, mesh paths absolute, and MuJoCo compiler options. A
    collision mesh MuJoCo cannot decode (e.g. DAE) is written as an OBJ in ``mesh_folder``
    (:mod:`cxopt.sim.meshfiles`; once per file), which must then outlive every compile of the model."""
    try:
        robot = ET.parse(urdf).getroot()
    except (ET.ParseError, OSError) as exc:
        raise HandError(urdf, "", f"not a readable URDF ({exc})") from None
    converted: dict[Path, Path] = {}
    for link in robot.findall("link"):
        for v in link.findall("visual"):
            link.remove(v)
        for mesh in link.iter("mesh"):
            name = mesh.get("filename", "")
            if name.startswith("package://"):
                path = resolve_package_uri(name, [urdf.parent, *urdf.parents], source=source or urdf)
            else:
                path = (urdf.parent / name.removeprefix("file://")).resolve()
            if not mujoco_decodes(path) and path.is_file():
                if path not in converted:
                    converted[path] = mesh_as_obj(path, mesh_folder, urdf, link.get("name"))
                path = converted[path]
            mesh.set("filename", str(path))
    for old in robot.findall("mujoco"):
        robot.remove(old)
    ext = ET.SubElement(robot, "mujoco")
    ET.SubElement(ext, "compiler", fusestatic="false", discardvisual="true", strippath="false",
                  balanceinertia="true")
    return ET.tostring(robot, encoding="unicode")


def _check_joints(grasp: Grasp, names: list[str], source) -> np.ndarray:
    """The grasp's joint values in the order of ``names`` (MuJoCo's hand joints) [rad]; a
    ResultFileError if one is missing or unknown, outside its URDF limits, or the grasp's frame
    is not the URDF's root link (:func:`cxopt.grasp_hand.check_grasp_hand`)."""
    from ..grasp_hand import check_grasp_hand

    missing = [j for j in names if j not in grasp.joints]
    if missing:
        raise ResultFileError(source, f"joints.{missing[0]}", "missing (every movable URDF joint is needed)")
    unknown = [j for j in grasp.joints if j not in names]
    if unknown:
        raise ResultFileError(source, f"joints.{unknown[0]}", f"not a movable joint of {grasp.hand_urdf}")
    check_grasp_hand(grasp, source)
    return np.array([grasp.joints[j] for j in names], dtype=float)


def _exclude_artefacts(mujoco, spec, model, joints: set[str]) -> None:
    """Exclude hand–hand contacts of parent–child links and of links already touching at the
    neutral configuration (joints at 0 clipped to their limits): URDF modelling artefacts."""
    pairs = set()
    for b in range(1, model.nbody):
        parent = model.body_parentid[b]
        if parent > 0:
            pairs.add((model.body(parent).name, model.body(b).name))
    data = mujoco.MjData(model)
    for j in range(model.njnt):
        if model.joint(j).name in joints and model.jnt_limited[j]:
            lo, hi = model.jnt_range[j]
            data.qpos[model.jnt_qposadr[j]] = min(max(0.0, lo), hi)
    mujoco.mj_forward(model, data)
    for c in data.contact[:data.ncon]:
        b1, b2 = model.body(model.geom_bodyid[c.geom1]).name, model.body(model.geom_bodyid[c.geom2]).name
        if not (b1.startswith(PAYLOAD_PREFIX) or b2.startswith(PAYLOAD_PREFIX)):
            pairs.add((b1, b2))
    for b1, b2 in sorted(pairs):
        spec.add_exclude(bodyname1=b1, bodyname2=b2)


def build_model(grasp: Grasp, params: HoldParams = HoldParams(), source=None) -> SimModel:
    """Compile the MuJoCo model of ``grasp`` (``source`` names the grasp file in errors)."""
    mujoco = import_mujoco()
    urdf = Path(grasp.hand_urdf)
    if not urdf.is_file():
        raise ResultFileError(source, "hand_urdf", f"URDF not found: {urdf}")
    with tempfile.TemporaryDirectory(prefix="cxopt-mujoco-meshes-") as folder:
        return _build(mujoco, grasp, urdf, params, source, Path(folder))


def _build(mujoco, grasp: Grasp, urdf: Path, params: HoldParams, source, mesh_folder: Path) -> SimModel:
    """:func:`build_model`, with ``mesh_folder`` for OBJ copies of meshes MuJoCo cannot decode
    (it holds them while the model compiles; the compiled model keeps their data)."""
    try:
        spec = mujoco.MjSpec.from_string(urdf_for_mujoco(urdf, mesh_folder, source))
    except ValueError as exc:
        raise HandError(urdf, "", f"MuJoCo cannot load it ({exc})") from None

    root = spec.worldbody.first_body()
    if params.approach == "pregrasp" and pregrasp_wrist(grasp).any():
        root.mocap = True            # the wrist moves it during the approach; fixed after
    opt = spec.option
    opt.timestep = params.timestep
    opt.gravity = [0.0, 0.0, -9.81] if params.gravity else [0.0, 0.0, 0.0]
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    opt.impratio = params.impratio
    opt.noslip_iterations = params.noslip_iterations
    friction = [grasp.friction, params.torsional_friction, params.rolling_friction]
    # hand: contype 1 / conaffinity 2 (no hand–hand contact unless asked); payload: 2 / 3
    hand_aff = 3 if params.hand_self_collision else 2
    for g in spec.geoms:
        g.friction = friction
        g.condim = params.condim
        g.contype, g.conaffinity = 1, hand_aff
        g.solref[:2] = params.hand_solref
        g.solimp[:3] = params.hand_solimp
    joints = []
    for j in spec.joints:
        if j.type not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
            raise HandError(urdf, f"joint {j.name}", "only revolute and prismatic joints are supported")
        j.armature = params.armature
        j.damping = [params.joint_damping, 0.0, 0.0]
        j.frictionloss = params.joint_frictionloss
        joints.append(j.name)
        act = spec.add_actuator(name=f"servo:{j.name}", target=j.name)
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_position(kp=params.kp, kv=params.kv, inheritrange=True)
    q0 = _check_joints(grasp, joints, source)
    excess, deviation = [], []
    for i, obj in enumerate(grasp.objects):
        where = f"objects[{i}]."
        geo = payload_geometry(obj, source, where)
        excess.append(geo.excess)
        deviation.append(geo.deviation)
        body = spec.worldbody.add_body(name=PAYLOAD_PREFIX + obj["name"], pos=list(obj["position"]),
                                       quat=list(obj["quaternion"]))
        body.add_freejoint(name=f"{PAYLOAD_PREFIX}{obj['name']}:free")
        for k, gs in enumerate(geo.geoms):
            kw = dict(name=f"{PAYLOAD_PREFIX}{obj['name']}:{k}", friction=friction, condim=params.condim,
                      contype=2, conaffinity=3, mass=gs.mass, rgba=[0.9, 0.5, 0.2, 0.6])
            if gs.kind == "MESH":
                mesh_name = f"{PAYLOAD_PREFIX}{obj['name']}:mesh{k}"
                spec.add_mesh(name=mesh_name, uservert=np.asarray(gs.vertices, float).ravel().tolist())
                body.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh_name, **kw)
            else:
                size = gs.size + [0.0] * (3 - len(gs.size))
                body.add_geom(type=getattr(mujoco.mjtGeom, f"mjGEOM_{gs.kind}"), size=size, **kw)
    try:
        model = spec.compile()
        if params.hand_self_collision:
            _exclude_artefacts(mujoco, spec, model, set(joints))
            model = spec.compile()
    except ValueError as exc:
        raise ResultFileError(source, "", f"MuJoCo cannot compile the grasp's model ({exc})") from None

    jid = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in joints]
    qadr = np.array([model.jnt_qposadr[i] for i in jid])
    names = [obj["name"] for obj in grasp.objects]
    bodies = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, PAYLOAD_PREFIX + n) for n in names]
    pgeoms = [[g for g in range(model.ngeom) if model.geom_bodyid[g] == b] for b in bodies]
    pqadr = []
    for b in bodies:
        fj = model.body_jntadr[b]
        pqadr.append(np.arange(model.jnt_qposadr[fj], model.jnt_qposadr[fj] + 7))
    hand = [g for g in range(model.ngeom) if model.geom_bodyid[g] not in bodies]
    return SimModel(model=model, joints=joints, qadr=qadr,
                    dofadr=np.array([model.jnt_dofadr[i] for i in jid]), q0=q0, payload_names=names,
                    payload_bodies=bodies, payload_geoms=pgeoms, payload_qadr=pqadr, hand_geoms=hand,
                    masses=[float(obj["mass"]) for obj in grasp.objects], mesh_excess=excess,
                    mesh_deviation=deviation, root_mocap=int(model.body_mocapid[model.body(root.name).id]))
