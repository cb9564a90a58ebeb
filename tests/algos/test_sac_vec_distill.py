"""Paper 000's distillation stage end to end on Walk: body-state teacher -> field-seeing
student (Eq. 17) -> RL fine-tuning, with the teacher's saved replay buffer."""

from __future__ import annotations

import pandas as pd
import pytest
from conftest import make_cfg, train_in_process

SMALL = ["progress=false", "frames_per_batch=100", "collector.init_random_frames=100",
         "buffer.batch_size=8", "algo.utd_ratio=0.05", "eval_every=0", "algo.actor.hidden=32",
         "algo.critic.hidden=32", "env.max_episode_steps=100"]


def test_teacher_student_distillation_then_finetuning(tmp_path):
    teacher_dir = tmp_path / "teacher"
    train_in_process(make_cfg("+algo=sac_vec", "env=walk", *SMALL, "total_frames=300",
                              "env.obs_exclude=[v_tgt]", "checkpoint.buffer=true"), teacher_dir)
    student_dir = tmp_path / "student"
    run = train_in_process(make_cfg("+algo=sac_vec_distill", *SMALL, "total_frames=200",
                                    f"algo.teacher={teacher_dir}", "algo.distill_updates=60",
                                    "algo.distill_batch=16"), student_dir)
    assert run.extra["distilled"] and run.frames == 200
    log = pd.read_csv(student_dir / "distill.csv")
    assert log["update"].tolist() == [0, 50, 59]
    assert log.loss_distill_policy.iloc[-1] < log.loss_distill_policy.iloc[0]
    first_layer = run.modules["actor"].module[0].module[0].inp[0].weight
    assert first_layer.shape[-1] == 339, "the student sees body state + target field"


def test_teacher_without_buffer_is_refused(tmp_path):
    from loco.algos.sac_vec_distill import load_teacher

    teacher_dir = tmp_path / "teacher"
    train_in_process(make_cfg("+algo=sac_vec", "env=walk", *SMALL, "total_frames=100",
                              "env.obs_exclude=[v_tgt]", "checkpoint.buffer=false"), teacher_dir)
    import torch

    with pytest.raises(ValueError, match="checkpoint.buffer=stop"):
        load_teacher(teacher_dir, torch.device("cpu"))


def test_obs_exclude_drops_groups_and_names_unknown_ones():
    from loco.envs import make_env

    env = make_env(make_cfg("+algo=sac_vec", "env=walk", "env.obs_exclude=[v_tgt]").env)
    assert env.observation_spec["observation"].shape[-1] == 97
    assert "v_tgt" not in env.observation_spec["obs"].keys()
    with pytest.raises(KeyError, match="nope"):
        make_env(make_cfg("+algo=sac_vec", "env=walk", "env.obs_exclude=[nope]").env)


def test_the_field_goes_where_the_student_observes_it():
    import torch

    from loco.algos.sac_vec_distill import field_slot
    from loco.objectives.distill import with_field

    teacher = {"pelvis": 9, "r_leg": 44, "l_leg": 44, "phase": 2}
    student = {"pelvis": 9, "r_leg": 44, "l_leg": 44, "v_tgt": 242, "phase": 2}
    assert field_slot(teacher, student) == (97, 242)
    assert field_slot({"a": 2}, {"a": 2, "v_tgt": 3}) == (2, 3)
    for bad in ({"pelvis": 9, "v_tgt": 242, "r_leg": 44, "l_leg": 44, "phase": 2, "x": 1},
                {"pelvis": 9, "r_leg": 44, "l_leg": 40, "v_tgt": 242, "phase": 2},
                dict(teacher)):
        with pytest.raises(ValueError, match="target field added in one place"):
            field_slot(teacher, bad)
    obs, v = torch.tensor([[1.0, 2.0, 3.0]]), torch.tensor([[9.0, 8.0]])
    assert with_field(obs, v, 2).tolist() == [[1.0, 2.0, 9.0, 8.0, 3.0]]
    assert with_field(obs, v).tolist() == [[1.0, 2.0, 3.0, 9.0, 8.0]]


