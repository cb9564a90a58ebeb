"""The pelvis IMU reading and its measured reference (paper 000 Eq. 10, Fig. 8).

`quat_to_rpy` turns the IMU site's frame quaternion into the roll, pitch, yaw the Walk task
observes and rewards; `load_imu_reference` reads the reference trace (``imu_reference_array``,
[T, 3] rad at 100 Hz, or ``loco.data.reference.load_imu_reference(imu_reference)``), used
by the ``imu_*`` terms and by mid-gait starts that take the pelvis orientation from it
(`loco.envs.tasks.reference_start`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np


def quat_to_rpy(q: np.ndarray) -> np.ndarray:
    """Roll (x), pitch (y), yaw (z) [N, 3] of unit quaternions [N, 4] (w, x, y, z), ZYX order."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], 1)


def load_imu_reference(cfg: Mapping[str, Any]) -> np.ndarray:
    """[T, 3] roll, pitch, yaw (rad, 100 Hz) from the config (see module docs)."""
    arr = cfg["imu_reference_array"]
    if arr is not None:
        ref = np.asarray(arr, dtype=float)
    else:
        try:
            from loco.data.reference import load_imu_reference as load
        except ImportError as e:
            raise ImportError(
                "the IMU reference (imu_* reward terms, reference_init_pelvis) needs loco.data, "
                f"not available ({e}); set env.imu_reference_array or drop them"
            ) from e
        r = load(cfg["imu_reference"])
        if abs(float(r.dt) - float(cfg["control_dt"])) > 1e-9:
            raise ValueError(f"IMU reference dt={r.dt} differs from the control step")
        ref = np.stack([np.asarray(r.roll), np.asarray(r.pitch), np.asarray(r.yaw)], 1)
    if ref.ndim != 2 or ref.shape[1] != 3 or len(ref) == 0 or not np.isfinite(ref).all():
        raise ValueError(f"IMU reference must be a finite [T, 3] array, got shape {ref.shape}")
    return ref
