"""Symbolic (CasADi) forward kinematics of a Pinocchio model.

The ``pin`` wheels ship no ``pinocchio.casadi``, so the kinematic tree is walked here once per
configuration expression: ``oMi = oMi[parent] * jointPlacements[i] * M_i(q)``, then
``oMf = oMi[frame.parentJoint] * frame.placement``. All quantities are in the model's root
(world) frame, lengths in metres, angles in radians.

Supported joints: RX/RY/RZ, RevoluteUnaligned, PX/PY/PZ, PrismaticUnaligned, RUBX/RUBY/RUBZ
(continuous, q = (cos, sin)) and Mimic (Pinocchio 4, ``pin.buildModelFromUrdf(path, mimic=True)``):
a mimic joint has no q of its own; its value is ``scaling * q[primary] + offset``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin

from ..errors import HandError

_AXES = {"X": np.array([1.0, 0.0, 0.0]), "Y": np.array([0.0, 1.0, 0.0]), "Z": np.array([0.0, 0.0, 1.0])}
_WALK_CACHE_SIZE = 8


@dataclass(frozen=True)
class _Joint:
    """One joint of the tree, as the walk needs it.

    kind: "R" (revolute, value = angle), "P" (prismatic, value = displacement), "RUB" (continuous,
    q = (cos, sin)) or "fixed" (a mimic joint with scaling 0, folded into ``R0``/``p0``).
    ``iq``/``iv``: first index in q / in the velocity vector; ``scale``/``offset``: mimic map
    (1, 0 otherwise); ``R0``/``p0``: joint placement in the parent joint frame.
    """

    parent: int
    kind: str
    axis: np.ndarray
    iq: int
    iv: int
    scale: float
    offset: float
    R0: np.ndarray
    p0: np.ndarray


def _skew(a) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _rotation(axis: np.ndarray, c, s):
    """R = I + s [a]x + (1 - c) [a]x^2 (exact Rodrigues for c = cos, s = sin), zero terms skipped."""
    aa = np.outer(axis, axis)
    k1, kc, ks = aa, np.eye(3) - aa, _skew(axis)
    rows = []
    for i in range(3):
        row = []
        for j in range(3):
            e = 0
            if abs(k1[i, j]) > 0:
                e = e + float(k1[i, j])
            if abs(kc[i, j]) > 0:
                e = e + float(kc[i, j]) * c
            if abs(ks[i, j]) > 0:
                e = e + float(ks[i, j]) * s
            row.append(e)
        rows.append(ca.horzcat(*row))
    return ca.vertcat(*rows)


def _mimic_secondary(model: pin.Model, data: pin.Data, i: int, jm) -> tuple[str, np.ndarray]:
    """(kind, axis) of the joint type a mimic joint ``i`` wraps (Python exposes only its repr)."""
    m = re.search(r"Mimicking joint type:\s*(\w+)", str(jm))
    name = m.group(1) if m else ""
    if mm := re.fullmatch(r"JointModel([RP])([XYZ])", name):
        return mm.group(1), _AXES[mm.group(2)]
    if name in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
        # the motion subspace of the mimic joint is scaling * S_secondary (constant for these types)
        pin.forwardKinematics(model, data, pin.neutral(model))
        S = np.array(data.joints[i].S).reshape(6)
        vec = S[3:] if name == "JointModelRevoluteUnaligned" else S[:3]
        vec = vec / float(jm.scaling)  # S_mimic = scaling * S_secondary, scaling != 0 here
        return ("R" if name == "JointModelRevoluteUnaligned" else "P"), vec
    raise HandError(model.name or "<model>", f"joint {model.names[i]}",
                    f"unsupported mimicked joint type {name or str(jm)!r}")


def _joint_table(model: pin.Model) -> list[_Joint]:
    data = model.createData()
    joints: list[_Joint] = []
    for i in range(1, model.njoints):
        jmodel = model.joints[i]
        short = jmodel.shortname()
        M = model.jointPlacements[i]
        R0, p0 = np.array(M.rotation), np.array(M.translation).reshape(3)
        scale, offset = 1.0, 0.0
        if m := re.fullmatch(r"JointModel([RP])([XYZ])", short):
            kind, axis = m.group(1), _AXES[m.group(2)]
        elif m := re.fullmatch(r"JointModelRUB([XYZ])", short):
            kind, axis = "RUB", _AXES[m.group(1)]
        elif short in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
            kind = "R" if short == "JointModelRevoluteUnaligned" else "P"
            axis = np.array(jmodel.extract().axis, dtype=float).reshape(3)
            axis = axis / np.linalg.norm(axis)
        elif short == "JointModelMimic":
            jm = jmodel.extract()
            scale, offset = float(jm.scaling), float(jm.offset)
            if scale == 0.0:  # a constant joint: fold jointPlacement * M(offset) into R0, p0
                pin.forwardKinematics(model, data, pin.neutral(model))
                kind, axis = "fixed", np.zeros(3)
                R0, p0 = np.array(data.liMi[i].rotation), np.array(data.liMi[i].translation).reshape(3)
                scale, offset = 0.0, 0.0
            else:
                kind, axis = _mimic_secondary(model, data, i, jm)
        else:
            raise HandError(model.name or "<model>", f"joint {model.names[i]}",
                            f"unsupported joint type {short} (supported: revolute, prismatic, "
                            "continuous (RUB) and mimic joints)")
        joints.append(_Joint(int(model.parents[i]), kind, np.asarray(axis, dtype=float),
                             int(jmodel.idx_q), int(jmodel.idx_v), scale, offset, R0, p0))
    return joints


def _cast(x, like):
    """``x`` as the symbolic type of ``like`` (constant DM results of symbolic inputs become SX/MX)."""
    if isinstance(like, ca.SX) and not isinstance(x, ca.SX):
        return ca.SX(x)
    if isinstance(like, ca.MX) and not isinstance(x, ca.MX):
        return ca.MX(x)
    return x


def _to_casadi(x):
    """numpy / lists -> DM; casadi types pass through."""
    if isinstance(x, (ca.SX, ca.MX, ca.DM)):
        return x
    return ca.DM(np.asarray(x, dtype=float))


class CasadiKinematics:
    """Forward kinematics and Jacobians of a fixed-base Pinocchio model as CasADi expressions.

    Attributes:
        model: the Pinocchio model.
        nq, nv: sizes of the configuration and of the tangent (velocity) space (equal unless the
            model has continuous RUB joints, which take q = (cos, sin)).
        q: SX symbol, shape=(nq, 1), used to build :meth:`function` and the default expressions.
        frame_names: names of the model's frames, in frame-id order.

    Methods taking ``q`` accept SX, MX, DM or array-likes, shape=(nq,) or (nq, 1). SX inputs are
    walked symbolically (intermediate placements are reused across frames for the same ``q``
    object); MX/DM inputs go through one cached SX :class:`casadi.Function` call per ``q``.
    """

    def __init__(self, model: pin.Model):
        self.model = model
        self.nq = int(model.nq)
        self.nv = int(model.nv)
        self.frame_names: list[str] = [f.name for f in model.frames]
        self._frame_ids: dict[str, int] = {}
        for fid, name in enumerate(self.frame_names):
            self._frame_ids.setdefault(name, fid)
        self._joints = _joint_table(model)
        self.q = ca.SX.sym("q", self.nq, 1)
        self._walk_cache: list[tuple[object, list]] = []
        self._self_walk = self._walk_sx(self.q)
        Rs, ps = zip(*self._self_walk)
        self._walk_fun = ca.Function("fk_joints", [self.q], [*Rs, *ps])
        self._functions: dict[tuple[str, ...], ca.Function] = {}

    # ------------------------------------------------------------------ the walk
    def _walk_sx(self, q) -> list[tuple]:
        """[(R_i (3,3), p_i (3,1))] of every joint i (0 = universe) in world, for SX/DM q."""
        out = [(ca.DM.eye(3), ca.DM.zeros(3, 1))]
        for jt in self._joints:
            Rp, pp = out[jt.parent]
            R = ca.mtimes(Rp, ca.DM(jt.R0))
            p = ca.mtimes(Rp, ca.DM(jt.p0)) + pp
            if jt.kind == "R":
                th = q[jt.iq] if (jt.scale == 1.0 and jt.offset == 0.0) else jt.scale * q[jt.iq] + jt.offset
                R = ca.mtimes(R, _rotation(jt.axis, ca.cos(th), ca.sin(th)))
            elif jt.kind == "RUB":
                R = ca.mtimes(R, _rotation(jt.axis, q[jt.iq], q[jt.iq + 1]))
            elif jt.kind == "P":
                d = q[jt.iq] if (jt.scale == 1.0 and jt.offset == 0.0) else jt.scale * q[jt.iq] + jt.offset
                p = p + ca.mtimes(R, ca.DM(jt.axis)) * d
            out.append((R, p))
        return out

    def _as_q(self, q):
        """q as a casadi column, shape=(nq, 1)."""
        q = _to_casadi(q)
        if q.shape == (1, self.nq) and self.nq != 1:
            q = q.T
        if q.shape != (self.nq, 1):
            raise ValueError(f"q must have shape ({self.nq}, 1), got {q.shape}")
        return q

    def _walk(self, q) -> list[tuple]:
        """World placements of all joints for ``q`` (any accepted form); cached per ``q``."""
        if q is self.q:
            return self._self_walk
        q = self._as_q(q)
        if isinstance(q, ca.DM):
            res = self._walk_fun(q)
            return list(zip(res[: len(res) // 2], res[len(res) // 2:]))
        for qc, walk in self._walk_cache:
            if qc is q or (type(qc) is type(q) and ca.is_equal(qc, q, 2)):
                return walk
        if isinstance(q, ca.SX):
            walk = self._walk_sx(q)
        else:  # MX: a single call node of the SX walk
            res = self._walk_fun(q)
            walk = list(zip(res[: len(res) // 2], res[len(res) // 2:]))
        self._walk_cache.append((q, walk))
        del self._walk_cache[:-_WALK_CACHE_SIZE]
        return walk

    def frame_id(self, frame: str) -> int:
        """Pinocchio frame id of ``frame``; :class:`HandError` if unknown."""
        try:
            return self._frame_ids[frame]
        except KeyError:
            raise HandError(self.model.name or "<model>", "frame", f"unknown frame {frame!r}") from None

    def _frame_placement(self, walk, fid: int):
        f = self.model.frames[fid]
        Rj, pj = walk[f.parentJoint]
        R = ca.mtimes(Rj, ca.DM(np.array(f.placement.rotation)))
        p = ca.mtimes(Rj, ca.DM(np.array(f.placement.translation).reshape(3, 1))) + pj
        return R, p

    def _ancestors(self, fid: int) -> list[int]:
        """Joint ids (>= 1) supporting frame ``fid``, root first."""
        return [int(j) for j in self.model.supports[self.model.frames[fid].parentJoint] if j > 0]

    # ------------------------------------------------------------------ public API
    def placement(self, q, frame: str):
        """(R shape=(3,3), p shape=(3,1)) of ``frame`` in world at configuration ``q``."""
        q = self._as_q(q)
        R, p = self._frame_placement(self._walk(q), self.frame_id(frame))
        return _cast(R, q), _cast(p, q)

    def point(self, q, frame: str, local_point):
        """World position, shape=(3,1), of ``local_point`` (shape=(3,), in ``frame``) [m]."""
        R, p = self.placement(q, frame)
        return ca.mtimes(R, ca.reshape(_to_casadi(local_point), 3, 1)) + p

    def jacobian(self, q, frame: str, local_point=None):
        """Frame Jacobian, shape=(6, nv), LOCAL_WORLD_ALIGNED: rows 0-2 the world velocity of the
        point (``local_point`` in ``frame``, default its origin), rows 3-5 the world angular velocity.

        Equals ``pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)`` (for a frame
        offset by ``local_point``); nv == nq, and the linear rows == d(point)/dq, unless the model
        has RUB joints (then see :meth:`point_jacobian` for d(point)/dq).
        """
        q = self._as_q(q)
        walk = self._walk(q)
        fid = self.frame_id(frame)
        R, p = self._frame_placement(walk, fid)
        pt = p if local_point is None else ca.mtimes(R, ca.reshape(_to_casadi(local_point), 3, 1)) + p
        cols: dict[int, object] = {}
        for j in self._ancestors(fid):
            jt = self._joints[j - 1]
            if jt.kind == "fixed":
                continue
            Rj, pj = walk[j]
            aw = ca.mtimes(Rj, ca.DM(jt.axis))
            if jt.kind == "P":
                col = ca.vertcat(aw, ca.DM.zeros(3, 1))
            else:
                col = ca.vertcat(ca.cross(aw, pt - pj), aw)
            if jt.scale != 1.0:
                col = jt.scale * col
            cols[jt.iv] = cols[jt.iv] + col if jt.iv in cols else col
        return _cast(_cast(self._assemble(cols, 6, self.nv), q), pt)

    def point_jacobian(self, q, frame: str, local_point):
        """d(point)/dq, shape=(3, nq), of ``local_point`` (shape=(3,), in ``frame``).

        For RUB joints the (cos, sin) columns are exact on the unit circle (c^2 + s^2 = 1).
        """
        q = self._as_q(q)
        walk = self._walk(q)
        fid = self.frame_id(frame)
        R, p = self._frame_placement(walk, fid)
        pt = ca.mtimes(R, ca.reshape(_to_casadi(local_point), 3, 1)) + p
        cols: dict[int, object] = {}

        def add(i, col):
            cols[i] = cols[i] + col if i in cols else col

        for j in self._ancestors(fid):
            jt = self._joints[j - 1]
            if jt.kind == "fixed":
                continue
            Rj, pj = walk[j]
            aw = ca.mtimes(Rj, ca.DM(jt.axis))
            if jt.kind == "P":
                add(jt.iq, aw if jt.scale == 1.0 else jt.scale * aw)
            elif jt.kind == "R":
                col = ca.cross(aw, pt - pj)
                add(jt.iq, col if jt.scale == 1.0 else jt.scale * col)
            else:  # RUB: dp/dc = -s a x r - c a x (a x r), dp/ds = c a x r - s a x (a x r)
                c, s = q[jt.iq], q[jt.iq + 1]
                axr = ca.cross(aw, pt - pj)
                aaxr = ca.cross(aw, axr)
                add(jt.iq, -s * axr - c * aaxr)
                add(jt.iq + 1, c * axr - s * aaxr)
        return _cast(_cast(self._assemble(cols, 3, self.nq), q), pt)

    def joint_twists(self, q, frame: str) -> dict[int, tuple[int, object, object]] | None:
        """Joint id -> (iq, v shape=(3,1) [m], ω shape=(3,1) [rad]) of every joint moving
        ``frame``: the world twist, at the root origin, per unit of q[iq], so that every point p
        fixed to the frame moves as d(p)/dq[iq] = v + ω × p (the sum over the joints of one iq:
        a mimic joint carries its scale). None if a continuous (RUB) joint moves the frame: its
        (cos, sin) columns are no twist."""
        walk = self._walk(self._as_q(q))
        out: dict[int, tuple[int, object, object]] = {}
        for j in self._ancestors(self.frame_id(frame)):
            jt = self._joints[j - 1]
            if jt.kind == "fixed":
                continue
            if jt.kind == "RUB":
                return None
            Rj, pj = walk[j]
            aw = ca.mtimes(Rj, ca.DM(jt.axis))
            w, v = (ca.DM.zeros(3, 1), aw) if jt.kind == "P" else (aw, ca.cross(pj, aw))
            out[j] = (jt.iq, v * jt.scale, w * jt.scale) if jt.scale != 1.0 else (jt.iq, v, w)
        return out

    @staticmethod
    def _assemble(cols: dict, rows: int, n: int):
        zero = ca.DM.zeros(rows, 1)
        return ca.horzcat(*[cols.get(i, zero) for i in range(n)]) if n else ca.DM.zeros(rows, 0)

    def function(self, frames: list[str]) -> ca.Function:
        """Cached ``ca.Function`` ``q (nq,1) -> (p (3, n), R (3, 3n))`` for ``n = len(frames)``:
        column k of ``p`` is the position of ``frames[k]``, ``R[:, 3k:3k+3]`` its rotation."""
        key = tuple(frames)
        if key not in self._functions:
            Rs, ps = [], []
            for name in key:
                R, p = self._frame_placement(self._self_walk, self.frame_id(name))
                Rs.append(R)
                ps.append(p)
            P = ca.horzcat(*ps) if ps else ca.SX.zeros(3, 0)
            Rall = ca.horzcat(*Rs) if Rs else ca.SX.zeros(3, 0)
            self._functions[key] = ca.Function("fk", [self.q], [ca.SX(P), ca.SX(Rall)], ["q"], ["p", "R"])
        return self._functions[key]

    def numeric_placement(self, q, frame: str) -> tuple[np.ndarray, np.ndarray]:
        """(R shape=(3,3), p shape=(3,)) numpy placement of ``frame`` at numeric ``q``."""
        p, R = self.function([frame])(np.asarray(q, dtype=float).reshape(self.nq, 1))
        return np.array(R), np.array(p).reshape(3)

    def joints_of_frame(self, frame: str) -> list[int]:
        """Sorted q-indices that move ``frame`` (its ancestor joints; a mimic joint counts as its
        primary's index)."""
        out: set[int] = set()
        for j in self._ancestors(self.frame_id(frame)):
            jt = self._joints[j - 1]
            if jt.kind == "fixed":
                continue
            out.update(range(jt.iq, jt.iq + (2 if jt.kind == "RUB" else 1)))
        return sorted(out)

