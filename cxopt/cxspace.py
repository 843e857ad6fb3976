"""The CX-space of an instance: its free coordinates, their bounds, and points in it.

Coordinates, in order: the free joints θ (by URDF name, [rad]), then for each payload its free
position components (``<payload>.x|y|z`` [m]) and, if its rotation is free, a rotation vector
(``<payload>.rx|ry|rz`` [rad]) applied to the nominal orientation: R = exp([r]×) · R_nominal.
The rotation vector is for sampling and grids; the NLP uses a unit quaternion instead.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.spatial.transform import Rotation

from .configuration import Configuration
from .instance import Instance


@dataclass(frozen=True)
class Coordinate:
    """One CX coordinate: ``name``, ``kind`` ("joint" | "position" | "rotation"), its owner
    (finger name for a joint — None for palm joints shared by fingers —, payload name otherwise),
    its index (q index for joints, 0..2 component otherwise) and bounds."""

    name: str
    kind: str
    owner: str | None
    index: int
    lower: float
    upper: float


class CXSpace:
    """The free coordinates of an instance; maps vectors x shape=(dim,) to :class:`Configuration`."""

    def __init__(self, instance: Instance):
        self.instance = instance
        hand = instance.hand
        coords = []
        for j in instance.free_joints:
            i = hand.joint_index(j)
            owners = [f.name for f in hand.fingers if j in f.joints]
            coords.append(Coordinate(j, "joint", owners[0] if len(owners) == 1 else None, i,
                                     float(hand.lower[i]), float(hand.upper[i])))
        for p in instance.payloads:
            for k, c in enumerate("xyz"):
                if p.free_position[k]:
                    coords.append(Coordinate(f"{p.name}.{c}", "position", p.name, k,
                                             float(p.position_lower[k]), float(p.position_upper[k])))
            if p.free_rotation:
                for k, c in enumerate(("rx", "ry", "rz")):
                    coords.append(Coordinate(f"{p.name}.{c}", "rotation", p.name, k, -np.pi, np.pi))
        self.coordinates: tuple[Coordinate, ...] = tuple(coords)

    @property
    def dim(self) -> int:
        """Number of free coordinates, the length of x."""
        return len(self.coordinates)

    @cached_property
    def names(self) -> list[str]:
        """The coordinates' names in x order (joint names, ``<payload>.x``, ``<payload>.rx``...)."""
        return [c.name for c in self.coordinates]

    @cached_property
    def lower(self) -> np.ndarray:
        """Lower bounds, shape=(dim,): joints' URDF limits [rad], positions [m], rotation vector components −π [rad]."""
        return np.array([c.lower for c in self.coordinates])

    @cached_property
    def upper(self) -> np.ndarray:
        """Upper bounds, shape=(dim,): joints' URDF limits [rad], positions [m], rotation vector components π [rad]."""
        return np.array([c.upper for c in self.coordinates])

    def nominal(self) -> np.ndarray:
        """The instance's nominal point (nominal joints and poses, zero rotation vectors)."""
        x = np.zeros(self.dim)
        for k, c in enumerate(self.coordinates):
            if c.kind == "joint":
                x[k] = self.instance.q_nominal[c.index]
            elif c.kind == "position":
                x[k] = self.instance.payload(c.owner).position[c.index]
        return x

    def indices(self, *, finger: str | None = None, payload: str | None = None) -> list[int]:
        """Coordinates that move ``finger`` (its joints, palm joints included) or ``payload``'s pose."""
        hand = self.instance.hand
        out = []
        for k, c in enumerate(self.coordinates):
            if finger is not None and c.kind == "joint" and c.name in next(
                    f for f in hand.fingers if f.name == finger).joints:
                out.append(k)
            elif payload is not None and c.kind != "joint" and c.owner == payload:
                out.append(k)
        return out

    def split(self, x: np.ndarray) -> tuple[np.ndarray, list[tuple[np.ndarray, np.ndarray]]]:
        """x -> (q shape=(nq,) [rad], [(position (3,), quaternion wxyz (4,)) per payload])."""
        x = np.asarray(x, dtype=float)
        q = self.instance.q_nominal.copy()
        pos = {p.name: p.position.copy() for p in self.instance.payloads}
        rotvec = {p.name: np.zeros(3) for p in self.instance.payloads}
        for value, c in zip(x, self.coordinates):
            if c.kind == "joint":
                q[c.index] = value
            elif c.kind == "position":
                pos[c.owner][c.index] = value
            else:
                rotvec[c.owner][c.index] = value
        poses = []
        for p in self.instance.payloads:
            quat = p.quaternion
            if p.free_rotation:
                quat = quaternion_product(rotvec_quaternion(rotvec[p.name]), np.asarray(quat, dtype=float))
            poses.append((pos[p.name], np.asarray(quat, dtype=float)))
        return q, poses

    def coordinates_of(self, q: np.ndarray, poses: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
        """Inverse of :meth:`split`: CX coordinates shape=(dim,) of joints q and payload poses."""
        x = np.zeros(self.dim)
        names = [p.name for p in self.instance.payloads]
        for k, c in enumerate(self.coordinates):
            if c.kind == "joint":
                x[k] = q[c.index]
            else:
                j = names.index(c.owner)
                t, quat = poses[j]
                if c.kind == "position":
                    x[k] = t[c.index]
                else:
                    nominal = Rotation.from_quat(self.instance.payloads[j].quaternion, scalar_first=True)
                    rel = Rotation.from_quat(quat, scalar_first=True) * nominal.inv()
                    x[k] = rel.as_rotvec()[c.index]
        return x

    def point(self, x: np.ndarray) -> Configuration:
        """The CX point of coordinates x, shape=(dim,)."""
        q, poses = self.split(x)
        return Configuration(self.instance, q, poses)


def rotvec_quaternion(v: np.ndarray) -> np.ndarray:
    """Unit quaternion [w, x, y, z] of the rotation vector ``v`` [rad], shape=(3,)."""
    th = float(np.sqrt(v @ v))
    if th < 1e-8:   # series of cos(θ/2), sin(θ/2)/θ: exact to round-off there
        return np.array([1.0 - th * th / 8.0, *(0.5 - th * th / 48.0) * v])
    return np.array([np.cos(th / 2), *(np.sin(th / 2) / th) * v])


def quaternion_product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a ⊗ b of quaternions [w, x, y, z] (rotation b, then a), normalised."""
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    q = np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                  w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                  w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                  w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])
    return q / np.sqrt(q @ q)
