"""Paper 004's coordinated multi-policy actor and staged DDPG training."""

from __future__ import annotations

import pandas as pd
import pytest
import torch
from conftest import make_cfg, train_in_process
from tensordict import TensorDict
from torchrl.objectives import DDPGLoss

from loco.algos import ddpg_coord
from loco.loop.config import prepare_config
from loco.loop.run import Run
from loco.models.coordination import CoordinatedActor

STAGES = ("algo.stages=[{name: p0, kind: train_policy, policy: 0, frames: 200, random_frames: "
          "100}, {name: p1, kind: train_policy, policy: 1, frames: 200}, {name: agg, kind: "
          "aggregate, frames: 200}, {name: exp, kind: expand, copy_from: 0, frames: 200}, "
          "{name: ref, kind: refine, frames: 200}]")
FAST = ["+algo=ddpg_coord", "env=gym", "total_frames=1000", "frames_per_batch=100",
        "eval_every=200", "eval_episodes=1", "algo.milestone_episodes=2", "progress=false",
        "buffer.batch_size=32", "algo.policy_hidden=[16]", "algo.critic_hidden=[32]", STAGES]


def actor(k: int = 3) -> CoordinatedActor:
    torch.manual_seed(0)
    return CoordinatedActor([4, 2, 3], 5, torch.zeros(5), torch.ones(5), n_policies=k,
                            latent=4, observer_hidden=[8], policy_hidden=[8], coord_hidden=[8])


def groups(b: int = 6):
    return torch.randn(b, 4), torch.randn(b, 2), torch.randn(b, 3)


def transition_batch(b: int = 32) -> TensorDict:
    """Random transitions with the group keys of `actor()` and a 9-value observation."""
    a, g, c = groups(b)
    batch = TensorDict(a=a, b=g, c=c, observation=torch.cat([a, g, c], -1),
                       action=torch.rand(b, 5), batch_size=[b])
    batch["next"] = batch.select("a", "b", "c", "observation").clone()
    batch["next", "reward"] = torch.randn(b, 1)
    batch["next", "done"] = torch.zeros(b, 1, dtype=torch.bool)
    batch["next", "terminated"] = torch.zeros(b, 1, dtype=torch.bool)
    return batch


def test_action_is_softmax_weighted_mix_of_policies():
    net, g = actor(), groups()
    w = net.weights(*g)
    assert w.shape == (6, 5, 3)
    torch.testing.assert_close(w.sum(-1), torch.ones(6, 5))
    mix = sum(w[..., k] * net.units[k](*g) for k in range(3))
    torch.testing.assert_close(net(*g), mix)
    assert ((net(*g) >= 0) & (net(*g) <= 1)).all(), "muscle excitations stay in [0, 1]"
    net.active = 1
    torch.testing.assert_close(net(*g), net.units[1](*g))


def test_expanded_policy_starts_as_a_copy():
    net, g = actor(2), groups()
    new = net.add_unit(copy_from=0)
    assert new == 2 and net.weights(*g).shape == (6, 5, 3)
    assert torch.equal(net.units[2](*g), net.units[0](*g))
    assert net.units[2].policy is not net.units[0].policy


def test_widened_expansion_keeps_the_actor_output_and_the_other_weights():
    net, g = actor(2), groups()
    with torch.no_grad():  # make the two policies and the mixing differ
        for p in net.parameters():
            p.add_(0.3 * torch.randn_like(p))
    before, w_before = net(*g), net.weights(*g)
    net.add_unit(copy_from=1, widen=True)
    w = net.weights(*g)
    assert w.shape == (6, 5, 3)
    torch.testing.assert_close(net(*g), before, rtol=0, atol=1e-6)
    torch.testing.assert_close(w[..., 0], w_before[..., 0], rtol=0, atol=1e-6)
    torch.testing.assert_close(w[..., 1], w_before[..., 1] / 2, rtol=0, atol=1e-6)
    torch.testing.assert_close(w[..., 2], w_before[..., 1] / 2, rtol=0, atol=1e-6)
    widened = net(*g)
    net.add_unit(copy_from=0)  # the default rebuilds the coordinator: the output moves
    assert not torch.allclose(net(*g), widened, atol=1e-3)


