"""Learn-to-Move 2019 reward terms (paper 000 Eq. 1-2; osim-rl ``L2M2019Env.get_reward_1``).

The task accumulates, per world, since the last footstep: ``step_duration`` (sum of dt),
``step_del_v`` ([N, 2], sum of (v_body - v_tgt) dt) and ``step_effort`` (sum over muscles
of activation^2 dt); ``footstep_new`` [N] is True on the step a foot touches down (vertical
GRF crosses 5 % of body weight). Config weights: alive 0.1, footstep 10, velocity 1, effort 1.
"""

from __future__ import annotations

import numpy as np

from loco.rewards import norm, term


@term("alive")
def alive(s) -> np.ndarray:
    """r_alive: 1 per step (weighted 0.1 in L2M)."""
    return np.ones(s.n)


@term("footstep")
def footstep(s) -> np.ndarray:
    """r_step = step duration, paid at a new footstep (Eq. 2)."""
    return np.where(s.footstep_new, s.step_duration, 0.0)


@term("velocity_cost")
def velocity_cost(s) -> np.ndarray:
    """-c_vel = -|| sum_step (v_body - v_tgt) dt ||, paid at a new footstep (Eq. 2)."""
    return np.where(s.footstep_new, -norm(s.step_del_v), 0.0)


@term("effort_cost")
def effort_cost(s) -> np.ndarray:
    """-c_eff = -sum_step sum_m A_m^2 dt, paid at a new footstep (Eq. 2)."""
    return np.where(s.footstep_new, -s.step_effort, 0.0)
