"""CasadiKinematics against Pinocchio: placements, frame Jacobians, finite differences, mimic."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

import cxopt
from cxopt.errors import HandError
from cxopt.hand.kinematics import CasadiKinematics
from cxopt.hand.resources import allegro_urdf_path

TOL = 1e-9
N_CONFIGS = 20
DATA = Path(cxopt.__file__).parent / "hand" / "data"
URDFS = sorted(DATA.rglob("*.urdf"))


def _random_q(model: pin.Model, rng: np.random.Generator) -> np.ndarray:
    """A configuration within limits (RUB joints: a random angle as (cos, sin))."""
    q = np.zeros(model.nq)
    for jid in range(1, model.njoints):
        j = model.joints[jid]
        if j.nq == 0:  # mimic
            continue
        if j.shortname().startswith("JointModelRUB"):
            th = rng.uniform(-np.pi, np.pi)
            q[j.idx_q:j.idx_q + 2] = np.cos(th), np.sin(th)
        else:
            lo, hi = model.lowerPositionLimit[j.idx_q], model.upperPositionLimit[j.idx_q]
            lo, hi = (lo, hi) if np.isfinite(lo) and np.isfinite(hi) and lo < hi else (-2.0, 2.0)
            q[j.idx_q] = rng.uniform(lo, hi)
    return q


def _check_against_pinocchio(model: pin.Model, n: int = N_CONFIGS, seed: int = 0) -> CasadiKinematics:
    """Positions, rotations and LOCAL_WORLD_ALIGNED frame Jacobians (also of an offset point)
    of every frame equal Pinocchio's on ``n`` random configurations."""
    kin = CasadiKinematics(model)
    data = model.createData()
    rng = np.random.default_rng(seed)
    names = [f.name for f in model.frames]
    fun = kin.function(names)
    for _ in range(n):
        q = _random_q(model, rng)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        P, Rall = (np.array(x) for x in fun(q))
        for fid, name in enumerate(names):
            if kin.frame_id(name) != fid:  # duplicated name: the API addresses the first one
                continue
            oMf = data.oMf[fid]
            R, p = kin.numeric_placement(q, name)
            np.testing.assert_allclose(R, oMf.rotation, atol=TOL, rtol=0)
            np.testing.assert_allclose(p, oMf.translation, atol=TOL, rtol=0)
            np.testing.assert_allclose(P[:, fid], oMf.translation, atol=TOL, rtol=0)
            np.testing.assert_allclose(Rall[:, 3 * fid:3 * fid + 3], oMf.rotation, atol=TOL, rtol=0)
            J_ref = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            np.testing.assert_allclose(np.array(kin.jacobian(q, name)), J_ref, atol=TOL, rtol=0)
            lp = rng.normal(scale=0.05, size=3)
            # velocity of a point rigidly attached: v = v_o + w x (R lp)
            J_pt = J_ref.copy()
            J_pt[:3] -= pin.skew(oMf.rotation @ lp) @ J_ref[3:]
            np.testing.assert_allclose(np.array(kin.jacobian(q, name, lp)), J_pt, atol=TOL, rtol=0)
            if model.nq == model.nv:
                np.testing.assert_allclose(np.array(kin.point_jacobian(q, name, lp)), J_pt[:3],
                                           atol=TOL, rtol=0)
    return kin