def test_refine_stage_keeps_policies_frozen_bitwise():
    from tensordict.nn import TensorDictModule

    from loco.models.heads import q_critic

    net = actor(2)
    td_actor = TensorDictModule(net, in_keys=["a", "b", "c"], out_keys=["action"])
    critic = q_critic(9, 5, [16], "relu")
    critic.in_keys = ["observation", "action"]
    from omegaconf import OmegaConf

    params = ddpg_coord.trainable(net, OmegaConf.create({"kind": "refine"}))
    loss = DDPGLoss(td_actor, critic, delay_actor=True, delay_value=True)
    opt = torch.optim.Adam(params, 1e-2)
    before = {k: v.clone() for k, v in net.units.state_dict().items()}
    coord_before = {k: v.clone() for k, v in net.coordinator.state_dict().items()}
    batch = transition_batch()
    for _ in range(5):
        out = loss(batch.clone())
        opt.zero_grad()
        out["loss_actor"].backward()
        opt.step()
    for k, v in net.units.state_dict().items():
        assert torch.equal(v, before[k]), f"frozen {k} changed"
    assert any(not torch.equal(v, coord_before[k]) for k, v in net.coordinator.state_dict().items())


def test_stage_schedule_runs_end_to_end_and_resets_critic_and_buffer(tmp_run, monkeypatch):
    seen = []
    original = Run.track

    def spy(self, modules, optims, eval_policy, buffer=None):
        seen.append((id(modules["critic"]), id(buffer), len(buffer),
                     len(modules["actor"].module.units)))
        return original(self, modules, optims, eval_policy, buffer)

    monkeypatch.setattr(Run, "track", spy)
    run = train_in_process(make_cfg(*FAST), tmp_run)
    assert run.frames == 1000
    critics, buffers = [s[0] for s in seen], [s[1] for s in seen]
    assert len(set(critics[:3])) == 3, "each policy stage and aggregation get a new critic"
    assert critics[3] == critics[2] and critics[4] == critics[3], "expand/refine keep it"
    assert len(set(buffers[:3])) == 3 and buffers[4] == buffers[3] == buffers[2]
    assert all(n == 0 for _, _, n, _ in seen[:3]), "fresh buffers start empty"
    assert [s[3] for s in seen] == [2, 2, 2, 3, 3], "the pool grows by one at expand"
    ms = pd.read_csv(tmp_run / "milestones.csv")
    assert ms.milestone.tolist() == ["00_p0", "01_p1", "02_agg", "03_exp", "04_ref"]
    assert (tmp_run / "milestones" / "04_ref.npz").is_file()
    assert {"0", "1"} <= set(run.extra["best"]), "best state of each trained policy kept"


def test_resume_inside_a_stage(tmp_run, monkeypatch):
    original = Run.record

    def stop_at_700(self, batch, *args, **kwargs):
        out = original(self, batch, *args, **kwargs)
        if self.frames == 700:
            self.save()
            raise KeyboardInterrupt
        return out

    monkeypatch.setattr(Run, "record", stop_at_700)
    with pytest.raises(KeyboardInterrupt):
        train_in_process(make_cfg(*FAST), tmp_run)
    monkeypatch.setattr(Run, "record", original)
    run = train_in_process(prepare_config(make_cfg(*FAST, f"resume={tmp_run}")), tmp_run)
    assert run.frames == 1000
    assert len(run.modules["actor"].module.units) == 3
    assert pd.read_csv(tmp_run / "metrics.csv").frames.tolist() == list(range(100, 1001, 100))
    assert len(pd.read_csv(tmp_run / "milestones.csv")) == 5


def test_stage_frames_must_add_up():
    cfg = make_cfg(*FAST[:-1], "total_frames=900", STAGES)
    with pytest.raises(ValueError, match="add up to 1000"):
        ddpg_coord.check_stages(cfg)


