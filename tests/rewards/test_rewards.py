"""Every reward term on a hand-built state with a known value, and the reward spec."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from loco.rewards import TERMS, RewardSpec, term

PI = np.pi


def S(**kw) -> SimpleNamespace:
    return SimpleNamespace(n=len(next(iter(kw.values()))), **kw)


def a(*rows) -> np.ndarray:
    return np.array(rows, dtype=float)


# ---- L2M (paper 000 Eq. 1-2) ----------------------------------------------------------------
def test_alive_is_one_per_world():
    s = S(footstep_new=np.array([True, False]))
    assert TERMS["alive"](s).tolist() == [1.0, 1.0]


def test_footstep_pays_step_duration_only_on_new_step():
    s = S(footstep_new=np.array([True, False]), step_duration=np.array([0.42, 0.3]))
    assert TERMS["footstep"](s).tolist() == pytest.approx([0.42, 0.0])


def test_velocity_cost_is_norm_of_accumulated_deviation():
    s = S(footstep_new=np.array([True, False]), step_del_v=a([0.3, 0.4], [1.0, 1.0]))
    assert TERMS["velocity_cost"](s).tolist() == pytest.approx([-0.5, 0.0])


def test_effort_cost_is_accumulated_squared_activation():
    s = S(footstep_new=np.array([True, False]), step_effort=np.array([0.07, 5.0]))
    assert TERMS["effort_cost"](s).tolist() == pytest.approx([-0.07, 0.0])


# ---- L2M2019 round rules (osim-rl get_reward_1 / get_reward_2) ------------------------------
def test_each_round_pays_its_own_velocity_cost():
    s = S(footstep_new=np.array([True, True, False]), step_del_v=a([0.3, 0.4], [0.3, 0.4],
                                                                  [1.0, 0.0]),
          round2=np.array([False, True, True]))
    assert TERMS["velocity_cost_r1"](s).tolist() == pytest.approx([-0.5, 0.0, 0.0])
    assert TERMS["velocity_cost_r2"](s).tolist() == pytest.approx([0.0, -0.5, 0.0])


def test_round_one_success_pays_one_and_the_footstep_duration_again():
    s = S(success=np.array([True, True, False, True]),
          footstep_new=np.array([True, False, True, True]),
          step_duration=np.array([0.4, 0.3, 0.2, 0.5]),
          round2=np.array([False, False, False, True]))
    assert TERMS["success_bonus"](s).tolist() == pytest.approx([1.4, 1.0, 0.0, 0.0])


def test_round_two_pays_a_held_target():
    s = S(target_reached=np.array([True, False, True]), round2=np.array([True, True, False]))
    assert TERMS["target_reached"](s).tolist() == [1.0, 0.0, 0.0]


# ---- shaping (paper 000 Eq. 11-15) ----------------------------------------------------------
def test_crossing_legs_triple_product():
    # head up, both feet 0.2 m ahead, 0.1 m to their side, 1 m down (x fwd, y left, z up)
    head, left, right = a([0, 0, 1.0]), a([0.2, 0.1, -1.0]), a([0.2, -0.1, -1.0])
    lxr = np.cross(left[0], right[0])
    assert lxr == pytest.approx([-0.2, 0.0, -0.04])
    s = S(head_rel=head, foot_l_rel=left, foot_r_rel=right)
    assert TERMS["crossing_legs"](s)[0] == pytest.approx(-0.04)
    s2 = S(head_rel=head, foot_l_rel=right, foot_r_rel=left)  # swapped: positive -> 0
    assert TERMS["crossing_legs"](s2)[0] == 0.0


def test_pelvis_velocity_bonus_and_deviation():
    s = S(v_body=a([3.0, 4.0]), v_tgt=a([0.0, 4.0]))
    assert TERMS["pelvis_velocity_bonus"](s)[0] == pytest.approx(5.0)
    assert TERMS["velocity_deviation"](s)[0] == pytest.approx(-3.0)


def test_dense_effort_is_minus_action_norm():
    s = S(action=a([0.6, 0.8, 0.0]))
    assert TERMS["dense_effort"](s)[0] == pytest.approx(-1.0)


def test_target_bonus_three_bands():
    v = a([0.8, 0.0], [0.6, 0.0], [0.4, 0.0], [0.0, 0.0])
    out = TERMS["target_bonus"](S(v_tgt=v))
    assert out.tolist() == pytest.approx([0.0, 0.1, 1 - 3.5 * 0.16, 1.0])


# ---- IMU (paper 000 Eq. 10) -----------------------------------------------------------------
def test_step_advance_reads_the_task_state():
    assert TERMS["step_advance"](S(step_advance=np.array([0.4, 0.0]))).tolist() == [0.4, 0.0]


def test_upright_progress_reads_the_task_state():
    """The Walk task computes it (tests/envs/test_envs.py); the term passes it on."""
    s = S(upright_progress=np.array([0.012, -0.003]))
    assert TERMS["upright_progress"](s).tolist() == [0.012, -0.003]


def test_imitation_speed_peaks_at_the_reference_speed_and_is_bounded():
    s = S(speed_avg=np.array([1.2, 0.0, 3.0, 1.0]), speed_ref=1.2, alpha_speed=4.0)
    out = TERMS["imitation_speed"](s)
    assert out.tolist() == pytest.approx(np.exp(-4.0 * np.array([0, 1.44, 3.24, 0.04])))
    assert out[0] == 1.0 and out[1] < 0.01  # walking at the reference pays 1, standing ~0
    with pytest.raises(KeyError, match="only the Walk tasks"):
        TERMS["imitation_speed"](S(imit_q=np.zeros((2, 6))))  # a task without the average


def test_imu_terms_absolute_deviation_wrapped():
    s = S(imu_rpy=a([0.1, -0.2, 3.1]), imu_ref_rpy=a([0.3, 0.2, -3.1]))
    assert TERMS["imu_roll"](s)[0] == pytest.approx(-0.2)
    assert TERMS["imu_pitch"](s)[0] == pytest.approx(-0.4)
    assert TERMS["imu_yaw"](s)[0] == pytest.approx(-(2 * PI - 6.2))  # across +-pi


# ---- Stand (paper 004 Eq. 1-8) --------------------------------------------------------------
def stand_state() -> SimpleNamespace:
    return S(
        grf=a([0, 0, 0.5, 0, 0, 0.5], [0, 0, 0, 0, 0, 0]),
        activation=np.full((2, 22), 0.5),
        pelvis_height=np.array([0.9, 1.0]), pelvis_height0=np.array([0.95, 0.95]),
        pelvis_lin_vel=a([0.3, 0.0, 0.4], [0, 0, 0]),
        pelvis_ang_vel=a([PI, 0, 0], [0, 0, 0]),
        joint_angles=np.tile([PI / 2, 0, 0, 0, 0, 0, 0, 0], (2, 1)),
        joint_delta=np.tile([0, 0, 0, 0, 0, 0, 0, PI / 4], (2, 1)),
        pelvis_pitch=np.array([PI / 2, 0.0]), pelvis_roll=np.array([-PI / 4, 0.0]),
        hip_adduction=a([0.3 * PI, 0.4 * PI], [0, 0]),
    )


@pytest.mark.parametrize("name, expected", [
    ("stand_alive", [1.0, 1.0]),
    ("stand_grf", [1.0, 0.0]),
    ("stand_effort", [-0.5 * np.sqrt(22), -0.5 * np.sqrt(22)]),
    ("stand_height", [-0.05, 0.0]),
    ("stand_pelvis_vel", [-0.5, 0.0]),
    ("stand_pelvis_angvel", [-1.0, 0.0]),
    ("stand_joint_angles", [-0.5, -0.5]),
    ("stand_joint_change", [-0.25, -0.25]),
    ("stand_pitch", [-0.25, 0.0]),
    ("stand_roll", [-0.0625, 0.0]),
    ("stand_adduction", [-0.5, 0.0]),
])
def test_stand_terms(name, expected):
    assert TERMS[name](stand_state()).tolist() == pytest.approx(expected)


def test_stand_score_normalises_cost_by_sum_of_weights():
    from loco.envs.gym_task import load_env_config

    spec = RewardSpec.from_config(load_env_config("stand")["reward"])
    w = spec.as_dict()
    assert w["stand_alive"] == 1.0 and w["stand_grf"] == 1.0
    assert w["stand_adduction"] == pytest.approx(512 / 681)
    assert w["stand_effort"] == pytest.approx(1 / 681)
    terms = spec.compute(stand_state())
    cost = sum(c * TERMS[n](stand_state()) for n, c in zip(
        ["stand_effort", "stand_height", "stand_pelvis_vel", "stand_pelvis_angvel",
         "stand_joint_angles", "stand_joint_change", "stand_pitch", "stand_roll",
         "stand_adduction"], [1, 8, 8, 8, 64, 64, 8, 8, 512]))
    expected = 1.0 + np.array([1.0, 0.0]) + cost / 681  # cost terms are negative values
    assert spec.scalar(terms)[:, 0] == pytest.approx(expected, rel=1e-5)


# ---- the spec -------------------------------------------------------------------------------
def test_spec_weights_order_and_scalar():
    spec = RewardSpec.from_config({"terms": {"alive": 0.1, "footstep": 10.0}})
    assert spec.names == ["alive", "footstep"]
    s = S(footstep_new=np.array([True]), step_duration=np.array([0.5]))
    t = spec.compute(s)
    assert t.shape == (1, 2) and t.tolist() == [[1.0, 0.5]]
    assert spec.scalar(t)[0, 0] == pytest.approx(0.1 + 5.0)


def test_spec_errors_name_the_problem():
    with pytest.raises(KeyError, match="nope"):
        RewardSpec.from_config({"terms": {"nope": 1.0}})
    with pytest.raises(ValueError, match="no terms"):
        RewardSpec.from_config({"terms": {}})
    with pytest.raises(KeyError, match="footstep"):
        RewardSpec.from_config({"terms": {"alive": 1.0}, "normalise": ["footstep"]})


def test_nonfinite_term_values_become_zero():
    spec = RewardSpec.from_config({"terms": {"velocity_deviation": 1.0}})
    t = spec.compute(S(v_body=a([np.nan, 0.0]), v_tgt=a([0.0, 0.0])))
    assert t.tolist() == [[0.0]]


def test_new_term_is_one_function():
    @term("test_only_constant")
    def _const(s):
        return np.full(s.n, 2.0)

    try:
        spec = RewardSpec.from_config({"terms": {"test_only_constant": 3.0}})
        assert spec.scalar(spec.compute(S(x=np.zeros(2))))[:, 0].tolist() == [6.0, 6.0]
        with pytest.raises(ValueError, match="twice"):
            term("test_only_constant")(_const)
    finally:
        TERMS.pop("test_only_constant")


def test_every_registered_term_has_a_test():
    import inspect
    import sys

    src = inspect.getsource(sys.modules[__name__])
    missing = [n for n in TERMS if f'"{n}"' not in src]
    assert not missing, f"terms without a test: {missing}"


# ---- AmputeeWalk (paper 002 Eq. 3.2-3.4) ----------------------------------------------------
def test_imitation_terms_sum_gaussian_kernels_over_joints():
    s = S(imit_q=a([0.0, 0.5]), imit_q_ref=a([0.0, 0.0]), imit_qd=a([1.0, 0.0]),
          imit_qd_ref=a([3.0, 0.0]), imit_alpha_pos=2.0, imit_alpha_vel=0.5)
    assert TERMS["imitation_pos"](s)[0] == pytest.approx(1.0 + np.exp(-2.0 * 0.25))
    assert TERMS["imitation_vel"](s)[0] == pytest.approx(np.exp(-0.5 * 4.0) + 1.0)


def test_distance_is_forward_displacement():
    assert TERMS["distance"](S(pelvis_dx=np.array([0.012, -0.003]))).tolist() == [0.012, -0.003]
