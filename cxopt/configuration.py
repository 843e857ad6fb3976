"""A point of the CX-space with its geometry evaluated once: read by every exact set test."""

from __future__ import annotations

from functools import cached_property

import numpy as np
import pinocchio as pin

from .errors import InputError
from .instance import Instance


class Configuration:
    """Joint values q shape=(nq,) [rad] and one pose per payload (position [m], quaternion
    [w, x, y, z]) in the hand root frame; link and collision-object placements from Pinocchio.
    """

    def __init__(self, instance: Instance, q: np.ndarray, poses: list[tuple[np.ndarray, np.ndarray]]):
        """Anything but what :func:`checked_state` takes is an :class:`~cxopt.errors.InputError`."""
        self.instance = instance
        self.q, self.poses = checked_state(instance, q, poses)
        hand = instance.hand
        self.data = hand.model.createData()
        pin.framesForwardKinematics(hand.model, self.data, self.q)
        self.geom_data = hand.collision_model.createData()
        pin.updateGeometryPlacements(hand.model, self.data, hand.collision_model, self.geom_data)

    @classmethod
    def nominal(cls, instance: Instance) -> "Configuration":
        """The instance's nominal point: joints ``q_nominal`` and every payload's nominal pose."""
        return cls(instance, instance.q_nominal, [(p.position, p.quaternion) for p in instance.payloads])

    @classmethod
    def of_grasp(cls, instance: Instance, grasp) -> "Configuration":
        """A grasp record's joints and payload poses (a :class:`~cxopt.grasp.Grasp` of ``instance``:
        a value for each of its hand's joints, its payloads by name in order; else an
        :class:`~cxopt.errors.InputError`)."""
        where = f"grasp of {grasp.instance}"
        missing = [j for j in instance.hand.joint_names if j not in grasp.joints]
        if missing:
            raise InputError(where, "joints", f"no value for joint {missing[0]!r} of hand {instance.hand.name} "
                                              f"(instance {instance.name}): a grasp of another hand?")
        names, got = [p.name for p in instance.payloads], [o.get("name") for o in grasp.objects]
        if got != names:
            raise InputError(where, "objects", f"{got} are not the payloads {names} of instance {instance.name}")
        q = np.array([grasp.joints[j] for j in instance.hand.joint_names], dtype=float)
        return cls(instance, q, [(o["position"], o["quaternion"]) for o in grasp.objects])

    def link_placement(self, link: str) -> pin.SE3:
        """Placement of a link's body frame in the hand root frame."""
        return self.data.oMf[self.instance.hand.model.getFrameId(link, pin.BODY)]

    def geometry_placement(self, gid: int) -> pin.SE3:
        """Placement of hand collision object ``gid`` in the hand root frame."""
        return self.geom_data.oMg[gid]

    def payload_placement(self, index: int) -> pin.SE3:
        """Placement of payload ``index`` in the hand root frame."""
        return placement(*self.poses[index])

    def payload_center(self, index: int) -> np.ndarray:
        """Centre of mass [m] shape=(3,) of payload ``index`` in the hand root frame: the
        torque reference of the grasp's quality and loads (its origin for a symmetric primitive)."""
        return payload_center(self.instance.payloads[index].shape, self.payload_placement(index))

    def obstacle_placement(self, index: int) -> pin.SE3:
        """Placement of obstacle ``index`` in the hand root frame (its pose composed with the
        placement of the payload it is fixed to, or alone when it is fixed to the hand)."""
        obstacle = self.instance.obstacles[index]
        local = placement(obstacle.pose.position, obstacle.pose.quaternion)
        if obstacle.frame == "hand":
            return local
        j = [p.name for p in self.instance.payloads].index(obstacle.frame)
        return self.payload_placement(j) * local

    @cached_property
    def joints_by_name(self) -> dict[str, float]:
        """Every joint of the URDF by name [rad] (the grasp file's ``joints``)."""
        return dict(zip(self.instance.hand.joint_names, map(float, self.q)))

    def within_limits(self, tol: float = 1e-9) -> bool:
        """Every joint within the hand's URDF limits, up to ``tol`` [rad] outside them."""
        hand = self.instance.hand
        return bool(np.all(self.q >= hand.lower - tol) and np.all(self.q <= hand.upper + tol))


def checked_state(instance: Instance, q, poses, key: str = "") -> tuple[np.ndarray, list]:
    """(q, poses) as float arrays: finite joints shape=(nq,) [rad] and one (position shape=(3,)
    [m], non-zero quaternion shape=(4,) [w, x, y, z]) per payload; else an
    :class:`~cxopt.errors.InputError` under ``<key> q`` or ``<key> poses``."""
    kq, kp = f"{key} q".strip(), f"{key} poses".strip()
    q = _finite(q, (instance.hand.nq,), kq, "joint values [rad]")
    try:
        pairs = [(t, quat) for t, quat in poses]
    except (TypeError, ValueError):
        raise InputError(None, kp, "expected one (position, quaternion) pair per payload") from None
    if len(pairs) != len(instance.payloads):
        raise InputError(None, kp, f"expected {len(instance.payloads)} (position, quaternion) pairs, "
                                   f"one per payload, got {len(pairs)}")
    out = [(_finite(t, (3,), kp, "a position [m]"), _finite(quat, (4,), kp, "a quaternion")) for t, quat in pairs]
    if any(not np.any(quat) for _, quat in out):
        raise InputError(None, kp, "a quaternion is zero")
    return q, out


def _finite(value, shape: tuple, key: str, what: str) -> np.ndarray:
    """``value`` as a float array of ``shape`` with finite entries, else an InputError."""
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(None, key, f"expected {what}, got {type(value).__name__}") from None
    if v.shape != shape or not np.all(np.isfinite(v)):
        raise InputError(None, key, f"expected {what}: {shape[0]} finite numbers, got shape {v.shape}"
                                    + ("" if v.shape != shape else " with a NaN or an infinity"))
    return v


def placement(t, quat) -> pin.SE3:
    """``pin.SE3`` of position ``t`` [m] and quaternion ``quat`` [w, x, y, z] (normalised)."""
    w, x, y, z = quat
    return pin.SE3(pin.Quaternion(w, x, y, z).normalized().toRotationMatrix(), np.asarray(t, dtype=float))


def payload_center(shape, M: pin.SE3) -> np.ndarray:
    """Centre of mass [m] shape=(3,) of ``shape`` placed at ``M`` (hand root frame)."""
    return np.asarray(M.act(np.asarray(shape.center_of_mass, dtype=float)), dtype=float)