def _check_fd(kin: CasadiKinematics, model: pin.Model, n: int = 5, seed: int = 1, h: float = 1e-6):
    """point_jacobian (and jacobian's linear rows when nq == nv) == central FD of point."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = _random_q(model, rng)
        for name in kin.frame_names[:: max(1, len(kin.frame_names) // 12)]:
            lp = rng.normal(scale=0.05, size=3)
            fd = np.zeros((3, kin.nq))
            for i in range(kin.nq):
                dq = np.zeros(kin.nq)
                dq[i] = h
                fd[:, i] = (np.array(kin.point(q + dq, name, lp)) - np.array(kin.point(q - dq, name, lp))).ravel() / (2 * h)
            np.testing.assert_allclose(np.array(kin.point_jacobian(q, name, lp)), fd, atol=1e-7, rtol=0)
            if kin.nq == kin.nv:
                np.testing.assert_allclose(np.array(kin.jacobian(q, name, lp))[:3], fd, atol=1e-7, rtol=0)


def _check_symbolic(kin: CasadiKinematics, model: pin.Model, seed: int = 2):
    """SX and MX inputs give the same numbers as numeric inputs."""
    rng = np.random.default_rng(seed)
    q = _random_q(model, rng)
    name = kin.frame_names[-1]
    lp = np.array([0.01, -0.02, 0.03])
    ref = [np.array(x) for x in (*kin.placement(q, name), kin.point(q, name, lp),
                                 kin.jacobian(q, name, lp), kin.point_jacobian(q, name, lp))]
    for sym in (kin.q, ca.SX.sym("x", kin.nq), ca.MX.sym("x", kin.nq)):
        outs = [*kin.placement(sym, name), kin.point(sym, name, lp), kin.jacobian(sym, name, lp),
                kin.point_jacobian(sym, name, lp)]
        assert all(isinstance(o, type(sym)) for o in outs)
        assert [o.shape for o in outs] == [(3, 3), (3, 1), (3, 1), (6, kin.nv), (3, kin.nq)]
        vals = ca.Function("f", [sym], outs)(q)
        for v, r in zip(vals, ref):
            np.testing.assert_allclose(np.array(v), r, atol=TOL, rtol=0)


def _check_twists(kin: CasadiKinematics, model: pin.Model, seed: int = 4):
    """joint_twists: v + ω × p summed per q index == point_jacobian's columns at a point p fixed
    to each frame; None exactly for the frames a continuous (RUB) joint moves."""
    rng = np.random.default_rng(seed)
    rub = {j for j in range(1, model.njoints) if model.joints[j].shortname().startswith("JointModelRUB")}
    for _ in range(3):
        q = _random_q(model, rng)
        for fid, name in enumerate(kin.frame_names):
            if kin.frame_id(name) != fid:
                continue
            tw = kin.joint_twists(q, name)
            assert (tw is None) == bool(rub & set(model.supports[model.frames[fid].parentJoint]))
            if tw is None:
                continue
            lp = rng.normal(scale=0.05, size=3)
            p = np.array(kin.point(q, name, lp)).ravel()
            J = np.zeros((3, kin.nq))
            for i, v, w in tw.values():
                J[:, i] += np.array(ca.DM(v)).ravel() + np.cross(np.array(ca.DM(w)).ravel(), p)
            np.testing.assert_allclose(J, np.array(kin.point_jacobian(q, name, lp)), atol=TOL, rtol=0)


def _check_joints_of_frame(kin: CasadiKinematics, model: pin.Model):
    """joints_of_frame == q-indices of the frame's supporting joints (nq == nv: J's nonzero columns)."""
    data = model.createData()
    rng = np.random.default_rng(3)
    for fid, name in enumerate(kin.frame_names):
        if kin.frame_id(name) != fid:
            continue
        expected = set()
        for j in model.supports[model.frames[fid].parentJoint]:
            jm = model.joints[j]
            if j > 0:
                expected.update(range(jm.idx_q, jm.idx_q + max(jm.nq, 1)))
        assert kin.joints_of_frame(name) == sorted(expected)
        if model.nq == model.nv:
            nz = set()
            for _ in range(3):
                q = _random_q(model, rng)
                nz |= set(np.flatnonzero(np.abs(pin.computeFrameJacobian(model, data, q, fid)).sum(0) > 0))
            assert nz <= set(expected)


# ---------------------------------------------------------------------------- models
def _synthetic_model() -> pin.Model:
    """Every supported joint type, two branches, fixed frames, a mimic of an unaligned joint."""
    rng = np.random.default_rng(42)
    m = pin.Model()
    m.name = "synthetic"

    def se3():
        return pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(scale=0.05, size=3))

    def unit(v):
        v = np.asarray(v, float)
        return v / np.linalg.norm(v)

    j = m.addJoint(0, pin.JointModelRX(), se3(), "rx")
    j = m.addJoint(j, pin.JointModelRY(), se3(), "ry")
    j = m.addJoint(j, pin.JointModelRZ(), se3(), "rz")
    branch = j
    j = m.addJoint(j, pin.JointModelRevoluteUnaligned(unit([1.0, 2.0, -0.5])), se3(), "ru")
    j = m.addJoint(j, pin.JointModelPX(), se3(), "px")
    j = m.addJoint(j, pin.JointModelPrismaticUnaligned(unit([0.3, -1.0, 0.7])), se3(), "pu")
    j = m.addJoint(j, pin.JointModelRUBZ(), se3(), "rubz")
    tip = m.addJoint(j, pin.JointModelPZ(), se3(), "pz")
    b = m.addJoint(branch, pin.JointModelRUBX(), se3(), "rubx")
    b = m.addJoint(b, pin.JointModelRevoluteUnaligned(unit([-0.2, 0.1, 1.0])), se3(), "ru2")  # mimic of "rx"
    b = m.addJoint(b, pin.JointModelRX(), se3(), "rx_mimic")  # made a mimic of "ru" below
    b = m.addJoint(b, pin.JointModelPrismaticUnaligned(unit([1.0, 1.0, 0.0])), se3(), "pu_mimic")
    for jid in range(1, m.njoints):
        m.appendBodyToJoint(jid, pin.Inertia.Random(), pin.SE3.Identity())
        m.addBodyFrame(f"body_{m.names[jid]}", jid, pin.SE3.Identity(), 0)
    m.addFrame(pin.Frame("tip_fixed", tip, se3(), pin.FrameType.OP_FRAME))
    m.addFrame(pin.Frame("branch_fixed", b, se3(), pin.FrameType.OP_FRAME))
    m.addFrame(pin.Frame("world_fixed", 0, se3(), pin.FrameType.OP_FRAME))
    lo, hi = -np.ones(m.nq) * 1.5, np.ones(m.nq) * 1.5
    m.lowerPositionLimit, m.upperPositionLimit = lo, hi
    ru, pu = m.getJointId("ru"), m.getJointId("pu")
    m = pin.transformJointIntoMimic(m, ru, m.getJointId("rx_mimic"), -0.8, 0.3)
    m = pin.transformJointIntoMimic(m, pu, m.getJointId("pu_mimic"), -1.7, -0.05)
    m = pin.transformJointIntoMimic(m, m.getJointId("rx"), m.getJointId("ru2"), 0.6, 0.1)
    return m


MIMIC_URDF = """<robot name="mimic_test">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="l4"/><link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1" rpy="0.1 0.2 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.05 0 0.02" rpy="0 0.3 0"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/><mimic joint="j1" multiplier="0.7" offset="0.2"/></joint>
  <joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.04 0.01 0" rpy="0.2 0 0.1"/><axis xyz="0.6 0 0.8"/>
    <limit lower="-1.2" upper="0.9" effort="1" velocity="1"/></joint>
  <joint name="j4" type="revolute"><parent link="l3"/><child link="l4"/>
    <origin xyz="0.03 0 0" rpy="0 0 0"/><axis xyz="0 0.6 -0.8"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/><mimic joint="j3" multiplier="-1.3" offset="0.05"/></joint>
  <joint name="tip_joint" type="fixed"><parent link="l4"/><child link="tip"/>
    <origin xyz="0.02 0 0" rpy="0 0 0"/></joint>
