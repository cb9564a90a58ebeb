"""The batched TorchRL env, the tasks (Stand, Walk), L2M conventions, gymnasium ids, training."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest
import torch
from conftest import FAST, make_cfg, train_in_process
from torchrl.envs.utils import check_env_specs

import loco.envs  # noqa: F401  (registers the gymnasium ids)
from loco.envs import make_env
from loco.envs.gym_task import load_env_config
from loco.envs.l2m_state import L2MBody
from loco.envs.mujoco_batch import MujocoBatchEnv, build_task, make_loco_env
from loco.envs.tasks.walk import quat_to_rpy
from loco.envs.vtgt import VTgtField

TASK_DIMS = {"stand": 100, "walk": 339, "walk_planar": 339}


def env_cfg(name: str, n: int = 3, **kw) -> dict:
    return load_env_config(name, num_worlds=n, **kw)


@pytest.mark.parametrize("name", list(TASK_DIMS))
def test_check_env_specs_and_keys(name):
    env = make_loco_env(env_cfg(name), seed=0)
    check_env_specs(env)
    td = env.rollout(5, break_when_any_done=False)
    nxt = td["next"]
    assert nxt["observation"].shape == (3, 5, TASK_DIMS[name])
    groups = env.task.group_sizes
    flat = torch.cat([nxt["obs", g] for g in groups], -1)
    assert torch.equal(flat, nxt["observation"])
    w = env.reward_weights
    assert nxt["reward"].shape == (3, 5, 1)
    assert torch.allclose(nxt["reward"][..., 0], nxt["reward_terms"] @ w, atol=1e-5)
    assert nxt["reward_terms"].shape[-1] == len(env.reward_term_names)
    assert nxt["episode_reward_terms"].shape == nxt["reward_terms"].shape
    assert torch.allclose(nxt["episode_reward_terms"][:, -1], nxt["reward_terms"].sum(1),
                          atol=1e-4)
    assert nxt["step_count"][:, -1, 0].tolist() == [5, 5, 5]
    cfg = env.task_config
    assert cfg["reward_terms"] == env.reward_term_names
    assert torch.isfinite(nxt["observation"]).all()


def test_make_env_dispatch_and_training_config():
    cfg = make_cfg("env=stand")
    assert cfg.env.factory == "loco.envs.mujoco_batch:make_loco_env"
    env = make_env(cfg.env, seed=1)
    assert env.batch_size == torch.Size([1])


@pytest.mark.parametrize("name", ["stand", "walk"])
def test_one_pass_step_and_maybe_reset_equals_torchrl_generic_path(name):
    """The env's fused step + auto-reset gives, key for key, what TorchRL's generic
    step / step_mdp / masked `_reset` gives, across falls and episode ends."""
    from torchrl.envs import EnvBase

    cfg = env_cfg(name, 4, max_episode_steps=40, init_noise=0.05)
    fast, slow = make_loco_env(cfg, seed=3), make_loco_env(cfg, seed=3)
    gen = torch.Generator().manual_seed(0)
    td_f, td_s = fast.reset(), slow.reset()
    for env in (fast, slow):  # episodes end at different steps: partial resets
        env.task.t[:] = [0, 5, 11, 23]
    resets, partial = 0, 0
    for _ in range(125):
        a = torch.rand(4, fast.action_spec.shape[-1], generator=gen)
        td_f["action"], td_s["action"] = a, a.clone()
        out_f, td_f = fast.step_and_maybe_reset(td_f)
        out_s, td_s = EnvBase._step_and_maybe_reset(slow, td_s)
        torch.testing.assert_close(out_f.to_dict(), out_s.to_dict())
        # the root's last action is not reset (TorchRL zeroes it; the policy overwrites it)
        torch.testing.assert_close(td_f.exclude("action").to_dict(),
                                   td_s.exclude("action").to_dict())
        done = int(out_f["next", "done"].sum())
        resets += done
        partial += 0 < done < 4
    assert resets >= 8 and partial >= 8  # the cap alone ends an episode every 10 steps
    assert td_f["episode_reward"].abs().sum() > 0


def test_ou_policy_collector_keeps_the_plain_env_and_is_init_marks_first_steps():
    """OU exploration needs ``is_init``; the env provides it, so the collector wraps no
    InitTracker around the env (which would bypass the one-pass step)."""
    from tensordict.nn import TensorDictModule, TensorDictSequential
    from torchrl.collectors import Collector
    from torchrl.modules import OrnsteinUhlenbeckProcessModule

    fn = lambda: make_loco_env(env_cfg("stand", 2, max_episode_steps=20), seed=0)  # noqa: E731
    env = fn()
    actor = TensorDictModule(torch.nn.Linear(env.observation_spec["observation"].shape[-1],
                                             22), ["observation"], ["action"])
    policy = TensorDictSequential(actor, OrnsteinUhlenbeckProcessModule(env.action_spec))
    coll = Collector(fn, policy, frames_per_batch=100, total_frames=100,
                     auto_register_policy_transforms=True)
    assert type(coll.env) is MujocoBatchEnv
    batch = next(iter(coll))
    coll.shutdown()
    assert torch.equal(batch["is_init"], batch["step_count"] == 0)
    assert batch["is_init"].sum() >= 4  # 2 worlds x (start + at least one reset) in 50 steps


def test_partial_reset_only_touches_masked_worlds():
    env = make_loco_env(env_cfg("stand", 3), seed=0)
    td = env.reset()
    for _ in range(4):
        td["action"] = torch.full((3, 22), 0.3)
        td = env.step(td)["next"]
    q_before = env.sim.buf["qpos"].copy()
    td["_reset"] = torch.tensor([[False], [True], [False]])
    out = env.reset(td)
    q_after = env.sim.buf["qpos"]
    assert np.array_equal(q_after[[0, 2]], q_before[[0, 2]])
    assert not np.array_equal(q_after[1], q_before[1])
    assert out["step_count"][:, 0].tolist() == [4, 0, 4]
    assert env.task.t.tolist() == [4, 0, 4]


def test_instability_truncates_that_world_and_never_leaks_nan():
    base = MujocoBatchEnv(build_task(env_cfg("walk", 3)), seed=0)
    td = base.reset()
    base.sim.datas[1].qvel[:] = np.nan
    td["action"] = torch.full((3, 22), 0.1)
    nxt = base.step(td)["next"]
    assert nxt["info", "unstable"][:, 0].tolist() == [False, True, False]
    assert nxt["truncated"][:, 0].tolist() == [False, True, False]
    assert nxt["done"][1, 0] and not nxt["terminated"][1, 0]
    for key in ("observation", "reward", "reward_terms"):
        assert torch.isfinite(nxt[key]).all(), key
    assert nxt["reward_terms"][1].abs().sum() == 0
    assert base.unstable_count == 1
    td2, reset_td = base.step_and_maybe_reset(nxt.set("action", td["action"]))
    assert base.task.t[1] == 0 and base.unstable_count == 1


def test_physics_substeps_match_control_step():
    base = MujocoBatchEnv(build_task(env_cfg("stand", 1)), seed=0)
    assert base.sim.substeps == round(0.01 / base.sim.model.opt.timestep) == 2
    td = base.reset()
    t0 = base.sim.datas[0].time
    td["action"] = torch.zeros(1, 22)
    base.step(td)
    assert base.sim.datas[0].time - t0 == pytest.approx(0.01)


# ---- L2M conventions --------------------------------------------------------------------------
def _hand_buf(body, **q):
    m = body.model
    buf = {"qpos": np.zeros((1, m.nq)), "qvel": np.zeros((1, m.nv)), "act": np.zeros((1, m.na)),
           "actuator_force": np.zeros((1, m.nu)), "actuator_length": np.zeros((1, m.nu)),
           "actuator_velocity": np.zeros((1, m.nu)), "sensordata": np.zeros((1, m.nsensordata))}
    for name, (field, value) in q.items():
        j = m.joint(name)
        adr = j.qposadr[0] if field == "qpos" else j.dofadr[0]
        buf[field][0, adr] = value
    return buf


def test_l2m_body_state_signs_and_frames():
    task = build_task(env_cfg("walk", 1))
    body = task.body
    l2m = L2MBody(body)
    buf = _hand_buf(body, pelvis_ty=("qpos", 0.9), pelvis_tilt=("qpos", 0.1),
                    pelvis_list=("qpos", 0.05), pelvis_rotation=("qpos", np.pi / 2),
                    pelvis_tz=("qvel", -1.0), hip_flexion_r=("qpos", 0.3),
                    hip_adduction_r=("qpos", 0.1), knee_angle_r=("qpos", -0.5),
                    ankle_angle_r=("qpos", 0.2), hip_flexion_l=("qvel", 2.0))
    m = body.model
    adr_r = m.sensor_adr[m.sensor("grf_r").id]
    adr_l = m.sensor_adr[m.sensor("grf_l").id]
    w = l2m.weight
    buf["sensordata"][0, adr_r:adr_r + 3] = [0.0, 0.0, w]  # straight up: 1 BW
    buf["sensordata"][0, adr_l:adr_l + 3] = [0.0, 0.2 * w, 0.5 * w]  # pushed to the left
    q = l2m.compute(buf)
    p = q["pelvis"][0]
    assert p[:3] == pytest.approx([0.9, -0.1, 0.05])
    # facing left (yaw +90 deg) and moving left (OpenSim -z): forward velocity +1 in the
    # heading frame
    assert p[3:6] == pytest.approx([1.0, 0.0, 0.0], abs=1e-12)
    r, left = q["r_leg"][0], q["l_leg"][0]
    assert r[2] == pytest.approx(1.0) and left[2] == pytest.approx(0.5)
    # yaw 90 deg (facing world-left): a world-left force is forward in the heading frame;
    # osim-rl rotate_frame: forward = c*Fx - s*Fright = +0.2 (Fright = -0.2), lateral 0
    assert left[0] == pytest.approx(0.2) and left[1] == pytest.approx(0.0, abs=1e-12)
    assert r[3:7] == pytest.approx([-0.1, -0.3, -0.5, -0.2])  # abd, hip ext, knee ext, ankle
    assert left[7:11] == pytest.approx([0.0, -2.0, 0.0, 0.0])
    assert l2m.mass == pytest.approx(75.1646, abs=1e-3)
    assert q["r_leg"].shape == (1, 44)


def test_muscle_normalisation_is_one_at_optimal_length():
    body = build_task(env_cfg("walk", 1)).body
    l2m = L2MBody(body)
    buf = _hand_buf(body)
    buf["actuator_length"][0] = l2m.lt + l2m.l0  # optimal fibre length
    buf["actuator_force"][0] = -l2m.f0  # peak isometric force (MuJoCo: negative = pulling)
    q = l2m.compute(buf)
    muscles = q["r_leg"][0, 11:].reshape(11, 3)
    assert muscles[:, 0] == pytest.approx(np.ones(11))
    assert muscles[:, 1] == pytest.approx(np.ones(11))


def test_quat_to_rpy():
    half = np.pi / 8  # 45 deg about z
    q = np.array([[np.cos(half), 0, 0, np.sin(half)], [np.cos(half), np.sin(half), 0, 0]])
    assert quat_to_rpy(q)[0] == pytest.approx([0, 0, np.pi / 4])
    assert quat_to_rpy(q)[1] == pytest.approx([np.pi / 4, 0, 0])


# ---- target field -------------------------------------------------------------------------------
def test_target_field_difficulty_1_points_at_5_0():
    f = VTgtField(1, difficulty=1, sink_r=(5.0, 5.0), rng=np.random.default_rng(0))
    pose = np.zeros((1, 3))
    f.reset(np.array([0]), pose)
    assert f.p_sink[0] == pytest.approx([5.0, 0.0])
    v0 = f.at(np.array([[[0.0, 0.0]]]))[0, 0]
    assert v0[0] > 0.7 and abs(v0[1]) < 1e-9
    side = f.at(np.array([[[2.0, 1.0]]]))[0, 0]  # left of the path: points right, at the sink
    assert side[1] < 0 and side[0] > 0
    assert np.linalg.norm(f.at(np.array([[[5.0, 0.0]]]))[0, 0]) < 1e-9
    local = f.local(pose)
    assert local.shape == (1, 2, 11, 11)
    assert local[0, :, 5, 5] == pytest.approx(v0)
    turned = f.local(np.array([[0.0, 0.0, np.pi / 2]]))  # facing left: target is to the right
    assert turned[0, 1, 5, 5] == pytest.approx(-v0[0]) and abs(turned[0, 0, 5, 5]) < 1e-9


def test_target_field_difficulty_0_constant_and_new_target():
    f0 = VTgtField(2, difficulty=0)
    f0.reset(np.arange(2), np.zeros((2, 3)))
    assert f0.local(np.zeros((2, 3)))[:, 0] == pytest.approx(np.full((2, 11, 11), 1.4))
    f = VTgtField(1, difficulty=2, rng=np.random.default_rng(1))
    f.reset(np.array([0]), np.zeros((1, 3)))
    first = f.p_sink[0].copy()
    at_sink = np.array([[first[0], first[1], 0.0]])
    hits = [f.update(at_sink, 0.01)[0] for _ in range(401)]
    assert any(hits) and not np.allclose(f.p_sink[0], first)
    assert 5.0 <= np.linalg.norm(f.p_sink[0] - first) <= 7.0


def test_target_reach_m_counts_a_target_passed_within_it_and_draws_the_next():
    f = VTgtField(2, difficulty=1, sink_r=(5.0, 5.0), rng=np.random.default_rng(0), reach_m=1.0)
    f.reset(np.arange(2), np.zeros((2, 3)))
    near = np.array([[4.2, 0.5, 0.0], [3.8, 0.5, 0.0]])  # 0.94 m and 1.30 m from [5, 0]
    assert f.update(near, 0.01).tolist() == [True, False]  # one step within 1 m is enough
    assert f.reached(np.arange(2)).tolist() == [1, 0]
    assert f.p_sink[0] == pytest.approx([10.0, 0.0]) and f.p_sink[1] == pytest.approx([5, 0])
    stay = VTgtField(1, difficulty=1, sink_r=(5.0, 5.0), rng=np.random.default_rng(0))
    stay.reset(np.array([0]), np.zeros((1, 3)))
    assert not stay.update(near[:1], 0.01)[0]  # L2M2019's rule: within 0.3 m for 2-4 s
    with pytest.raises(ValueError, match="target_reach_m"):
        VTgtField(1, reach_m=0.0)


def test_evaluation_rows_count_the_targets_reached():
    from torchrl.envs.utils import RandomPolicy

    from loco.loop.evaluation import evaluate_episodes, summarise

    env = make_env(env_cfg("walk", 1, target_reach_m=8.0), seed=0)
    rows = evaluate_episodes(env, RandomPolicy(env.action_spec), episodes=2, max_steps=2)
    assert [r["targets"] for r in rows] == [1.0, 1.0]  # 5 m off: the first step reaches it,
    # the next (10 m off) is out of reach; each episode counts from its reset
    assert summarise(rows)["eval_targets"] == 1.0


def test_walk_footstep_accumulates_and_pays():
    task = build_task(env_cfg("walk", 2))
    base = MujocoBatchEnv(task, seed=0)
    base.reset()
    sim = base.sim
    dt = task.control_dt
    task.acc_t[:] = 0.37
    task.acc_e[:] = 0.2
    task.contact[:] = [[False, True], [True, True]]  # world 0: right foot in the air
    adr = task.body.model.sensor_adr[task.body.model.sensor("grf_r").id]
    sim.buf["sensordata"][:, adr + 2] = 0.5 * task.l2m.weight
    s = task.state(sim, np.zeros((2, 22)))
    assert s.footstep_new.tolist() == [True, False]
    assert s.step_duration == pytest.approx([0.37 + dt] * 2)
    terms = dict(zip(task.reward.names, task.reward.compute(s).T))
    assert terms["footstep"] == pytest.approx([0.37 + dt, 0.0], rel=1e-5)
    assert terms["effort_cost"][0] < -0.2 + 1e-6 and terms["effort_cost"][1] == 0
    task.commit(s)
    assert task.acc_t.tolist() == pytest.approx([0.0, 0.37 + dt])


def test_step_advance_pays_a_touchdown_its_forward_advance_only_while_upright():
    task = build_task(env_cfg("walk", 3, reward={"terms": {"step_advance": 1.0}}))
    base = MujocoBatchEnv(task, seed=0)
    base.reset()
    sim = base.sim
    step = task.piece("Stepping")
    feet = step._feet_xy(sim.buf["xpos"]).copy()
    assert step.touch_xy == pytest.approx(feet)  # the reset stance is the first touchdown
    step.touch_xy[:, 0] -= [0.3, 0.1]  # right foot: last touchdown 0.3 m behind, 0.1 m right
    task.contact[:] = [[False, True], [False, True], [True, True]]  # world 2: no touchdown
    adr = task.body.model.sensor_adr[task.body.model.sensor("grf_r").id]
    sim.buf["sensordata"][:, adr + 2] = 0.5 * task.l2m.weight
    task.height0[1] = 10.0  # world 1 is "fallen" (pelvis below 0.9 of its start height)
    s = task.state(sim, np.zeros((3, 22)))
    heading = s.v_tgt / np.linalg.norm(s.v_tgt, axis=1, keepdims=True)
    expected = heading[0] @ np.array([0.3, 0.1])
    assert task.reward.compute(s)[:, 0] == pytest.approx([expected, 0.0, 0.0], abs=1e-5)
    assert expected == pytest.approx(0.3, abs=0.05)  # difficulty 1: the target is ahead
    task.commit(s)
    assert step.touch_xy[:2, 0] == pytest.approx(feet[:2, 0])  # the new touchdowns
    assert step.touch_xy[2, 0] == pytest.approx(feet[2, 0] - [0.3, 0.1])  # no touchdown


def test_upright_progress_pays_metres_toward_the_target_while_upright():
    task = build_task(env_cfg("walk", 3, reward={"terms": {"upright_progress": 1.0}}))
    base = MujocoBatchEnv(task, seed=0)
    base.reset()
    base.sim.buf["qvel"][:, 0] = [1.0, -0.5, 1.0]  # pelvis_tx: forward, backward, forward
    task.height0[2] = 10.0  # world 2 is "fallen" (pelvis below 0.9 of its start height)
    s = task.state(base.sim, np.zeros((3, 22)))
    heading = s.v_tgt[:, 0] / np.linalg.norm(s.v_tgt, axis=1)  # difficulty 1: straight ahead
    dt = task.control_dt
    assert task.reward.compute(s)[:, 0] == pytest.approx(
        [1.0 * dt * heading[0], -0.5 * dt * heading[1], 0.0], abs=1e-6)


def test_imitation_speed_averages_forward_speed_from_the_reset_and_gates_falls():
    cfg = env_cfg("walk", 3, reward={"terms": {"imitation_speed": 1.0}},
                  imitation={"speed": 1.0, "speed_tau": 0.05, "alpha_speed": 2.0})
    task = build_task(cfg)
    base = MujocoBatchEnv(task, seed=0)
    base.reset()
    assert task.piece("SpeedTerm").avg == pytest.approx(0.0, abs=1e-6)  # a standing reset: 0 m/s
    base.sim.buf["qvel"][:, 0] = [1.0, -0.5, 1.0]  # pelvis_tx: forward, backward, forward
    task.height0[2] = 10.0  # world 2 is "fallen" (pelvis below 0.9 of its start height)
    s = task.state(base.sim, np.zeros((3, 22)))
    heading = s.v_tgt[:, 0] / np.linalg.norm(s.v_tgt, axis=1)  # difficulty 1: straight ahead
    k = task.control_dt / 0.05  # one control step of the exponential average
    avg = k * np.array([1.0, -0.5, 1.0]) * heading
    assert s.speed_raw == pytest.approx(avg, abs=1e-6)
    expected = np.exp(-2.0 * (np.array([avg[0], avg[1], 0.0]) - 1.0) ** 2)
    assert task.reward.compute(s)[:, 0] == pytest.approx(expected, abs=1e-5)
    task.commit(s)
    s2 = task.state(base.sim, np.zeros((3, 22)))
    assert s2.speed_raw == pytest.approx(avg + k * (np.array([1.0, -0.5, 1.0]) * heading - avg),
                                         abs=1e-6)
    task.commit(s2)
    task.reset(base.sim, np.array([1]))  # a partial reset restarts that world's average
    assert task.piece("SpeedTerm").avg[1] == pytest.approx(0.0, abs=1e-6)
    assert task.piece("SpeedTerm").avg[0] == pytest.approx(s2.speed_raw[0])
    with pytest.raises(ValueError, match="speed_tau"):
        build_task(env_cfg("walk", 1, reward={"terms": {"imitation_speed": 1.0}},
                           imitation={"speed_tau": 0.0}))


def test_walk_reference_init_starts_worlds_mid_gait_moving_forward():
    env = make_loco_env(env_cfg("walk", 8, reference_init=0.5, reference_init_speed=1.1,
                                reference_init_plant=False), seed=3)
    env.reset()
    task, q, v = env.task, env.sim.buf["qpos"], env.sim.buf["qvel"]
    rs, vx = task.ref_start, task.l2m.root_v[0]
    moving = ~np.isnan(task.start_phase)
    assert 0 < moving.sum() < 8  # about half the worlds
    pos, vel = (np.asarray(a) for a in rs.gait.at_phase(task.start_phase[moving]))
    np.testing.assert_allclose(q[moving][:, rs.q_adr], pos[:, rs.cols], atol=1e-12)
    np.testing.assert_allclose(v[moving][:, rs.v_adr], vel[:, rs.cols], atol=1e-12)
    np.testing.assert_allclose(v[moving, vx], 1.1)
    assert np.allclose(v[~moving], 0.0)  # the rest start from the standing keyframe
    with pytest.raises(ValueError, match="reference_init=1.5"):
        make_loco_env(env_cfg("walk", 1, reference_init=1.5), seed=0)


def test_mid_gait_start_plants_the_stance_foot():
    """The default mid-gait start moves the pelvis so that the lowest foot contact stands
    still (the joints' reference velocities then carry the body forward); with
    reference_init_plant=false the pelvis moves at reference_init_speed instead."""
    import mujoco

    for plant in (True, False):
        env = make_loco_env(env_cfg("walk", 6, reference_init=1.0, reference_init_speed=1.1,
                                    reference_init_plant=plant), seed=5)
        env.reset()
        rs, buf = env.task.ref_start, env.sim.buf
        d = mujoco.MjData(rs.model)
        speeds = []
        for w in range(6):
            d.qpos[:], d.qvel[:] = buf["qpos"][w], buf["qvel"][w]
            mujoco.mj_forward(rs.model, d)
            g = rs.feet[np.argmin(d.geom_xpos[rs.feet, 2] - rs.model.geom_rbound[rs.feet])]
            v6 = np.zeros(6)
            mujoco.mj_objectVelocity(rs.model, d, mujoco.mjtObj.mjOBJ_GEOM, int(g), v6, 0)
            speeds.append(np.linalg.norm(v6[3:]))
        vx = buf["qvel"][:, env.task.l2m.root_v[0]]
        if plant:
            assert max(speeds) < 1e-6
            assert 0.5 < vx.mean() < 2.0  # carried forward by the stance leg's rotation
        else:
            np.testing.assert_allclose(vx, 1.1)
            assert max(speeds) > 0.1  # the stance foot slides


def test_reference_init_vel_scale_starts_at_rest_or_slower():
    """reference_init_vel_scale scales a mid-gait start's velocities: 0 is the reference
    pose at rest (every qvel 0), 0.5 half the joint velocities of the same start, and a
    range draws a scale per start; a negative or reversed range is an error."""
    v = {}
    for s in (1.0, 0.5, 0.0):
        env = make_loco_env(env_cfg("walk", 5, reference_init=1.0,
                                    reference_init_vel_scale=s), seed=4)
        env.reset()
        v[s] = env.sim.buf["qvel"].copy()
        rs = env.task.ref_start
    np.testing.assert_allclose(v[0.0], 0.0, atol=1e-12)
    np.testing.assert_allclose(v[0.5][:, rs.v_adr], 0.5 * v[1.0][:, rs.v_adr], atol=1e-12)
    assert np.abs(v[1.0][:, rs.v_adr]).max() > 0.5
    env = make_loco_env(env_cfg("walk", 20, reference_init=1.0,
                                reference_init_vel_scale=[0.0, 1.0]), seed=4)
    env.reset()
    pos, vel = (np.asarray(a) for a in env.task.ref_start.gait.at_phase(env.task.start_phase))
    ratio = (env.sim.buf["qvel"][:, rs.v_adr] * vel[:, rs.cols]).sum(1) / (
        vel[:, rs.cols] ** 2).sum(1)
    assert 0.0 <= ratio.min() < 0.3 and 0.7 < ratio.max() <= 1.0
    for bad in (-0.1, [0.8, 0.2]):
        with pytest.raises(ValueError, match="reference_init_vel_scale"):
            make_loco_env(env_cfg("walk", 1, reference_init=1.0,
                                  reference_init_vel_scale=bad), seed=0)


def test_reference_init_pelvis_orients_the_pelvis_as_measured():
    """reference_init_pelvis puts the pelvis IMU at the measured roll/pitch/yaw of the start
    phase, turning at the measured rates, before the stance foot is planted; on the 3D body
    the pelvis then moves sideways at about the measured speeds (within 0.38 m/s in the
    source; a level pelvis is thrown sideways at up to 1.1 m/s). On the planar twin only the
    pitch can follow; at blend 0 the start stays the standing keyframe."""
    from loco.data.cycle import interp_phase

    lateral = {}
    for pelvis in (False, True):
        env = make_loco_env(env_cfg("walk", 40, reference_init=1.0,
                                    reference_init_pelvis=pelvis), seed=3)
        env.reset()
        rs, buf = env.task.ref_start, env.sim.buf
        lateral[pelvis] = np.abs(buf["qvel"][:, env.task.l2m.root_v[2]])
    ref, rates = (interp_phase(a, env.task.start_phase) for a in rs.pelvis)
    for w in range(40):
        q, v = buf["qpos"][w], buf["qvel"][w]
        np.testing.assert_allclose(rs.imu_rpy(q), ref[w], atol=1e-6)
        turned = (rs.imu_rpy(q + 1e-6 * v) - rs.imu_rpy(q)) / 1e-6  # hinge qpos == qvel
        np.testing.assert_allclose(turned, rates[w], atol=1e-3)
        np.testing.assert_allclose(rs.foot_velocity(q, v), 0.0, atol=1e-6)  # planted
    assert np.abs(ref).max() > 0.05 and np.abs(rates).max() > 0.3  # it moved
    assert lateral[False].max() > 0.9 and lateral[True].max() < 0.8
    assert np.sqrt((lateral[True] ** 2).mean()) < 0.6 * np.sqrt((lateral[False] ** 2).mean())
    planar = make_loco_env(env_cfg("walk_planar", 10, reference_init=1.0,
                                   reference_init_pelvis=True), seed=3)
    planar.reset()
    prs = planar.task.ref_start
    pitch = interp_phase(prs.pelvis[0], planar.task.start_phase)[:, 1]
    got = np.array([prs.imu_rpy(q) for q in planar.sim.buf["qpos"]])
    np.testing.assert_allclose(got[:, 1], pitch, atol=1e-6)
    np.testing.assert_allclose(got[:, [0, 2]], 0.0, atol=1e-9)
    still = make_loco_env(env_cfg("walk", 4, reference_init=1.0, reference_init_blend=0.0,
                                  reference_init_pelvis=True), seed=3)
    still.reset()
    stand = make_loco_env(env_cfg("walk", 4), seed=3)
    stand.reset()
    np.testing.assert_allclose(still.sim.buf["qpos"], stand.sim.buf["qpos"], atol=1e-9)
    np.testing.assert_allclose(still.sim.buf["qvel"], 0.0, atol=1e-12)
    with pytest.raises(ValueError, match="fewer than the gait cycle"):
        make_loco_env(env_cfg("walk", 1, reference_init=1.0, reference_init_pelvis=True,
                              imu_reference_array=[[0.0, 0.0, 0.0]] * 5), seed=0)


def test_reference_init_blend_goes_from_the_standing_pose_to_the_reference():
    """reference_init_blend b puts the joints b of the way from the standing keyframe to
    the reference pose with b times its velocities: 0 is the standing start (the clock at
    the drawn phase), 0.5 halfway; the feet stay on the ground (clearance kept)."""
    q, v, phases = {}, {}, {}
    for b in (1.0, 0.5, 0.0):
        env = make_loco_env(env_cfg("walk", 4, reference_init=1.0, observe_phase=True,
                                    reference_init_blend=b,
                                    reward={"terms": {"imitation_pos": 1.0}}), seed=6)
        env.reset()
        q[b], v[b] = env.sim.buf["qpos"].copy(), env.sim.buf["qvel"].copy()
        phases[b] = env.task.tracker.phase_at(np.zeros(4))
        rs = env.task.ref_start
    stand = make_loco_env(env_cfg("walk", 4), seed=6)
    stand.reset()
    q_stand = stand.sim.buf["qpos"]
    np.testing.assert_allclose(q[0.0], q_stand, atol=1e-9)  # the keyframe, at rest
    np.testing.assert_allclose(v[0.0], 0.0, atol=1e-12)
    np.testing.assert_allclose(phases[0.0], phases[1.0])  # the clock starts at the phase
    assert not np.allclose(phases[1.0], phases[1.0][0])
    a = rs.q_adr
    np.testing.assert_allclose(q[0.5][:, a], 0.5 * (q[1.0][:, a] + q_stand[:, a]), atol=1e-9)
    np.testing.assert_allclose(v[0.5][:, rs.v_adr], 0.5 * v[1.0][:, rs.v_adr], atol=1e-9)
    with pytest.raises(ValueError, match="reference_init_blend"):
        make_loco_env(env_cfg("walk", 1, reference_init=1.0, reference_init_blend=1.5), seed=0)


def test_imitation_onset_eases_the_target_from_the_start_pose_to_the_gait():
    """imitation.onset_s T: after a start at blend b the imitation target is
    q_start + w (q_ref - q_start), w = b + (1 - b) t / T up to 1, its velocity the exact
    time derivative of that target; w is observed (``onset``) and scales the
    imitation_speed reference; a reference-pose start (b = 1) tracks the gait at once."""
    terms = {"imitation_pos": 1.0, "imitation_speed": 1.0}
    env = make_loco_env(env_cfg("walk", 4, reference_init=1.0, observe_phase=True,
                                reference_init_blend=[0.0, 1.0], reward={"terms": terms},
                                imitation={"onset_s": 0.5}), seed=6)
    td = env.reset()
    task, tr, buf = env.task, env.task.tracker, env.sim.buf
    b = tr.start_blend.copy()
    assert b.min() < 0.9 and b.max() > 0.1  # drawn per world
    np.testing.assert_allclose(td["obs", "onset"][:, 0].numpy(), b, atol=1e-6)
    stand = make_loco_env(env_cfg("walk", 4), seed=6)
    stand.reset()
    np.testing.assert_allclose(tr.q_start, stand.sim.buf["qpos"][:, tr.q_adr], atol=1e-9)

    def target(t):
        steps = np.full(4, t)
        return tr.state(buf, steps), tr.gait.at_phase(tr.phase_at(steps))

    s0, _ = target(0)
    q0 = buf["qpos"][:, tr.q_adr]  # the start pose is b of the way to the reference
    np.testing.assert_allclose(s0["imit_q_ref"], q0, atol=1e-9)
    for t in (10, 30):
        s, (q_ref, _) = target(t)
        w = np.minimum(b + (1 - b) * t * 0.01 / 0.5, 1.0)
        np.testing.assert_allclose(s["onset_w"], w)
        want = tr.q_start + w[:, None] * (np.asarray(q_ref)[:, tr.cols] - tr.q_start)
        np.testing.assert_allclose(s["imit_q_ref"], want, atol=1e-9)
        ahead, behind = target(t + 1)[0]["imit_q_ref"], target(t - 1)[0]["imit_q_ref"]
        np.testing.assert_allclose(s["imit_qd_ref"], (ahead - behind) / 0.02, atol=0.05)
    s, (q_ref, qd_ref) = target(60)  # eased in: the gait itself
    np.testing.assert_allclose(s["imit_q_ref"], np.asarray(q_ref)[:, tr.cols], atol=1e-9)
    np.testing.assert_allclose(s["imit_qd_ref"], np.asarray(qd_ref)[:, tr.cols], atol=1e-9)
    state = task.state(env.sim, np.zeros((4, env.action_spec.shape[-1])))
    np.testing.assert_allclose(state.speed_ref, task.piece("SpeedTerm").ref * b, atol=1e-9)
    off = make_loco_env(env_cfg("walk", 4, reference_init=1.0, observe_phase=True,
                                reward={"terms": terms}), seed=6)
    assert "onset" not in off.task.group_sizes
    with pytest.raises(ValueError, match="onset_s"):
        make_loco_env(env_cfg("walk", 1, observe_phase=True, imitation={"onset_s": -1}),
                      seed=0)


def test_assist_adds_joint_springs_and_dampers_to_the_model():
    """env.assist (loco.envs.assist): scale * stiffness pulls the named joint back (passive
    force -k q), scale * damping resists its velocity; the lateral config loads through
    Hydra's `+env/assist=lateral`; an unknown joint or key, or a negative scale, is an error."""
    import mujoco

    assist = {"scale": 0.5, "stiffness": {"pelvis_list": 2000.0, "pelvis_tz": 100.0},
              "damping": {"pelvis_list": 40.0}}
    env = make_loco_env(env_cfg("walk", 1, assist=assist), seed=0)
    m = env.task.model
    d = mujoco.MjData(m)
    j, t = m.joint("pelvis_list"), m.joint("pelvis_tz")
    d.qpos[j.qposadr[0]], d.qvel[j.dofadr[0]], d.qpos[t.qposadr[0]] = 0.1, 2.0, -0.3
    mujoco.mj_forward(m, d)
    assert d.qfrc_passive[j.dofadr[0]] == pytest.approx(-1000.0 * 0.1 - 20.0 * 2.0)
    assert d.qfrc_passive[t.dofadr[0]] == pytest.approx(50.0 * 0.3)
    plain = make_loco_env(env_cfg("walk", 1), seed=0).task.model
    assert plain.jnt_stiffness.max() == 0.0  # the assist did not leak into other envs
    cfg = make_cfg("+algo=sac_vec", "env=walk", "+env/assist=lateral")
    assert cfg.env.assist.stiffness.pelvis_list > 0 and cfg.env.assist.scale == 1.0
    for bad, match in (({"stiffness": {"nope": 1.0}}, "no joint 'nope'"),
                       ({"stifness": {}}, "stifness"), ({"scale": -1.0}, "scale")):
        with pytest.raises((KeyError, ValueError), match=match):
            make_loco_env(env_cfg("walk", 1, assist=bad), seed=0)


def test_adaptive_assist_lowers_its_scale_as_episodes_get_long():
    """env.assist.adapt: each `window` finished episodes averaging `target_steps` or more
    lower the scale by `step` (the model's springs follow), shorter ones leave it; resets
    of worlds that have not stepped count nothing; it stops at 0."""
    assist = {"scale": 0.5, "stiffness": {"pelvis_list": 1000.0}, "damping": {"pelvis_list": 10.0},
              "adapt": {"target_steps": 4, "step": 0.2, "window": 2}}
    env = make_loco_env(env_cfg("walk", 2, assist=assist), seed=0)
    task = env.task
    j = task.model.joint("pelvis_list")
    a = task.assist
    assert task.model.jnt_stiffness[j.id] == pytest.approx(500.0)
    a.episodes_ended(np.array([3, 4]))  # mean 3.5 < 4
    assert a.scale == pytest.approx(0.5)
    a.episodes_ended(np.array([4]))  # 4 + 4 with the next one
    a.episodes_ended(np.array([4]))
    assert a.scale == pytest.approx(0.3)
    assert task.model.jnt_stiffness[j.id] == pytest.approx(300.0)
    assert task.model.dof_damping[j.dofadr[0]] == pytest.approx(3.0)
    env.reset()  # no world has stepped: nothing counted
    assert a.scale == pytest.approx(0.3) and a.pacer.pending == []
    task.t[:] = 6
    env.reset()  # both worlds end 6-step episodes: one window
    assert a.scale == pytest.approx(0.1)
    task.t[:] = 6
    env.reset()
    assert a.scale == 0.0 and task.model.jnt_stiffness[j.id] == 0.0
    assist["adapt"]["raise_below"] = 3  # now short episodes give the assist back
    env = make_loco_env(env_cfg("walk", 2, assist=assist), seed=0)
    a = env.task.assist
    a.episodes_ended(np.array([2, 2]))
    assert a.scale == pytest.approx(0.5)  # never above the start
    a.episodes_ended(np.array([5, 5, 2, 2]))  # one window down, one back up
    assert a.scale == pytest.approx(0.5)
    a.episodes_ended(np.array([5, 5, 3, 3]))  # down; 3 is neither >= 4 nor < 3
    assert a.scale == pytest.approx(0.3)
    from omegaconf import OmegaConf

    from loco.loop.run import eval_env_config

    cfg = make_cfg("+algo=sac_vec", "env=walk", "+env/assist=lateral",
                   "env.assist.adapt={target_steps:300}", "+eval_env.assist.scale=0.0")
    ev = eval_env_config(OmegaConf.to_container(cfg.env, resolve=True), cfg)
    assert ev["assist"]["scale"] == 0.0 and "adapt" not in ev["assist"]  # evaluations: fixed
    with pytest.raises(KeyError, match="adapt.target"):
        make_loco_env(env_cfg("walk", 1, assist={"adapt": {"target": 3}}), seed=0)


def test_adaptive_assist_by_forward_distance_counts_metres_not_steps():
    """env.assist.adapt.target_m: the window's mean is the episodes' forward pelvis
    displacement (Walk.episode_forward), so surviving without walking does not lower the
    assist; a task that does not measure it, or both targets, is refused."""
    assist = {"scale": 0.5, "stiffness": {"pelvis_list": 1000.0},
              "adapt": {"target_m": 0.5, "step": 0.2, "window": 2}}
    env = make_loco_env(env_cfg("walk", 2, assist=assist), seed=0)
    env.reset()
    task, a = env.task, env.task.assist
    idx = np.arange(2)
    assert task.episode_forward(env.sim, idx) == pytest.approx([0.0, 0.0])
    env.sim.buf["qpos"][0, task.l2m.root_q[0]] += 1.0  # world 0's pelvis 1 m forward
    assert task.episode_forward(env.sim, idx) == pytest.approx([1.0, 0.0])
    task.t[:] = 500  # long episodes that went nowhere would have passed target_steps
    a.episodes_ended(np.array([500, 500]), np.array([0.1, 0.2]))
    assert a.scale == pytest.approx(0.5)
    task.reset(env.sim, idx)  # mean of 1.0 and 0.0 m: 0.5, the target
    assert a.scale == pytest.approx(0.3)
    with pytest.raises(ValueError, match="forward distances"):
        a.episodes_ended(np.array([5]))
    with pytest.raises(KeyError, match="one of target_steps"):
        make_loco_env(env_cfg("walk", 1, assist={"adapt": {"target_steps": 3, "target_m": 1}}),
                      seed=0)
    with pytest.raises(ValueError, match="does not measure forward distance"):
        make_loco_env(env_cfg("stand", 1, assist=assist), seed=0)


def test_a_drawn_assist_gives_each_episode_its_own_springs():
    """env.assist.draw=[lo, hi]: each world's episode runs under scale * U(lo, hi), drawn at
    its reset; a world of the batch moves exactly as a one-world env at its fixed scale
    does; evaluations drop the draw; a bad range is refused."""
    assist = {"scale": 0.5, "stiffness": {"pelvis_list": 2000.0, "pelvis_tz": 3000.0},
              "damping": {"pelvis_list": 100.0}, "draw": [0.0, 1.0]}
    env = make_loco_env(env_cfg("walk", 3, assist=assist), seed=0)
    env.sim.step(np.zeros((3, env.task.model.nu)))  # no factors drawn yet: the plain scale
    env.reset()
    a = env.task.assist
    f = a.factor.copy()
    assert f.shape == (3,) and ((f >= 0) & (f <= 1)).all() and len(set(f)) == 3
    fixed = {k: v for k, v in assist.items() if k != "draw"}
    one = make_loco_env(env_cfg("walk", 1, assist={**fixed, "scale": 0.5 * f[2]}), seed=0)
    one.reset()
    nu = env.task.model.nu
    for t in range(30):
        ctrl = np.full((3, nu), 0.05 + 0.02 * (t % 3))
        env.sim.step(ctrl)
        one.sim.step(ctrl[2:])
    np.testing.assert_array_equal(env.sim.buf["qpos"][2], one.sim.buf["qpos"][0])
    assert not np.array_equal(env.sim.buf["qpos"][0], env.sim.buf["qpos"][2])
    env.task.t[:] = 30
    env.task.reset(env.sim, np.array([0]))  # a new episode in world 0 only: a new factor
    assert a.factor[0] != f[0] and (a.factor[1:] == f[1:]).all()
    a.set_scale(0.25)  # a schedule's change reaches each world's springs
    a.apply_world(2)
    j = env.task.model.joint("pelvis_list").id
    assert env.task.model.jnt_stiffness[j] == pytest.approx(0.25 * f[2] * 2000.0)
    from omegaconf import OmegaConf

    from loco.loop.run import eval_env_config

    cfg = make_cfg("+algo=sac_vec", "env=walk", "+env/assist=lateral", "env.assist.draw=[0,1]")
    ev = eval_env_config(OmegaConf.to_container(cfg.env, resolve=True), cfg)
    assert "draw" not in ev["assist"]
    with pytest.raises(ValueError, match="draw"):
        make_loco_env(env_cfg("walk", 1, assist={**fixed, "draw": [0.8, 0.2]}), seed=0)



def test_a_fading_assist_helps_only_at_the_start_of_each_episode():
    """env.assist.fade_s=T: a world's springs are scale * (1 - t / T) of the full assist t
    seconds into its episode, none from T on, full again after its reset; others keep
    theirs; a non-positive T is refused."""
    assist = {"scale": 0.5, "stiffness": {"pelvis_list": 2000.0}, "fade_s": 0.05}
    env = make_loco_env(env_cfg("walk", 2, assist=assist), seed=0)
    env.reset()
    task, a = env.task, env.task.assist
    j, nu = task.model.joint("pelvis_list").id, task.model.nu
    action = torch.full((2, nu), 0.05)
    seen = []
    for _ in range(7):  # control_dt 0.01: 0, 0.2, ... of the fade, then nothing
        env._advance(action)
        a.apply_world(1)
        seen.append(task.model.jnt_stiffness[j])
    np.testing.assert_allclose(seen, [1000.0, 800.0, 600.0, 400.0, 200.0, 0.0, 0.0], atol=1e-6)
    task.reset(env.sim, np.array([0]))  # world 0 starts over: full again, world 1 stays off
    a.fade_worlds(task.t * task.control_dt)
    a.apply_world(0)
    assert task.model.jnt_stiffness[j] == pytest.approx(1000.0)
    a.apply_world(1)
    assert task.model.jnt_stiffness[j] == 0.0
    with pytest.raises(ValueError, match="fade_s"):
        make_loco_env(env_cfg("walk", 1, assist={**assist, "fade_s": 0}), seed=0)


# a sac_vec run on Walk small enough to train and resume in a second or two
TINY_WALK_RUN = ["+algo=sac_vec", "env=walk", "progress=false", "frames_per_batch=100",
                 "collector.init_random_frames=100", "buffer.batch_size=8",
                 "algo.utd_ratio=0.05", "eval_every=0", "algo.actor.hidden=32",
                 "algo.critic.hidden=32", "env.num_worlds=2", "env.max_episode_steps=20"]


@pytest.mark.parametrize("schedule", ["assist", "blend"])
def test_a_resumed_run_continues_where_its_schedule_was(tmp_path, schedule):
    """A self-paced schedule's state (the training assist's scale, the start blend's lower
    bound) goes to metrics.csv and checkpoints; a resumed run's training env starts where it
    was (not at the configured start); evaluations keep a fixed assist."""
    from conftest import train_in_process

    from loco.loop.run import Run

    extra, column = {
        "assist": (["+env/assist=lateral",
                    "env.assist.adapt={target_steps:1,step:0.01,window:1}"], "assist_scale"),
        "blend": (["env.reference_init=1.0", "env.reference_init_blend=[0.0,1.0]",
                   "env.reference_init_blend_adapt={target_m:-100,step:0.01,window:1,"
                   "focus:1.0}"], "blend_lo")}[schedule]
    args = [*TINY_WALK_RUN, *extra]
    run = train_in_process(make_cfg(*args, "total_frames=300"), tmp_path)
    values = pd.read_csv(tmp_path / "metrics.csv")[column]
    assert values.iloc[0] < 1.0 and values.is_monotonic_decreasing
    name = {"assist": "assist", "blend": "start"}[schedule]
    saved = run.extra["curricula"][name]["value"]
    assert saved == pytest.approx(values.iloc[-1]) and saved < values.iloc[0]
    resumed = Run.open(make_cfg(*args, "total_frames=400", f"resume={tmp_path}"), tmp_path)
    try:
        task = resumed.env_fn()().task
        now = task.assist.scale if schedule == "assist" else task.ref_start.curriculum.lo
        assert now == pytest.approx(saved)
        if schedule == "blend":  # its band-episode count goes on, not from 0
            assert (task.ref_start.curriculum.episodes
                    == run.extra["curricula"]["start"]["episodes"] > 0)
        if schedule == "assist":
            assert resumed.env_fn(single_world=True)().task.assist.scale == 1.0
    finally:
        resumed.close()


def test_blend_curriculum_lowers_the_start_blend_as_the_band_walks():
    """reference_init_blend_adapt: starts draw their blend from [lo, hi], a fraction focus
    from the band [lo, lo + step]; lo drops by step only when rate of the band's last
    window episodes went target_m forward (other starts and non-reference starts not
    counted; one long walk does not carry a window), never below the range's floor, and
    rises below raise_below up to start; a resumed run's bound is kept; bad settings
    refused."""
    from loco.envs.curriculum import SelfPaced
    from loco.envs.tasks.start_curriculum import StartCurriculum

    cur = StartCurriculum(SelfPaced(value=0.6, floor=0.2, start=0.6, target=2.0, rate=0.5,
                                    window=4, step=0.1, raise_below=0.25), hi=1.0, focus=0.5)
    b = cur.draw(np.random.default_rng(0), 20000)
    assert b.min() >= 0.6 and b.max() <= 1.0
    band = (b <= 0.7).mean()  # half in the band, plus the whole range's share of it (1/4)
    assert band == pytest.approx(0.5 + 0.5 * 0.25, abs=0.02)
    cur.episodes_ended(np.array([0.65, 0.9, np.nan, 0.62]), np.array([2.5, 9.0, 9.0, 0.5]))
    assert cur.lo == 0.6 and cur.pacer.pending == [2.5, 0.5]  # the 0.9 and NaN starts not counted
    cur.episodes_ended(np.array([0.68, 0.7]), np.array([30.0, 0.5]))  # mean 8.4 m, 2 of 4
    assert cur.lo == pytest.approx(0.5) and cur.pacer.pending == []  # 2 of 4 reach 2 m: rate met
    cur.episodes_ended(np.full(4, 0.55), np.array([30.0, 30.0, 1.0, 1.0]))  # 1/2: lowered
    assert cur.lo == pytest.approx(0.4)
    cur.episodes_ended(np.full(4, 0.45), np.array([30.0, 1.0, 1.0, 1.0]))  # 1/4: stays
    assert cur.lo == pytest.approx(0.4)
    cur.episodes_ended(np.full(4, 0.45), np.array([1.0, 1.0, 1.0, 1.0]))  # 0/4: back up
    assert cur.lo == pytest.approx(0.5)
    cur.episodes_ended(np.full(4, 0.45), np.full(4, 9.0))  # below the band now: not counted
    assert cur.lo == pytest.approx(0.5) and cur.pacer.pending == []
    for _ in range(2):
        cur.episodes_ended(np.full(4, cur.lo), np.zeros(4))
    assert cur.lo == pytest.approx(0.6)  # raises stop at start
    for _ in range(6):
        cur.episodes_ended(np.full(4, cur.lo), np.full(4, 5.0))
    assert cur.lo == pytest.approx(0.2)  # the floor

    adapt = {"start": 0.5, "target_m": -100.0, "step": 0.25, "window": 2, "focus": 1.0}
    env = make_loco_env(env_cfg("walk", 4, reference_init=1.0, reference_init_blend=[0.0, 1.0],
                                reference_init_blend_adapt=adapt, max_episode_steps=3), seed=0)
    env.reset()
    task = env.task
    rs = task.ref_start
    assert ((task.start_blend >= 0.5) & (task.start_blend <= 0.75)).all()
    zero = torch.zeros(env.action_spec.shape)
    td = env.rollout(7, lambda td: td.set("action", zero), break_when_any_done=False)
    assert rs.curriculum.lo == pytest.approx(0.0) and rs.curriculum.episodes >= 4
    assert ((task.start_blend >= 0.0) & (task.start_blend <= 0.25)).all()
    assert td.shape == (4, 7)
    from omegaconf import OmegaConf

    from loco.loop.run import eval_env_config

    cfg = make_cfg("+algo=sac_vec", "env=walk", "env.reference_init=1.0",
                   "env.reference_init_blend=[0.0,1.0]",
                   "env.reference_init_blend_adapt={start:0.5,target_m:3.0}",
                   "+eval_env.reference_init=0.0")
    ev = eval_env_config(OmegaConf.to_container(cfg.env, resolve=True), cfg)
    assert "reference_init_blend_adapt" not in ev
    make_loco_env(ev, seed=0)  # an evaluation from standing builds without it
    from loco.envs import make_env

    resumed = make_env(env_cfg("walk", 1, reference_init=1.0, reference_init_blend=[0.0, 1.0],
                               reference_init_blend_adapt=adapt),
                       seed=0, curricula={"start": {"value": 0.3, "episodes": 7}})
    assert resumed.task.ref_start.curriculum.lo == pytest.approx(0.3)
    assert resumed.task.curricula["start"].episodes == 7
    for bad, match in (({"start": 0.5}, "target_m"), ({"target_m": 1.0, "stp": 0.1}, "stp"),
                       ({"target_m": 1.0, "start": 1.5}, "start"),
                       ({"target_m": 1.0, "step": 0.0}, "step"),
                       ({"target_m": 1.0, "rate": 0.3, "raise_below": 0.4}, "raise_below")):
        with pytest.raises((KeyError, ValueError), match=match):
            make_loco_env(env_cfg("walk", 1, reference_init=1.0, reference_init_blend=[0.0, 1.0],
                                  reference_init_blend_adapt=bad), seed=0)
    with pytest.raises(ValueError, match="reference_init > 0"):
        make_loco_env(env_cfg("walk", 1, reference_init_blend_adapt={"target_m": 1.0}), seed=0)


def test_walk_imitation_tracks_the_reference_from_the_start_phase():
    """Paper 002's imitation terms on Walk: a mid-gait start is on the reference (so its
    first step scores near the maximum of 6), a standing start is not."""
    terms = {"imitation_pos": 1.0, "imitation_vel": 1.0}
    scores = {}
    for p in (1.0, 0.0):
        env = make_loco_env(env_cfg("walk", 4, reference_init=p, observe_phase=True,
                                    reward={"terms": terms}), seed=2)
        td = env.reset()
        task = env.task
        start = task.tracker.phase_at(np.zeros(4))
        np.testing.assert_allclose(td["obs", "phase"].numpy(), np.stack(
            [np.sin(2 * np.pi * start), np.cos(2 * np.pi * start)], 1), atol=1e-6)
        if p:
            np.testing.assert_allclose(start, task.start_phase)
        td["action"] = torch.zeros(4, 22)
        scores[p] = env.step(td)["next", "reward_terms"][:, 0]
    assert scores[1.0].min() > 4.0 > 3.0 > scores[0.0].max()  # here 4.2-6.0 against 2.6


def test_imitation_max_error_ends_episodes_that_leave_the_reference():
    """DeepMimic-style early termination: a mid-gait start is on the reference (not ended);
    moving the tracked joints away by more than max_error (RMS) ends the episode."""
    imit = {"max_error": 0.3}
    env = make_loco_env(env_cfg("walk", 3, reference_init=1.0, imitation=imit,
                                reward={"terms": {"imitation_pos": 1.0}}), seed=4)
    env.reset()
    task = env.task
    s = task.state(env.sim, np.zeros((3, 22)))
    assert not task.terminated(s).any()
    s.imit_q = s.imit_q_ref + np.array([[0.29], [0.31], [-0.5]])  # RMS error per world
    np.testing.assert_array_equal(task.terminated(s), [False, True, True])
    with pytest.raises(ValueError, match="max_error=-1"):
        make_loco_env(env_cfg("walk", 1, imitation={"max_error": -1},
                              reward={"terms": {"imitation_pos": 1.0}}), seed=0)
    off = make_loco_env(env_cfg("walk", 3, reference_init=1.0,
                                reward={"terms": {"imitation_pos": 1.0}}), seed=4)
    off.reset()
    s = off.task.state(off.sim, np.zeros((3, 22)))
    s.imit_q = s.imit_q_ref + 1.0
    assert not off.task.terminated(s).any()  # max_error unset: falls only


def test_imitation_error_window_tolerates_a_timing_lag():
    """error_window: a pose that is the reference 0.08 s ahead of the clock is within
    max_error with a 0.1 s window (smallest error over nearby phases), not with 0.05 s;
    a window of half the period or more is refused."""
    ended = {}
    for w in (0.05, 0.1):
        imit = {"max_error": 0.02, "error_window": w}
        env = make_loco_env(env_cfg("walk", 4, reference_init=1.0, imitation=imit,
                                    reward={"terms": {"imitation_pos": 1.0}}), seed=4)
        env.reset()
        task, tr = env.task, env.task.tracker
        s = task.state(env.sim, np.zeros((4, 22)))
        ahead = tr.gait.at_phase((s.phase + 0.08 / tr.period) % 1.0)[0]
        s.imit_q = np.asarray(ahead)[:, tr.cols]
        assert np.sqrt(((s.imit_q - s.imit_q_ref) ** 2).mean(1)).min() > 0.02
        ended[w] = tr.deviated(s)
        np.testing.assert_allclose(tr.pose_error(s)[~ended[w]], 0.0, atol=1e-9)
    assert ended[0.05].all() and not ended[0.1].any()
    with pytest.raises(ValueError, match="error_window"):
        make_loco_env(env_cfg("walk", 1, imitation={"max_error": 0.3, "error_window": 5.0},
                              reward={"terms": {"imitation_pos": 1.0}}), seed=0)


def test_step_advance_does_not_pay_the_passive_fall():
    """Zero excitation collapses the body (about 1.1 s); the pelvis velocity bonus pays
    that fall, step_advance does not (experiments/results/walk_survival.md)."""
    terms = {"step_advance": 1.0, "pelvis_velocity_bonus": 1.0, "upright_progress": 1.0}
    env = make_loco_env(env_cfg("walk", 4, reward={"terms": terms}), seed=1)
    td, total, done = env.reset(), torch.zeros(4, 3), torch.zeros(4, dtype=torch.bool)
    for _ in range(300):
        td["action"] = torch.zeros(4, 22)
        nxt = env.step(td)["next"]
        total[~done] += nxt["reward_terms"][~done]
        done |= nxt["done"][:, 0]
        td = nxt
        if done.all():
            break
    assert done.all()
    assert total[:, 1].min() > 10 * total[:, 0].max() and total[:, 0].max() < 0.1
    assert total[:, 2].max() < 0.0  # upright_progress: the collapse goes backward (-0.5 m)


def test_imu_terms_read_a_reference_from_the_config():
    ref = np.tile([0.1, -0.05, 0.0], (1000, 1)).tolist()
    terms = {"alive": 0.1, "imu_roll": 1.0, "imu_pitch": 1.0, "imu_yaw": 1.0,
             "crossing_legs": 1.0}
    env = make_loco_env(env_cfg("walk", 2, imu_reference_array=ref,
                                reward={"terms": terms}), seed=0)
    td = env.reset()
    td["action"] = torch.zeros(2, 22)
    nxt = env.step(td)["next"]
    names = env.reward_term_names
    t = dict(zip(names, nxt["reward_terms"][0].tolist()))
    # standing upright, the pelvis IMU frame is the world frame: deviation = the reference
    assert t["imu_roll"] == pytest.approx(-0.1, abs=0.02)
    assert t["imu_pitch"] == pytest.approx(-0.05, abs=0.02)
    assert t["crossing_legs"] <= 0.0


def test_imu_reference_follows_the_gait_clock_when_imitating():
    """With a gait clock (imitation terms or the observed phase) the IMU terms read the
    measured cycle at each world's phase, so a mid-gait start compares its pelvis with the
    reference at its own start phase, not with the trace's first rows."""
    ref = 0.1 * np.sin(2 * np.pi * np.arange(110) / 110)
    arr = np.stack([ref, 0 * ref, 0 * ref], 1).tolist()
    terms = {"stand_alive": 1.0, "imitation_pos": 1.0, "imu_roll": 1.0}
    env = make_loco_env(env_cfg("walk", 6, imu_reference_array=arr, reference_init=1.0,
                                reference_init_blend=0.0, reward={"terms": terms}), seed=2)
    td = env.reset()
    td["action"] = torch.zeros(6, 22)
    nxt = env.step(td)["next"]
    roll = nxt["reward_terms"][:, env.reward_term_names.index("imu_roll")].numpy()
    phase = env.task.tracker.phase_at(np.ones(6))  # after one step, standing level
    assert np.ptp(phase) > 0.3
    np.testing.assert_allclose(roll, -np.abs(0.1 * np.sin(2 * np.pi * phase)), atol=0.01)


def test_stand_terms_on_walk_equal_the_stand_task_on_the_same_states():
    """The Stand score as dense shaping on Walk: same body and keyframe, same actions, so
    every stand_* term (joint change included) matches the Stand task's step by step."""
    stand = make_loco_env(env_cfg("stand", 2), seed=0)
    terms = dict(load_env_config("stand", num_worlds=2)["reward"]["terms"])
    walk = make_loco_env(env_cfg("walk", 2, reward={"terms": {"alive": 0.1, **terms}}), seed=0)
    names = walk.reward_term_names
    idx = [names.index(n) for n in stand.reward_term_names]
    ts, tw = stand.reset(), walk.reset()
    torch.manual_seed(0)
    for _ in range(5):
        a = torch.rand(2, 22)
        ts["action"], tw["action"] = a, a.clone()
        ns, nw = stand.step(ts)["next"], walk.step(tw)["next"]
        torch.testing.assert_close(nw["reward_terms"][:, idx], ns["reward_terms"])
        ts, tw = ns, nw
    change = stand.reward_term_names.index("stand_joint_change")
    assert ns["reward_terms"][:, change].abs().min() > 0, "the joints moved"


def test_walk_shaped_is_walk_imu_without_the_imu_terms():
    """The two conditions of paper 000's comparison differ in the Eq. 10 terms only."""
    shaped, imu = load_env_config("walk_shaped"), load_env_config("walk_imu")
    assert {k for k in imu["reward"]["terms"] if k not in shaped["reward"]["terms"]} == {
        "imu_roll", "imu_pitch", "imu_yaw"}
    assert all(imu["reward"]["terms"][k] == w for k, w in shaped["reward"]["terms"].items())
    drop = {"name", "reward", "imu_reference", "imu_reference_array"}
    assert {k: v for k, v in imu.items() if k not in drop} == {
        k: v for k, v in shaped.items() if k not in drop}
    env = make_loco_env(env_cfg("walk_shaped", 1), seed=0)
    assert len(env.reward_term_names) == 9


def test_obs_norm_standardises_with_fixed_task_statistics():
    """env.obs_norm: (obs - loc) / scale with statistics of the task alone (same for any
    world count or run seed, so workers and resumed runs agree); off: the raw L2M state."""
    from loco.envs.obs_norm import obs_norm_stats

    cfg = env_cfg("walk", 2, obs_exclude=["v_tgt"], obs_norm_steps=30)
    raw = make_loco_env(cfg, seed=3)
    norm = make_loco_env({**cfg, "obs_norm": True}, seed=3)
    other = make_loco_env({**cfg, "obs_norm": True, "num_worlds": 5}, seed=9)
    torch.testing.assert_close(other._obs_scale, norm._obs_scale, rtol=0, atol=0)
    loc, scale = obs_norm_stats({**cfg, "num_worlds": 7})
    assert scale.min() >= 1e-3 and scale.max() > 5, "muscle velocities have std >> 1"
    tr, tn = raw.reset(), norm.reset()
    for _ in range(3):
        a = torch.rand(2, 22)
        tr["action"], tn["action"] = a, a.clone()
        tr, tn = raw.step(tr)["next"], norm.step(tn)["next"]
        expect = (tr["observation"] - torch.as_tensor(loc)) / torch.as_tensor(scale)
        torch.testing.assert_close(tn["observation"], expect.float())
        torch.testing.assert_close(tn["obs", "pelvis"], tn["observation"][:, :9])
    torch.testing.assert_close(tn["reward_terms"], tr["reward_terms"])


def test_imu_terms_without_reference_give_a_clear_error(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "loco.data", None)
    monkeypatch.setitem(sys.modules, "loco.data.reference", None)
    with pytest.raises(ImportError, match="imu_reference_array"):
        build_task(env_cfg("walk", 1, reward={"terms": {"imu_roll": 1.0}}))


# ---- gymnasium ---------------------------------------------------------------------------------
@pytest.mark.parametrize("env_id, name", [("loco/Stand-v0", "stand"), ("loco/Walk-v0", "walk"),
                                          ("loco/WalkPlanar-v0", "walk_planar")])
def test_gymnasium_ids_share_the_task_code(env_id, name):
    env = gym.make(env_id)
    obs, _ = env.reset(seed=3)
    assert obs.shape == (TASK_DIMS[name],) and obs.dtype == np.float32
    batched = MujocoBatchEnv(build_task(env_cfg(name, 1)), seed=3)
    td = batched.reset()
    np.testing.assert_allclose(obs, td["observation"][0].numpy(), atol=1e-6)
    a = env.action_space.sample()
    obs2, r, term, trunc, info = env.step(a)
    td["action"] = torch.as_tensor(a)[None]
    nxt = batched.step(td)["next"]
    np.testing.assert_allclose(obs2, nxt["observation"][0].numpy(), atol=1e-5)
    assert r == pytest.approx(float(nxt["reward"][0, 0]), abs=1e-5)
    assert info["reward_terms"].shape == (len(batched.reward_term_names),)


def test_gymnasium_id_applies_obs_exclude_and_obs_norm_like_the_batched_env():
    kw = dict(obs_exclude=["v_tgt"], obs_norm=True, obs_norm_steps=20)
    env = gym.make("loco/Walk-v0", **kw)
    obs, _ = env.reset(seed=3)
    batched = MujocoBatchEnv(build_task(env_cfg("walk", 1, **kw)), seed=3)
    td = batched.reset()
    assert obs.shape == (97,)
    np.testing.assert_allclose(obs, td["observation"][0].numpy(), atol=1e-5)
    a = env.action_space.sample()
    obs2 = env.step(a)[0]
    td["action"] = torch.as_tensor(a)[None]
    np.testing.assert_allclose(obs2, batched.step(td)["next", "observation"][0].numpy(),
                               atol=1e-4)


def test_gymnasium_episode_length_and_fall():
    from loco.envs.body import BodySpecError
    from loco.envs.gym_task import LocoGymEnv

    env = LocoGymEnv("stand", max_episode_steps=7)
    env.reset(seed=0)
    flags = [env.step(np.zeros(22, np.float32))[2:4] for _ in range(7)]
    assert flags[-1] == (False, True) and all(f == (False, False) for f in flags[:-1])
    with pytest.raises(BodySpecError, match="env.fall_height=2.0"):  # fallen at the start
        LocoGymEnv("walk", fall_height=2.0)
    env = LocoGymEnv("walk")  # unexcited, the body collapses: terminated, not truncated
    env.reset(seed=0)
    flags = [env.step(np.zeros(22, np.float32))[2:4] for _ in range(300)]
    end = flags.index((True, False))
    assert 1 < end < 300 and all(f == (False, False) for f in flags[:end])


# ---- training end to end -----------------------------------------------------------------------
def test_sac_trains_on_stand_end_to_end(tmp_run):
    cfg = make_cfg("+algo=sac", "env=stand", "env.num_worlds=4", *FAST, "total_frames=400",
                   "frames_per_batch=200", "collector.init_random_frames=200",
                   "buffer.batch_size=64", "eval_every=400", "eval_episodes=1",
                   "env.max_episode_steps=50")
    train_in_process(cfg, tmp_run)
    metrics = pd.read_csv(tmp_run / "metrics.csv")
    assert metrics.frames.tolist() == [200, 400]
    assert metrics.updates.iloc[-1] > 0
    assert len(pd.read_csv(tmp_run / "eval.csv")) == 1
    # `loco.evaluate` plays one world per episode, as training does: the Stand score pays at
    # most 2 per step (alive + GRF); the 4 worlds summed paid ~4 per step
    from loco.evaluate import evaluate_run

    row = evaluate_run(tmp_run, episodes=2, checkpoint="last")
    assert 0 < row["eval_return"] <= 2.0 * row["eval_length"]


# ---- AmputeeWalk ------------------------------------------------------------------------------
def _inline_gait(value: float = 0.2) -> dict:
    names = ["hip_flexion_r", "knee_angle_r", "ankle_angle_r", "hip_flexion_l",
             "knee_angle_l", "ankle_angle_l"]
    return {"names": names, "positions": np.full((100, 6), value).tolist(),
            "velocities": np.zeros((100, 6)).tolist()}


@pytest.mark.parametrize("terrain", ["flat", "uneven"])
def test_amputee_walk_specs_controls_and_observation(terrain):
    cfg = env_cfg("amputee_walk", 2, terrain=terrain, gait_reference_array=_inline_gait())
    env = make_loco_env(cfg, seed=0)
    check_env_specs(env)
    spec = env.action_spec.space
    assert spec.low[0].tolist() == [0.0] * 15 + [-1.0] * 2
    assert spec.high[0].tolist() == [1.0] * 17
    td = env.reset()
    td["action"] = torch.cat([torch.zeros(2, 15), torch.tensor([[0.5, -0.5]] * 2)], 1)
    nxt = env.step(td)["next"]
    assert nxt["observation"].shape == (2, 88)
    groups = env.task.group_sizes
    assert groups == {"pelvis": 9, "grf": 6, "joint_pos": 8, "joint_vel": 8, "muscle": 45,
                      "actuators": 12}
    act = nxt["obs", "actuators"][0].reshape(2, 6)  # knee, ankle x (force, speed, ctrl, ...)
    assert act[:, 2].tolist() == [0.5, -0.5]
    assert act[:, 4] == pytest.approx(act[:, 0] * act[:, 1], rel=1e-5)


def test_amputee_imitation_reward_against_reference():
    # a constant reference at 0.2 rad: the term is sum_j exp(-10 (q_j - 0.2)^2) over 6 joints
    cfg = env_cfg("amputee_walk", 1, gait_reference_array=_inline_gait(0.2))
    base = MujocoBatchEnv(build_task(cfg), seed=0)
    td = base.reset()
    td["action"] = torch.zeros(1, 17)
    nxt = base.step(td)["next"]
    t = dict(zip(base.reward_term_names, nxt["reward_terms"][0].tolist()))
    m = base.sim.model
    q = np.array([base.sim.buf["qpos"][0, m.joint(j).qposadr[0]]
                  for j in _inline_gait()["names"]])
    assert t["imitation_pos"] == pytest.approx(np.exp(-10 * (q - 0.2) ** 2).sum(), rel=1e-5)
    assert 0 < t["imitation_pos"] < 6
    assert t["alive"] == 1.0 and abs(t["distance"]) < 0.01
    w = base.task.reward.as_dict()
    assert w == {"imitation_pos": 0.6, "imitation_vel": 0.6, "distance": 0.4, "alive": 0.4}


def test_amputee_gym_id():
    env = gym.make("loco/AmputeeWalk-v0", gait_reference_array=_inline_gait())
    obs, _ = env.reset(seed=0)
    assert obs.shape == (88,) and env.action_space.shape == (17,)


def test_references_from_loco_data_when_available():
    pytest.importorskip("loco.data.reference")
    walk = build_task(env_cfg("walk_imu", 1))
    imu = walk.piece("ImuTarget").ref
    assert imu.shape[1] == 3 and len(imu) > 100
    amp = build_task(env_cfg("amputee_walk", 1))
    assert amp.tracker.period == pytest.approx(len(amp.gait.positions) * 0.01)


# ---- BatchSim -------------------------------------------------------------------------------
def test_batch_sim_flags_nan_state_and_warning_counters_and_clips_controls():
    from loco.envs.sim import BatchSim

    body = build_task(env_cfg("stand", 1)).body
    sim = BatchSim(body.model, 3)
    sim.reset_worlds(np.arange(3), np.tile(body.model.key_qpos[0], (3, 1)))
    sim.step(np.full((3, 22), 5.0))
    assert np.all(sim.datas[0].ctrl == 1.0) and not sim.unstable.any()
    sim.datas[2].qvel[:] = np.inf  # MuJoCo warns (bad qvel) and resets that world itself
    sim.step(np.zeros((3, 22)))
    assert sim.unstable.tolist() == [False, False, True] and sim.unstable_count == 1
    sim._state[1, 0] = np.nan  # a NaN that reached the gathered state
    sim._check()
    assert sim.unstable.tolist() == [False, True, False] and sim.unstable_count == 2
    assert np.isfinite(sim._state).all() and np.isfinite(sim.buf["qpos"]).all()
    sim.buf["qvel"][0, 3] = 1e4  # finite but exploded, no MuJoCo warning
    sim._check()
    assert sim.unstable.tolist() == [True, False, False] and sim.unstable_count == 3
    with pytest.raises(ValueError, match="multiple"):
        BatchSim(body.model, 1, control_dt=0.0125)


def test_threaded_physics_steps_every_world_as_one_thread_does():
    """env.physics_threads=2 steps the worlds in two chunks at once: the same observations,
    rewards, resets and instability flags as one thread, bit for bit; a per-world assist,
    which edits the shared model per world, is refused naming the key."""
    one = make_loco_env(env_cfg("walk", 5), seed=3)
    two = make_loco_env(env_cfg("walk", 5, physics_threads=2), seed=3)
    assert two.sim._chunks == [(0, 2), (2, 5)]
    a, b = one.reset(), two.reset()
    gen = torch.Generator().manual_seed(0)
    done_seen = 0
    for t in range(120):
        act = torch.rand(5, one.action_spec.shape[-1], generator=gen)
        if t == 60:  # an exploding world in the second chunk
            for env in (one, two):
                env.sim.datas[4].qvel[:] = np.inf
        a.set("action", act)
        b.set("action", act.clone())
        (sa, a), (sb, b) = one.step_and_maybe_reset(a), two.step_and_maybe_reset(b)
        for key in ("observation", "reward", "done", ("info", "unstable")):
            assert torch.equal(sa["next", key], sb["next", key]), (t, key)
        done_seen += int(sa["next", "done"].sum())
    assert done_seen > 1 and one.unstable_count == two.unstable_count == 1
    import multiprocessing as mp

    child = mp.get_context("fork").Process(target=two.sim.step,
                                           args=(np.zeros((5, two.task.model.nu)),))
    child.start()  # a forked copy has no physics threads: it starts its own, no hang
    child.join(60)
    if child.is_alive():
        child.kill()
    assert child.exitcode == 0
    two.close()
    assert two.sim._pool is None
    assist = {"scale": 0.5, "stiffness": {"pelvis_list": 2000.0}, "draw": [0.0, 1.0]}
    with pytest.raises(ValueError, match="env.physics_threads=2 .* set env.physics_threads=1"):
        make_loco_env(env_cfg("walk", 2, assist=assist, physics_threads=2), seed=0)


def test_reference_init_phase_draws_the_start_phase_from_its_window():
    """reference_init_phase picks where a start's gait clock begins: a number fixes it, a
    window [lo, hi] draws from it and wraps past 1 (heel strike); a window longer than the
    cycle, or reversed, is an error naming the key."""
    env = make_loco_env(env_cfg("walk", 30, reference_init=1.0, reference_init_blend=0.0,
                                reference_init_phase=0.3), seed=2)
    env.reset()
    np.testing.assert_allclose(env.task.start_phase, 0.3, atol=1e-12)
    env = make_loco_env(env_cfg("walk", 60, reference_init=1.0,
                                reference_init_phase=[0.9, 1.1]), seed=2)
    env.reset()
    ph = env.task.start_phase
    assert ((ph >= 0.9) | (ph <= 0.1)).all() and (ph < 0.5).any() and (ph > 0.5).any()
    for bad in ([0.5, 0.2], [0.0, 1.5]):
        with pytest.raises(ValueError, match="reference_init_phase"):
            make_loco_env(env_cfg("walk", 1, reference_init=1.0,
                                  reference_init_phase=bad), seed=0)


def test_a_velocity_paced_start_curriculum_lowers_the_start_speed_not_the_pose():
    """reference_init_blend_adapt.paces=velocity: starts keep their pose blend (1: the
    reference pose) and draw their velocity scale from [lo, hi]; lo drops as the band's
    episodes go target_m, so the starts come to rest while the pose stays the reference's;
    an unknown `paces` is an error naming it."""
    adapt = {"start": 0.5, "target_m": -100.0, "step": 0.25, "window": 2, "focus": 1.0,
             "paces": "velocity"}
    kw = dict(reference_init=1.0, reference_init_vel_scale=[0.0, 1.0],
              reference_init_blend_adapt=adapt, max_episode_steps=3)
    env = make_loco_env(env_cfg("walk", 4, **kw), seed=0)
    full = make_loco_env(env_cfg("walk", 4, reference_init=1.0), seed=0)
    env.reset()
    full.reset()
    task, rs = env.task, env.task.ref_start
    np.testing.assert_allclose(task.start_blend, 1.0)
    np.testing.assert_allclose(task.start_phase, full.task.start_phase)  # the same starts
    assert ((task.start_paced >= 0.5) & (task.start_paced <= 0.75)).all()
    ratio = env.sim.buf["qvel"][:, rs.v_adr] / full.sim.buf["qvel"][:, rs.v_adr]
    moving = np.abs(full.sim.buf["qvel"][:, rs.v_adr]) > 1e-3
    for w in range(4):  # the reference velocities scaled by the drawn scale
        np.testing.assert_allclose(ratio[w][moving[w]], task.start_paced[w], rtol=1e-9)
    zero = torch.zeros(env.action_spec.shape)
    env.rollout(7, lambda td: td.set("action", zero), break_when_any_done=False)
    assert rs.curriculum.lo == pytest.approx(0.0) and rs.curriculum.episodes >= 4
    assert (task.start_paced <= 0.25).all()
    with pytest.raises(ValueError, match="paces=speed"):
        make_loco_env(env_cfg("walk", 1, **{**kw, "reference_init_blend_adapt": {
            **adapt, "paces": "speed"}}), seed=0)


def test_judge_at_counts_only_band_episodes_at_the_named_poses():
    """reference_init_blend_adapt.judge_at=[0, 0.3] with paces=velocity: starts still draw
    their blend over the whole range, but only those with a blend in [0, 0.3] carry their
    speed to the curriculum (the rest NaN: trained on, never judged); a bad range is an
    error naming the key."""
    adapt = {"start": 0.5, "target_m": 2.0, "step": 0.25, "window": 2, "focus": 1.0,
             "paces": "velocity", "judge_at": [0.0, 0.3]}
    kw = dict(reference_init=1.0, reference_init_vel_scale=[0.0, 1.0],
              reference_init_blend=[0.0, 1.0], reference_init_blend_adapt=adapt)
    env = make_loco_env(env_cfg("walk", 16, **kw), seed=1)
    env.reset()
    task = env.task
    judged = task.start_blend <= 0.3
    assert judged.any() and (~judged).any()  # both kinds drawn
    assert np.isnan(task.start_paced[~judged]).all()
    assert ((task.start_paced[judged] >= 0.5) & (task.start_paced[judged] <= 0.75)).all()
    with pytest.raises(ValueError, match="judge_at"):
        make_loco_env(env_cfg("walk", 1, **{**kw, "reference_init_blend_adapt": {
            **adapt, "judge_at": [0.4, 0.1]}}), seed=0)


def test_reference_init_vel_blend_false_keeps_the_gait_speed_at_the_standing_pose():
    """reference_init_vel_blend=false: a blend-0 start has the standing pose (as with the
    default) but the reference's joint velocities and pelvis speed, unscaled by the blend;
    with the default the same start is at rest."""
    kw = dict(reference_init=1.0, reference_init_blend=0.0, reference_init_phase=0.3)
    moving = make_loco_env(env_cfg("walk", 3, reference_init_vel_blend=False, **kw), seed=4)
    still = make_loco_env(env_cfg("walk", 3, **kw), seed=4)
    full = make_loco_env(env_cfg("walk", 3, reference_init=1.0, reference_init_phase=0.3),
                         seed=4)
    for e in (moving, still, full):
        e.reset()
    rs = moving.task.ref_start
    np.testing.assert_allclose(moving.sim.buf["qpos"][:, rs.q_adr],
                               still.sim.buf["qpos"][:, rs.q_adr], atol=1e-12)
    np.testing.assert_allclose(moving.sim.buf["qvel"][:, rs.v_adr],
                               full.sim.buf["qvel"][:, rs.v_adr], atol=1e-12)
    assert np.abs(full.sim.buf["qvel"][:, rs.v_adr]).max() > 0.1
    np.testing.assert_allclose(still.sim.buf["qvel"][:, rs.v_adr], 0.0, atol=1e-12)
    vx = rs.l2m.root_v[0]
    assert (moving.sim.buf["qvel"][:, vx] > 0.3).all()  # carried forward (stance foot planted)


def test_a_body_without_the_parts_the_walk_task_reads_names_the_key_and_the_choices():
    from loco.envs.body import BodySpecError

    cfg = env_cfg("walk", 1)
    cfg["parts"] = {**cfg["parts"], "head": "nohead"}
    with pytest.raises(BodySpecError, match=r"no site 'nohead' \(env.parts.head\); set "
                                            r"env.parts to names of its bodies \[.*'pelvis'"):
        build_task(cfg)


def test_heading_curriculum_widens_the_targets_heading_as_episodes_follow_them():
    """env.target_heading_adapt at difficulty 2: the first targets lie straight ahead (share
    0 of +-90 deg); each window of finished episodes that follow their target (mean cos of
    travel vs target direction >= target) widens the share by step, up to the whole range,
    and one that does not leaves it; the share resumes from a state dict, evaluations drop
    the key, and difficulty 1 (no headings to widen) is refused naming the key."""
    from loco.envs.curriculum import for_evaluation, paced_keys

    def env_with(target):
        adapt = {"start": 0.0, "target": target, "step": 0.5, "window": 2}
        return make_loco_env(env_cfg("walk", 8, difficulty=2, max_episode_steps=3,
                                     target_heading_adapt=adapt), seed=0)

    zero = lambda env: (lambda td: td.set("action", torch.zeros(env.action_spec.shape)))  # noqa: E731
    env = env_with(-2.0)  # every episode passes
    env.reset()
    field, cur = env.task.field, env.task.curricula["heading"]
    assert field.heading_scale == 0.0 and np.allclose(field.path_th, 0.0)
    env.rollout(7, zero(env), break_when_any_done=False)  # 16 ended episodes: 8 windows
    assert cur.scale == 1.0 and field.heading_scale == 1.0
    assert cur.metrics() == {"heading_scale": 1.0} and not np.allclose(field.path_th, 0.0)
    assert np.abs(field.path_th).max() <= np.pi / 2
    still = env_with(0.5)  # standing still: no step is judged, the mean cos is 0 < 0.5
    still.reset()
    still.rollout(7, zero(still), break_when_any_done=False)
    assert still.task.curricula["heading"].scale == 0.0
    assert np.allclose(still.task.field.path_th, 0.0)
    still.task.curricula["heading"].load_state_dict(cur.state_dict())
    assert still.task.field.heading_scale == 1.0
    cfg = env_cfg("walk", 2, difficulty=2, target_heading_adapt={"start": 0.0})
    assert paced_keys(cfg) == ["env.target_heading_adapt"]
    assert "target_heading_adapt" not in for_evaluation(cfg)
    with pytest.raises(ValueError, match="env.difficulty=2"):
        make_loco_env(env_cfg("walk", 1, target_heading_adapt={"start": 0.0}), seed=0)
