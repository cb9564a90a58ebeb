"""AmputeeWalk terms, paper 002 Eq. 3.2-3.4: imitation of a reference gait plus the goal.

Imitation (Eq. 3.3): per joint j (hip, knee, ankle of both legs) R = exp(-alpha L) with
L = (x_obs - x_ref)^2, summed over joints, for positions and for velocities. Goal
(Eq. 3.2): distance travelled plus alive; Eq. 3.4 weights them 0.6 / 0.4 (config).
State attributes: ``imit_q``, ``imit_q_ref``, ``imit_qd``, ``imit_qd_ref`` [N, J],
``imit_alpha_pos``, ``imit_alpha_vel`` (floats), ``pelvis_dx`` [N] (forward displacement of
the pelvis during the step, m); for ``imitation_speed`` ``speed_avg`` [N] (the pelvis
forward speed averaged over the last ``speed_tau`` s, m/s, 0 unless upright),
``speed_ref`` and ``alpha_speed`` (floats).
"""

from __future__ import annotations

import numpy as np

from loco.rewards import term


@term("imitation_pos")
def imitation_pos(s) -> np.ndarray:
    """sum_j exp(-alpha_pos (q_j - q_ref_j)^2) (Eq. 3.3, positions)."""
    return np.exp(-s.imit_alpha_pos * (s.imit_q - s.imit_q_ref) ** 2).sum(1)


@term("imitation_vel")
def imitation_vel(s) -> np.ndarray:
    """sum_j exp(-alpha_vel (qd_j - qd_ref_j)^2) (Eq. 3.3, velocities)."""
    return np.exp(-s.imit_alpha_vel * (s.imit_qd - s.imit_qd_ref) ** 2).sum(1)


@term("distance")
def distance(s) -> np.ndarray:
    """Reward_distance: forward pelvis displacement in this step, m (Eq. 3.2)."""
    return np.asarray(s.pelvis_dx, dtype=float)


@term("imitation_speed")
def imitation_speed(s) -> np.ndarray:
    """exp(-alpha_speed (v_avg - v_ref)^2): the reference cycle's forward speed, tracked like
    a joint of Eq. 3.3 (not in paper 002). Bounded, so a forward fall (a brief burst of
    speed, then 0 once the pelvis drops) pays little, and stepping in place pays ~0."""
    if not hasattr(s, "speed_avg"):
        raise KeyError("reward term imitation_speed needs the averaged pelvis speed, which "
                       "only the Walk tasks (env=walk, walk_planar, ...) provide; drop the term "
                       "from env.reward.terms for this task")
    return np.exp(-s.alpha_speed * (s.speed_avg - s.speed_ref) ** 2)
