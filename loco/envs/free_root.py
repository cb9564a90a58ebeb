"""A free-joint base read as OpenSim's six pelvis coordinates, vectorised over worlds.

The L2M state (`loco.envs.l2m_state`) reads the pelvis as osim-rl does: OpenSim's
``pelvis_tx, ty, tz`` (ground frame: x forward, y up, z right) and ``pelvis_tilt, list,
rotation``, body-fixed rotations about z, then x, then y, i.e. R = Rz(tilt) Rx(list)
Ry(rotation) (the pelvis CustomJoint of gait14dof22musc_20170320.osim; the generated MJCFs
keep that order, assets/models/README.md), and their time derivatives. A MuJoCo free joint
holds its body's world position and orientation quaternion (w, x, y, z) in qpos, and in
qvel the linear velocity in the world frame and the angular velocity in the body's own
frame (MuJoCo documentation, "Floating objects"). `FreeRoot.read` turns one into the
other. ``forward`` and ``up`` name the free body's local axes that point forward and up
when the pelvis has tilt = list = rotation = 0, e.g. MyoLeg's (``-y``, ``z``).
"""

from __future__ import annotations

import numpy as np

# columns: OpenSim ground's x (forward), y (up), z (right) in MuJoCo world coordinates
# (x forward, y left, z up)
OSIM_IN_WORLD = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
AXIS = {"x": (1, 0, 0), "-x": (-1, 0, 0), "y": (0, 1, 0), "-y": (0, -1, 0), "z": (0, 0, 1),
        "-z": (0, 0, -1)}


def neutral_orientation(forward: str, up: str) -> np.ndarray:
    """World-from-body rotation of the free body at zero tilt, list and rotation: its
    ``forward`` axis along world x, ``up`` along world z (rows: forward, left, up)."""
    f, u = np.array(AXIS[forward], float), np.array(AXIS[up], float)
    if abs(f @ u) > 0:
        raise ValueError(f"root forward {forward!r} and up {up!r} are not perpendicular")
    return np.stack([f, np.cross(u, f), u])


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    """Rotation matrices [N, 3, 3] of quaternions [N, 4] (w, x, y, z; normalised here; a
    zero quaternion, a zeroed unstable world's, gives the identity)."""
    norm = np.linalg.norm(q, axis=1, keepdims=True)
    q = q / np.where(norm > 0, norm, 1.0)
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], 1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], 1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], 1),
    ], 1)


class FreeRoot:
    """Reads OpenSim pelvis coordinates [N, 6] and rates [N, 6] from a free joint."""

    def __init__(self, qpos_adr: int, dof_adr: int, forward: str = "x", up: str = "z") -> None:
        self.q, self.v = int(qpos_adr), int(dof_adr)
        # R_osim = M^T R A with A = R0^T M: the pelvis orientation in OpenSim ground axes
        # relative to the neutral pose; an angular velocity w_body maps to the OpenSim
        # pelvis frame as A^T w_body (row vectors: w_body @ A)
        self.A = neutral_orientation(forward, up).T @ OSIM_IN_WORLD
        self.MT = OSIM_IN_WORLD.T

    def read(self, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(coordinates, rates) [N, 6] each: tx, ty, tz, tilt, list, rotation."""
        q, v = self.q, self.v
        pos, lin = qpos[:, q:q + 3], qvel[:, v:v + 3]
        R = self.MT @ quat_to_mat(qpos[:, q + 3:q + 7]) @ self.A
        # R = Rz(t) Rx(l) Ry(r): R[2,1] = sin l, R[0,1] = -sin t cos l, R[1,1] = cos t cos l,
        # R[2,0] = -cos l sin r, R[2,2] = cos l cos r
        tilt = np.arctan2(-R[:, 0, 1], R[:, 1, 1])
        lst = np.arcsin(np.clip(R[:, 2, 1], -1.0, 1.0))
        rot = np.arctan2(-R[:, 2, 0], R[:, 2, 2])
        # body-frame angular velocity of R = Rz(t) Rx(l) Ry(r):
        # w = (l' cos r - t' sin r cos l, r' + t' sin l, l' sin r + t' cos r cos l)
        w = qvel[:, v + 3:v + 6] @ self.A
        cr, sr = np.cos(rot), np.sin(rot)
        cl = np.maximum(np.cos(lst), 1e-9)  # cos(list) = 0 only for a pelvis on its side
        dl = w[:, 0] * cr + w[:, 2] * sr
        dt = (w[:, 2] * cr - w[:, 0] * sr) / cl
        dr = w[:, 1] - dt * np.sin(lst)
        coords = np.stack([pos[:, 0], pos[:, 2], -pos[:, 1], tilt, lst, rot], 1)
        rates = np.stack([lin[:, 0], lin[:, 2], -lin[:, 1], dt, dl, dr], 1)
        return coords, rates
