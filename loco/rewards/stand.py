"""Stand score terms, paper 004 Eq. 1-8 (angles normalised by pi).

Score = R_alive + R_grf - Cost / sum(cost weights); the config lists the cost terms under
``reward.normalise`` with weights 1, 8, 8, 8, 64, 64, 8, 8, 512 (Eq. 3-7).
State attributes: ``grf`` [N, 6], ``activation`` [N, n_muscles] (scaled by
sqrt(effort_muscles / n_muscles) when the body YAML sets ``effort_muscles``), ``pelvis_height``,
``pelvis_height0`` [N], ``pelvis_lin_vel``, ``pelvis_ang_vel`` [N, 3], ``joint_angles``,
``joint_delta`` [N, 8], ``pelvis_pitch``, ``pelvis_roll`` [N], ``hip_adduction`` [N, 2].
"""

from __future__ import annotations

import numpy as np

from loco.rewards import norm, term

PI = np.pi


@term("stand_alive")
def stand_alive(s) -> np.ndarray:
    """R_alive = 1 (Eq. 2)."""
    return np.ones(s.n)


@term("stand_grf")
def stand_grf(s) -> np.ndarray:
    """R_GRF = 1 if ||F_g|| > 0 else 0 (Eq. 1)."""
    return (norm(s.grf) > 1e-6).astype(float)


@term("stand_effort")
def stand_effort(s) -> np.ndarray:
    """-||m^a|| (Eq. 3)."""
    return -norm(s.activation)


@term("stand_height")
def stand_height(s) -> np.ndarray:
    """-(H - H^s)^-: the drop of the pelvis below its standing height (Eq. 4)."""
    return -np.maximum(0.0, s.pelvis_height0 - s.pelvis_height)


@term("stand_pelvis_vel")
def stand_pelvis_vel(s) -> np.ndarray:
    """-||p_dot|| (Eq. 5)."""
    return -norm(s.pelvis_lin_vel)


@term("stand_pelvis_angvel")
def stand_pelvis_angvel(s) -> np.ndarray:
    """-||theta_dot^p|| / pi (Eq. 5)."""
    return -norm(s.pelvis_ang_vel) / PI


@term("stand_joint_angles")
def stand_joint_angles(s) -> np.ndarray:
    """-||theta^J|| / pi (Eq. 5)."""
    return -norm(s.joint_angles) / PI


@term("stand_joint_change")
def stand_joint_change(s) -> np.ndarray:
    """-||delta theta^J|| / pi (Eq. 5)."""
    return -norm(s.joint_delta) / PI


@term("stand_pitch")
def stand_pitch(s) -> np.ndarray:
    """-(gamma / pi)^2, pelvis pitch (Eq. 6)."""
    return -(s.pelvis_pitch / PI) ** 2


@term("stand_roll")
def stand_roll(s) -> np.ndarray:
    """-(phi / pi)^2, pelvis roll (Eq. 6)."""
    return -(s.pelvis_roll / PI) ** 2


@term("stand_adduction")
def stand_adduction(s) -> np.ndarray:
    """-||theta^J_add|| / pi over both hips (Eq. 7, against the scissor-legs posture)."""
    return -norm(s.hip_adduction) / PI