def test_a_stage_can_set_its_own_learning_rates_and_discount(tmp_run, monkeypatch):
    rates = []
    original = Run.track

    def spy(self, modules, optims, eval_policy, buffer=None):
        rates.append((optims["actor"].param_groups[0]["lr"],
                      optims["critic"].param_groups[0]["lr"],
                      round(float(modules["loss"].value_estimator.gamma), 6)))
        return original(self, modules, optims, eval_policy, buffer)

    monkeypatch.setattr(Run, "track", spy)
    stages = STAGES.replace("kind: refine, frames: 200}",
                            "kind: refine, frames: 200, lr_actor: 1.0e-5, lr_critic: 2.0e-4, "
                            "gamma: 0.995}")
    cfg = make_cfg(*FAST[:-1], stages, "algo.lr_actor=1e-4", "algo.lr_critic=1e-3",
                   "algo.gamma=0.99", "total_frames=1000")
    train_in_process(cfg, tmp_run)
    assert rates == [(1e-4, 1e-3, 0.99)] * 4 + [(1e-5, 2e-4, 0.995)]


def test_an_unknown_expansion_coordinator_is_named():
    cfg = make_cfg(*FAST[:-1], STAGES.replace("copy_from: 0", "copy_from: 0, coordinator: keep"))
    with pytest.raises(ValueError, match="coordinator='keep'.*widen"):
        ddpg_coord.check_stages(cfg)


def test_open_loop_prior_starts_every_policy_at_the_excitation_and_keeps_gradients():
    net, g = actor(2), groups(64)
    target = torch.tensor([0.1, 0.9, 0.5, 0.3, 0.7])
    ddpg_coord.start_policies_at(net, target, "cpu")
    for unit in net.units:
        out = unit(*g)
        assert (out - target).abs().max() < 0.02  # whatever the observation
        out.sum().backward()
        hidden = [m for m in unit.policy.modules() if isinstance(m, torch.nn.Linear)][0]
        assert hidden.weight.grad.abs().sum() > 0  # the head's weights are small, not zero
    with pytest.raises(ValueError, match="shape"):
        net.units[0].start_at(torch.zeros(3))


def test_init_excitation_from_file_is_checked_against_the_body(tmp_path):
    import json

    from loco.envs.gym_task import load_env_config
    from loco.envs.mujoco_batch import make_loco_env

    env = make_loco_env(load_env_config("stand"), seed=0)
    names = list(env.task.body.muscles)
    good = tmp_path / "good.json"
    good.write_text(json.dumps({"muscles": names, "excitation": [0.25] * len(names)}))
    torch.testing.assert_close(ddpg_coord.initial_excitation(str(good), env),
                               torch.full((len(names),), 0.25))
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"muscles": names[::-1], "excitation": [0.25] * len(names)}))
    with pytest.raises(ValueError, match="not this body's"):
        ddpg_coord.initial_excitation(str(bad), env)
    with pytest.raises(ValueError, match="22 actuators"):
        ddpg_coord.initial_excitation([0.5, 0.5], env)
    with pytest.raises(FileNotFoundError, match="stand_open_loop"):
        ddpg_coord.initial_excitation(str(tmp_path / "none.json"), env)


def test_init_excitation_covers_motors_in_the_action_order():
    """A body with motors (the amputee's prosthetic knee and ankle) takes one value per
    action, muscles then motors, and the actor starts at them (a motor at 0: no torque)."""
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from loco.envs.gym_task import load_env_config
    from loco.envs.mujoco_batch import make_loco_env
    from loco.models.action_prior import start_gaussian_at
    from loco.models.heads import tanh_normal_actor

    env = make_loco_env({**load_env_config("walk"), "body": "transfemoral_amputee_et",
                         "parts": {"foot_l": "pros_foot_l"}}, seed=0)
    body = env.task.body
    values = [0.05] * len(body.muscles) + [0.0] * len(body.motors)
    got = ddpg_coord.initial_excitation(values, env)
    assert got.shape == (17,) == env.action_spec.shape[-1:]
    with pytest.raises(ValueError, match="17 actuators.*knee"):
        ddpg_coord.initial_excitation([0.05] * len(body.muscles), env)
    spec = env.action_spec_unbatched
    actor = tanh_normal_actor(env.observation_spec["observation"].shape[-1], spec, [16])
    start_gaussian_at(actor, got, spec.space.low, spec.space.high)
    td = env.reset()
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        act = actor(td)["action"]
    assert (act[:, :15] - 0.05).abs().max() < 0.03 and act[:, 15:].abs().max() < 0.05


