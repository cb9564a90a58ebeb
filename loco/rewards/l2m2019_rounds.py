"""The L2M2019 round rules osim-rl applies on top of the footstep reward (``L2M2019Env``,
``get_reward_1`` for difficulties 0-2, ``get_reward_2`` for difficulty 3); `env=walk_l2m2019`
fills the state they read (`loco.envs.tasks.walk_l2m2019`).

- ``velocity_cost_r1`` (round 1) and ``velocity_cost_r2`` (round 2, osim-rl's weight 3): the
  per-footstep velocity deviation of ``velocity_cost``, each paid in its round only.
- ``success_bonus`` (round 1, weight 10): 1 on the last step of an episode that did not
  fall, plus that step's footstep duration when a footstep is paid on it (osim-rl adds
  ``reward_footstep_0 + 10``; where no footstep is paid on that step osim-rl's variable is
  unbound and its step raises, here the duration reads 0).
- ``target_reached`` (round 2, weight 500): 1 on the step after the agent has stayed at a
  target long enough (osim-rl pays the flag its field set on the previous step).
"""

from __future__ import annotations

import numpy as np

from loco.rewards import norm, term


@term("velocity_cost_r1")
def velocity_cost_r1(s) -> np.ndarray:
    """-|| sum_step (v_body - v_tgt) dt || at a paid footstep, round 1 (difficulty 0-2)."""
    return np.where(s.footstep_new & ~s.round2, -norm(s.step_del_v), 0.0)


@term("velocity_cost_r2")
def velocity_cost_r2(s) -> np.ndarray:
    """-|| sum_step (v_body - v_tgt) dt || at a paid footstep, round 2 (difficulty 3)."""
    return np.where(s.footstep_new & s.round2, -norm(s.step_del_v), 0.0)


@term("success_bonus")
def success_bonus(s) -> np.ndarray:
    """Round 1: 1 + the paid footstep's duration on the last step of an unfallen episode."""
    paid = np.where(s.footstep_new, s.step_duration, 0.0)
    return np.where(s.success & ~s.round2, 1.0 + paid, 0.0)


@term("target_reached")
def target_reached(s) -> np.ndarray:
    """Round 2: 1 on the step after a target was held (+500 in osim-rl)."""
    return (s.target_reached & s.round2).astype(np.float64)