</robot>
"""


@pytest.fixture(scope="module")
def mimic_urdf(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("mimic") / "mimic_test.urdf"
    path.write_text(MIMIC_URDF)
    return path


# ---------------------------------------------------------------------------- tests
def test_allegro_urdf_path():
    path = allegro_urdf_path()
    assert path.is_file() and path.name == "allegro_right_hand.urdf"


@pytest.mark.parametrize("hand", ["allegro", *URDFS], ids=["allegro", *(str(p.relative_to(DATA)) for p in URDFS)])
def test_hand_matches_pinocchio(hand):
    """The Allegro hand of example-robot-data and every URDF shipped under cxopt/hand/data."""
    urdf = allegro_urdf_path() if hand == "allegro" else hand
    model = pin.buildModelFromUrdf(str(urdf), mimic=True)
    kin = _check_against_pinocchio(model)
    _check_fd(kin, model)
    _check_symbolic(kin, model)
    _check_joints_of_frame(kin, model)
    _check_twists(kin, model)
    assert kin.q.shape == (model.nq, 1) and kin.nq == model.nq
    if hand == "allegro":
        assert kin.nq == 16


def test_synthetic_every_joint_type():
    model = _synthetic_model()
    shortnames = {model.joints[j].shortname() for j in range(1, model.njoints)}
    assert {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned", "JointModelPX",
            "JointModelPZ", "JointModelPrismaticUnaligned", "JointModelRUBZ", "JointModelRUBX",
            "JointModelMimic"} <= shortnames
    assert model.nq == model.nv + 2  # two RUB joints
    kin = _check_against_pinocchio(model)
    _check_fd(kin, model)
    _check_symbolic(kin, model)
    _check_joints_of_frame(kin, model)
    _check_twists(kin, model)
    # the world frame depends on nothing; the mimic branch depends on its primaries
    assert kin.joints_of_frame("world_fixed") == []
    ru, pu = model.joints[model.getJointId("ru")].idx_q, model.joints[model.getJointId("pu")].idx_q
    assert {ru, pu} <= set(kin.joints_of_frame("branch_fixed"))


def test_mimic_urdf(mimic_urdf: Path):
    model = pin.buildModelFromUrdf(str(mimic_urdf), mimic=True)
    assert model.nq == 2
    assert sum(model.joints[j].shortname() == "JointModelMimic" for j in range(1, model.njoints)) == 2
    kin = _check_against_pinocchio(model)
    _check_fd(kin, model)
    _check_symbolic(kin, model)
    _check_joints_of_frame(kin, model)
    _check_twists(kin, model)
    # independent of Pinocchio's mimic: the full model with q_mimic = multiplier * q + offset
    full = pin.buildModelFromUrdf(str(mimic_urdf))
    assert full.nq == 4
    data = full.createData()
    rng = np.random.default_rng(5)
    for _ in range(N_CONFIGS):
        q = rng.uniform(-1, 1, 2)
        qf = np.array([q[0], 0.7 * q[0] + 0.2, q[1], -1.3 * q[1] + 0.05])
        pin.framesForwardKinematics(full, data, qf)
        R, p = kin.numeric_placement(q, "tip")
        oMf = data.oMf[full.getFrameId("tip")]
        np.testing.assert_allclose(R, oMf.rotation, atol=TOL, rtol=0)
        np.testing.assert_allclose(p, oMf.translation, atol=TOL, rtol=0)
    assert kin.joints_of_frame("l2") == [0] and kin.joints_of_frame("tip") == [0, 1]


def test_function_cached_and_stacked():
    model = pin.buildModelFromUrdf(str(allegro_urdf_path()), mimic=True)
    kin = CasadiKinematics(model)
    frames = ["link_3.0_tip", "link_15.0_tip"]
    f = kin.function(frames)
    assert kin.function(list(frames)) is f
    assert f.name_in() == ["q"] and f.name_out() == ["p", "R"]
    q = np.zeros(16)
    P, R = (np.array(x) for x in f(q))
    assert P.shape == (3, 2) and R.shape == (3, 6)
    R1, p1 = kin.numeric_placement(q, frames[1])
    np.testing.assert_allclose(P[:, 1], p1, atol=0)
    np.testing.assert_allclose(R[:, 3:], R1, atol=0)


def test_symbolic_walk_is_shared():
    """Placements of several frames for one SX q reuse the same walk (the graph stays small)."""
    model = pin.buildModelFromUrdf(str(allegro_urdf_path()), mimic=True)
    kin = CasadiKinematics(model)
    x = ca.SX.sym("x", 16)
    frames = [f.name for f in model.frames]
    ps = [kin.placement(x, fr)[1] for fr in frames]
    n_shared = ca.Function("a", [x], ps).n_instructions()
    assert n_shared <= kin.function(frames).n_instructions()


def test_errors():
    model = pin.Model()
    model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    with pytest.raises(HandError, match="unsupported joint type"):
        CasadiKinematics(model)
    kin = CasadiKinematics(pin.buildModelFromUrdf(str(allegro_urdf_path())))
    with pytest.raises(HandError, match="unknown frame"):
        kin.placement(np.zeros(16), "no_such_frame")
    with pytest.raises(ValueError):
        kin.placement(np.zeros(3), "palm_link")


def test_mimic_with_zero_scaling_is_a_fixed_joint():
    m = pin.Model()
    a = m.addJoint(0, pin.JointModelRX(), pin.SE3.Random(), "a")
    b = m.addJoint(a, pin.JointModelRevoluteUnaligned(np.array([0.0, 0.6, 0.8])), pin.SE3.Random(), "b")
    c = m.addJoint(b, pin.JointModelPY(), pin.SE3.Random(), "c")
    m.addFrame(pin.Frame("f", c, pin.SE3.Random(), pin.FrameType.OP_FRAME))
    m.lowerPositionLimit, m.upperPositionLimit = -np.ones(3), np.ones(3)
    m = pin.transformJointIntoMimic(m, a, b, 0.0, 0.4)
    kin = _check_against_pinocchio(m)
    _check_fd(kin, m)
    assert kin.joints_of_frame("f") == [0, 1]