def test_critic_warmup_update_leaves_the_actor_bitwise_and_trains_the_critic():
    from tensordict.nn import TensorDictModule

    from loco.models.heads import q_critic

    net = actor(2)
    net.active = 0
    td_actor = TensorDictModule(net, in_keys=["a", "b", "c"], out_keys=["action"])
    critic = q_critic(9, 5, [16], "relu")
    critic.in_keys = ["observation", "action"]
    loss = DDPGLoss(td_actor, critic, delay_actor=True, delay_value=True)
    optims = {"actor": torch.optim.Adam(net.units[0].parameters(), 1e-2),
              "critic": torch.optim.Adam(critic.parameters(), 1e-2)}
    batch = transition_batch()

    class _Run:
        frames = updates = 0

    snap = lambda m: {k: v.clone() for k, v in m.state_dict().items()}  # noqa: E731
    a0, c0 = snap(net), snap(critic)
    for _ in range(3):
        ddpg_coord.update(loss, batch.clone(), optims, _Run(), critic_only=True)
    assert all(torch.equal(v, a0[k]) for k, v in net.state_dict().items())
    assert any(not torch.equal(v, c0[k]) for k, v in critic.state_dict().items())
    ddpg_coord.update(loss, batch.clone(), optims, _Run(), critic_only=False)
    assert any(not torch.equal(v, a0[k]) for k, v in net.state_dict().items())


def test_a_finished_staged_run_continues_with_appended_stages(tmp_run):
    train_in_process(make_cfg(*FAST), tmp_run)
    more = STAGES[:-1] + ", {name: ref2, kind: refine, frames: 200}]"
    cfg = prepare_config(make_cfg(*FAST[:-1], "total_frames=1200", more, f"resume={tmp_run}"))
    run = train_in_process(cfg, tmp_run)
    assert run.frames == 1200
    ms = pd.read_csv(tmp_run / "milestones.csv")
    assert ms.milestone.tolist()[-2:] == ["04_ref", "05_ref2"]
    changed = STAGES.replace("frames: 200}]", "frames: 300}]")
    with pytest.raises(ValueError, match="algo.stages"):
        prepare_config(make_cfg(*FAST[:-1], "total_frames=1300", changed + "",
                                f"resume={tmp_run}"))


def test_resume_at_a_stage_boundary_moves_on_to_the_next_stage(tmp_run):
    """Stopped right after aggregation's end (its checkpoint: 2 policies, all-actor
    optimiser), the run continues into expand (3 policies) and refine."""
    cut = STAGES.split(", {name: exp")[0] + "]"
    train_in_process(make_cfg(*FAST[:-1], "total_frames=600", cut), tmp_run)
    cfg = prepare_config(make_cfg(*FAST, f"resume={tmp_run}"))
    run = train_in_process(cfg, tmp_run)
    assert run.frames == 1000 and len(run.modules["actor"].module.units) == 3
    ms = pd.read_csv(tmp_run / "milestones.csv")
    assert ms.milestone.tolist() == ["00_p0", "01_p1", "02_agg", "03_exp", "04_ref"]


def test_a_checkpoint_at_a_stage_end_before_its_milestone_redoes_the_milestone(tmp_run):
    """Killed between the stage's last periodic save and its milestone: the resumed run
    writes the milestone (once) and goes on, instead of skipping it."""
    from loco.loop.checkpoint import load_file, save_file

    cut = STAGES.split(", {name: exp")[0] + "]"
    args = [*FAST[:-1], "total_frames=600", cut]
    train_in_process(make_cfg(*args), tmp_run)
    last = tmp_run / "checkpoints" / "last.pt"
    payload = load_file(last)
    assert payload["extra"]["stages_done"] == 3
    payload["extra"]["stages_done"] = 2  # as if saved at frame 600 before 02_agg's milestone
    save_file(payload, last)
    ms = pd.read_csv(tmp_run / "milestones.csv")
    ms[ms.milestone != "02_agg"].to_csv(tmp_run / "milestones.csv", index=False)
    run = train_in_process(prepare_config(make_cfg(*args, f"resume={tmp_run}")), tmp_run)
    assert run.frames == 600 and run.extra["stages_done"] == 3
    assert pd.read_csv(tmp_run / "milestones.csv").milestone.tolist() == [
        "00_p0", "01_p1", "02_agg"]
    # resumed again with the milestone already there: nothing is redone or duplicated
    train_in_process(prepare_config(make_cfg(*args, f"resume={tmp_run}")), tmp_run)
    assert pd.read_csv(tmp_run / "milestones.csv").milestone.tolist() == [
        "00_p0", "01_p1", "02_agg"]


