"""IMU-tracking terms of paper 000 Eq. 10: r = -|IMU_col - IMU_obs| per axis.

State attributes: ``imu_rpy`` [N, 3] (observed pelvis IMU roll, pitch, yaw, rad) and
``imu_ref_rpy`` [N, 3] (the collected reference at each world's current time).
"""

from __future__ import annotations

import numpy as np

from loco.rewards import term


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def _dev(s, axis: int) -> np.ndarray:
    return -np.abs(_wrap(s.imu_ref_rpy[:, axis] - s.imu_rpy[:, axis]))


@term("imu_roll")
def imu_roll(s) -> np.ndarray:
    """-|roll_ref - roll_obs| (Eq. 10, angle difference wrapped to [-pi, pi))."""
    return _dev(s, 0)


@term("imu_pitch")
def imu_pitch(s) -> np.ndarray:
    """-|pitch_ref - pitch_obs| (Eq. 10)."""
    return _dev(s, 1)


@term("imu_yaw")
def imu_yaw(s) -> np.ndarray:
    """-|yaw_ref - yaw_obs| (Eq. 10)."""
    return _dev(s, 2)