def test_a_teacher_without_a_buffer_is_distilled_on_its_own_rollouts(tmp_path):
    """A teacher with a gait clock and no saved buffer (as a registered agent): its states
    come from `algo.teacher_frames` of its rollouts; the student's field sits before the
    clock, as its env observes them."""
    teacher_dir = tmp_path / "teacher"
    train_in_process(make_cfg("+algo=sac_vec", "env=walk", *SMALL, "total_frames=100",
                              "env.obs_exclude=[v_tgt]", "env.observe_phase=true",
                              "checkpoint.buffer=false"), teacher_dir)
    student_dir = tmp_path / "student"
    run = train_in_process(make_cfg("+algo=sac_vec_distill", *SMALL, "total_frames=100",
                                    "env.observe_phase=true", f"algo.teacher={teacher_dir}",
                                    "algo.teacher_frames=120", "algo.distill_updates=20",
                                    "algo.distill_batch=16"), student_dir)
    assert run.extra["distilled"]
    log = pd.read_csv(student_dir / "distill.csv")
    assert log["update"].tolist() == [0, 19]
    assert log.loss_distill_policy.iloc[-1] < log.loss_distill_policy.iloc[0]
    first_layer = run.modules["actor"].module[0].module[0].inp[0].weight
    assert first_layer.shape[-1] == 341, "body state + target field + the clock"


def test_dagger_rounds_label_the_states_the_student_visits(tmp_path, monkeypatch):
    """After Eq. 17, each DAgger round rolls the trained student out (its real observation,
    the field's columns dropped from the states it keeps: the teacher's view) and the next
    updates train on a teacher batch plus a batch of the states it visited."""
    import torch

    from loco.algos import sac_vec_distill as sd
    from loco.envs import make_env
    from loco.loop.env_info import env_info
    from loco.objectives.distill import DistillationLoss

    teacher_dir = tmp_path / "teacher"
    train_in_process(make_cfg("+algo=sac_vec", "env=walk", *SMALL, "total_frames=100",
                              "env.obs_exclude=[v_tgt]", "checkpoint.buffer=false"), teacher_dir)
    batches, visits = [], []
    forward, rollout = DistillationLoss.forward, sd.student_states

    def record_batch(self, batch):
        batches.append(batch["observation"].clone())
        return forward(self, batch)

    def record_visit(cfg, actor, *args, **kwargs):
        obs, steps = rollout(cfg, actor, *args, **kwargs)
        visits.append((actor, obs.clone(), steps))
        return obs, steps

    monkeypatch.setattr(DistillationLoss, "forward", record_batch)
    monkeypatch.setattr(sd, "student_states", record_visit)
    args = ("+algo=sac_vec_distill", *SMALL, "total_frames=100", f"algo.teacher={teacher_dir}",
            "algo.teacher_frames=60", "algo.distill_updates=10", "algo.distill_batch=8",
            "algo.dagger_rounds=2", "algo.dagger_frames=40", "algo.dagger_updates=51")
    run = train_in_process(make_cfg(*args), tmp_path / "student")
    log = pd.read_csv(tmp_path / "student" / "distill.csv")
    assert log["update"].tolist() == [0, 9, 10, 60, 61, 111]
    assert log["round"].tolist() == [0, 0, 1, 1, 2, 2]
    assert [len(b) for b in batches] == [8] * 10 + [16] * 102

    env = make_env(make_cfg(*args).env)
    groups = env_info(env)["obs_groups"]
    env.close()
    teacher_cols = sum(groups.values()) - groups["v_tgt"]
    assert len(visits) == 2
    for actor, obs, steps in visits:
        assert actor is run.modules["actor"], "the student acts, as it is being trained"
        assert {p.data_ptr() for p in actor.parameters()} == {
            p.data_ptr() for p in run.modules["loss"].actor_network_params.values(True, True)}
        assert obs.shape == (40, teacher_cols) and torch.isfinite(obs).all()
        assert 0 < steps <= 40
    seen = torch.cat([v[1] for v in visits])
    for b in (batches[10], batches[-1]):  # the second half: rows the student visited
        assert all((row == seen).all(-1).any() for row in b[8:])
    assert not all((row == seen).all(-1).any() for row in batches[0])


def test_dagger_episode_length_counts_only_the_episodes_that_ended():
    import torch
    from tensordict import TensorDict

    from loco.algos.sac_vec_distill import _ended_length

    done = torch.tensor([[0, 1, 0, 0, 1, 0], [0, 0, 0, 0, 0, 0]], dtype=torch.bool)
    td = TensorDict({"next": {"done": done.unsqueeze(-1)}}, batch_size=[2, 6])
    assert _ended_length(td, 6) == (2 + 3) / 2
    assert _ended_length(td[1], 6) == 6.0
