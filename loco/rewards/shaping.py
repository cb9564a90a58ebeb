"""Shaping terms of paper 000 Eq. 11-15 (after Kolesnikov & Hrinchuk's L2M2019 solution).

State attributes: ``head_rel``, ``foot_l_rel``, ``foot_r_rel`` [N, 3] (positions relative
to the pelvis), ``v_body`` [N, 2] (pelvis horizontal velocity), ``v_tgt`` [N, 2] (target
velocity at the pelvis), ``action`` [N, nu].
"""

from __future__ import annotations

import numpy as np

from loco.rewards import norm, term


@term("crossing_legs")
def crossing_legs(s) -> np.ndarray:
    """r_clp = min(0, (r_head - r_pelvis) . ((r_left - r_pelvis) x (r_right - r_pelvis))) (Eq. 11).

    The scalar triple product changes sign when the legs cross.
    """
    triple = np.einsum("ni,ni->n", s.head_rel, np.cross(s.foot_l_rel, s.foot_r_rel))
    return np.minimum(0.0, triple)


@term("pelvis_velocity_bonus")
def pelvis_velocity_bonus(s) -> np.ndarray:
    """r_pvb = ||v_body|| (Eq. 12)."""
    return norm(s.v_body)


@term("velocity_deviation")
def velocity_deviation(s) -> np.ndarray:
    """r_vdp = -||v_body - v_tgt|| per step; summed over a step by the return (Eq. 13)."""
    return -norm(s.v_body - s.v_tgt)


@term("dense_effort")
def dense_effort(s) -> np.ndarray:
    """r_dep = -||action_t|| (Eq. 14)."""
    return -norm(s.action)


@term("target_bonus")
def target_bonus(s) -> np.ndarray:
    """r_tab (Eq. 15): 0 if ||v_tgt|| > 0.7, 0.1 if in (0.5, 0.7], else 1 - 3.5 ||v_tgt||^2."""
    v = norm(s.v_tgt)
    return np.where(v > 0.7, 0.0, np.where(v > 0.5, 0.1, 1.0 - 3.5 * v**2))
