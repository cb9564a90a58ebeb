"""The reference gait cycle a task imitates or starts from: the measured cycle of
`loco.data.reference` (or one given inline) and its pelvis IMU angles over one cycle."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from loco.data.cycle import periodic_derivative


class _InlineGait:
    """A reference cycle given inline in the config (tests, quick experiments)."""

    def __init__(self, raw: Mapping[str, Any], dt: float) -> None:
        self.dt = dt
        self.names = list(raw["names"])
        self.positions = np.asarray(raw["positions"], float)
        self.velocities = np.asarray(raw["velocities"], float)

    def at_phase(self, phase: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        i = np.floor(np.asarray(phase) * len(self.positions)).astype(int) % len(self.positions)
        return self.positions[i], self.velocities[i]


def load_gait(cfg: Mapping[str, Any]):
    """The reference gait cycle: ``gait_reference_array`` ({names, positions [T, J],
    velocities [T, J]} at the control step) if given, else
    ``loco.data.reference.load_gait_reference(gait_reference)``."""
    dt = float(cfg["control_dt"])
    if cfg["gait_reference_array"] is not None:
        return _InlineGait(cfg["gait_reference_array"], dt)
    try:
        from loco.data.reference import load_gait_reference
    except ImportError as e:
        raise ImportError(f"a reference gait is needed: loco.data is not "
                          f"available ({e}); set env.gait_reference_array") from e
    ref = load_gait_reference(cfg["gait_reference"])
    if abs(float(ref.dt) - dt) > 1e-9:
        raise ValueError(f"gait reference dt={ref.dt} differs from the control step {dt}")
    return ref


def pelvis_cycle(ref: np.ndarray, n: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Pelvis roll, pitch, yaw [n, 3] over one gait cycle of ``n`` control steps and their
    rates (rad/s), from the IMU reference ``ref`` [T, 3] (the cycle repeated from left heel
    strike, `loco.envs.tasks.imu.load_imu_reference`)."""
    if len(ref) < n:
        raise ValueError(f"the IMU reference has {len(ref)} rows, fewer than the gait cycle's "
                         f"{n} (reference_init_pelvis, and imu_* terms with a gait clock, read "
                         "one cycle of it); give a trace of at least one cycle")
    if len(ref) >= 2 * n and not np.allclose(ref[n:2 * n], ref[:n], atol=1e-6):
        raise ValueError("the IMU reference does not repeat with the gait cycle's period "
                         f"({n} steps); it must be the same measured cycle as the gait")
    rpy = ref[:n]
    return rpy, periodic_derivative(rpy, dt)