@pytest.mark.slow
def test_killed_before_a_milestone_then_resumed_with_a_changed_later_stage(tmp_run,
                                                                          monkeypatch):
    """A kill between aggregation's last save (frame 600) and its milestone; the resume
    changes the not-yet-started refine stage: the milestone is redone, the run finishes with
    the new refine, and `loco.evaluate` loads checkpoints written under either config."""
    from loco.evaluate import evaluate_run

    real = ddpg_coord.milestone_report

    def killed_at_agg(*args, **kwargs):
        if args[5] == "02_agg":
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(ddpg_coord, "milestone_report", killed_at_agg)
    with pytest.raises(KeyboardInterrupt):
        train_in_process(make_cfg(*FAST, "checkpoint_every=600"), tmp_run)
    monkeypatch.setattr(ddpg_coord, "milestone_report", real)
    changed = STAGES.replace("{name: ref, kind: refine, frames: 200",
                             "{name: ref, kind: refine, frames: 200, freeze_observers: true")
    assert changed != STAGES
    args = [*FAST[:-1], changed, "checkpoint_every=600", f"resume={tmp_run}"]
    run = train_in_process(prepare_config(make_cfg(*args)), tmp_run)
    assert run.frames == 1000
    assert pd.read_csv(tmp_run / "milestones.csv").milestone.tolist() == [
        "00_p0", "01_p1", "02_agg", "03_exp", "04_ref"]
    for checkpoint in ("best", "last"):
        assert evaluate_run(tmp_run, episodes=1, checkpoint=checkpoint)["eval_episodes"] == 1


def test_the_4s_schedule_is_one_config_of_valid_stages():
    """`+algo=ddpg_coord_td3` is the schedule of ddpg_coord_stand_td3_gamma.md (4.21 s)."""
    cfg = make_cfg("+algo=ddpg_coord_td3")
    stages = ddpg_coord.check_stages(cfg)
    assert cfg.env.name == "stand" and cfg.algo.twin_critics and cfg.buffer.n_steps == 5
    assert [st.kind for st in stages][-3:] == ["refine"] * 3 and stages[-1].gamma == 0.995
    assert ddpg_coord.n_units_at(cfg, len(stages) - 1) == 3


def test_a_stage_checkpoint_loads_as_that_stage_and_replays_its_evaluation(tmp_run, tmp_path):
    """`loco.evaluate.load_policy` of a checkpoint taken in a train_policy stage acts as
    that policy alone, as training's evaluations did (not the untrained mixture), one taken
    later as the mixture; and evaluating each checkpoint gives the return the run logged
    for it in eval.csv (the same modules, active policy and episodes)."""
    from loco.evaluate import evaluate_run, load_policy

    train_in_process(make_cfg(*FAST, "checkpoint_every=100", "checkpoint.snapshots=true",
                              "eval_every=100"), tmp_run)
    early = load_policy(tmp_run, "frames_000000100")
    net = early.modules["actor"].module
    assert net.active == 0
    obs = torch.randn(4, net._unit_args["group_dims"][0])
    assert torch.equal(net(obs), net.units[0](obs))
    late = load_policy(tmp_run, "frames_000001000")
    assert late.modules["actor"].module.active is None

    logged = pd.read_csv(tmp_run / "eval.csv").set_index("frames")["eval_return"]
    checked = 0
    for frames, expected in logged.items():
        if int(frames) % 200 == 0:  # a stage's last frame: its best policy is restored after
            continue
        got = evaluate_run(tmp_run, 1, f"frames_{int(frames):09d}", out=tmp_path / "e.csv")
        assert got["eval_return"] == pytest.approx(expected, rel=1e-5, abs=1e-4), frames
        checked += 1
    assert checked >= 5
