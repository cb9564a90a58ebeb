"""Muscle-tendon lengths and moment arms from the OpenSim path geometry itself.

This is the reference the MJCF muscles are validated against. It re-implements, for the
joint and path-point types in :mod:`loco.assets_build.osim`, what OpenSim does:

- body poses by chaining joints: parent frame -> joint frame in parent
  (``location_in_parent``/``orientation_in_parent``) -> the joint's spatial transform
  (``CustomJoint`` rotations applied in order as body-fixed rotations, translations along
  their axes in the parent frame, each a function of its coordinate, e.g. the knee's
  ``SimmSpline`` tibia translation) -> child frame;
- the path: straight segments between consecutive *active* points, where a
  ``ConditionalPathPoint`` is active only while its coordinate is inside its range, and a
  ``MovingPathPoint``'s location in its body is a spline of its coordinate;
- the moment arm about coordinate ``q``: ``r = -dl/dq`` (central difference), OpenSim's
  sign convention (positive when tension drives ``q`` positive).
"""

from __future__ import annotations

import numpy as np

from loco.assets_build.osim import Joint, Muscle, OsimModel

Pose = tuple[np.ndarray, np.ndarray]  # (R, p): rotation and origin in ground


def axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix for ``angle`` about unit ``axis``."""
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * (K @ K)


def body_fixed_xyz(angles: np.ndarray) -> np.ndarray:
    """OpenSim's frame orientation: body-fixed X-Y-Z rotations."""
    R = np.eye(3)
    for k in range(3):
        R = R @ axis_angle(np.eye(3)[k], float(angles[k]))
    return R


def joint_transform(joint: Joint, q: dict[str, float]) -> Pose:
    """Pose of the child joint frame in the parent joint frame at coordinates ``q``."""
    R = np.eye(3)
    t = np.zeros(3)
    for ax in joint.axes:
        v = ax.value(q)
        if ax.kind == "rotation":
            R = R @ axis_angle(ax.axis, v)
        else:
            t = t + v * ax.axis / np.linalg.norm(ax.axis)
    return R, t


class OsimKinematics:
    """Forward kinematics and muscle paths of an :class:`OsimModel`."""

    def __init__(self, model: OsimModel):
        self.model = model
        self.coords = model.coordinates

    def default_q(self) -> dict[str, float]:
        """All coordinates at their defaults (locked ones stay there)."""
        return {n: c.default for n, c in self.coords.items()}

    def poses(self, q: dict[str, float]) -> dict[str, Pose]:
        out: dict[str, Pose] = {"ground": (np.eye(3), np.zeros(3))}
        pending = [b for b in self.model.bodies.values() if b.joint is not None]
        while pending:
            rest = []
            for b in pending:
                j = b.joint
                if j.parent not in out:
                    rest.append(b)
                    continue
                Rp, pp = out[j.parent]
                Rpj = Rp @ body_fixed_xyz(j.ori_in_parent)
                ppj = pp + Rp @ j.loc_in_parent
                Rj, tj = joint_transform(j, q)
                Rc_j = body_fixed_xyz(j.ori_in_child)
                Rcf = Rpj @ Rj  # child joint frame in ground
                pcf = ppj + Rpj @ tj
                Rc = Rcf @ Rc_j.T
                pc = pcf - Rc @ j.loc_in_child
                out[b.name] = (Rc, pc)
            if len(rest) == len(pending):
                raise ValueError(f"bodies without a parent chain: {[b.name for b in rest]}")
            pending = rest
        return out

    def path_points(self, muscle: Muscle, q: dict[str, float]) -> np.ndarray:
        """Ground-frame locations of the muscle's active path points at ``q``."""
        P = self.poses(q)
        pts = []
        for pp in muscle.points:
            if pp.active(q):
                R, p = P[pp.body]
                pts.append(p + R @ pp.position(q))
        return np.array(pts)

    def length(self, muscle: Muscle, q: dict[str, float]) -> float:
        pts = self.path_points(muscle, q)
        return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())

    def moment_arm(self, muscle: Muscle, coord: str, q: dict[str, float], h: float = 1e-5) -> float:
        """``-dl/dq`` by central difference (OpenSim's definition of the moment arm)."""
        qp, qm = dict(q), dict(q)
        qp[coord] += h
        qm[coord] -= h
        return -(self.length(muscle, qp) - self.length(muscle, qm)) / (2 * h)
