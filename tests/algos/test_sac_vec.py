"""Vector-reward SAC: equivalence with SACLoss, n-step targets, value rescaling, heads
learning their analytic values."""

from __future__ import annotations

import copy
import math

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded
from torchrl.objectives import SACLoss, SoftUpdate, ValueEstimators

from loco.models.heads import q_critic, tanh_normal_actor
from loco.objectives.nstep import segment_nstep_targets
from loco.objectives.sac_vec import VectorSACLoss
from loco.objectives.value_rescale import value_transform

SPEC = Bounded(-1.0, 1.0, shape=(2,))


def transitions(n: int, obs_dim: int = 3, terms: int = 1, seed: int = 0) -> TensorDict:
    g = torch.Generator().manual_seed(seed)
    term = torch.zeros(n, 1, dtype=torch.bool)
    term[::5] = True
    return TensorDict(
        observation=torch.randn(n, obs_dim, generator=g),
        action=torch.rand(n, 2, generator=g) * 1.8 - 0.9,
        next=TensorDict(
            observation=torch.randn(n, obs_dim, generator=g),
            reward=torch.randn(n, terms, generator=g),
            reward_terms=torch.randn(n, terms, generator=g),
            terminated=term, done=term.clone(), batch_size=[n],
        ),
        batch_size=[n],
    )


def nets(heads: int = 1, seed: int = 0):
    torch.manual_seed(seed)
    return tanh_normal_actor(3, SPEC, [16]), q_critic(3, 2, [16], out_features=heads)


def sacloss_pair(alpha_init: float) -> tuple[SACLoss, VectorSACLoss]:
    """TorchRL's SACLoss and a one-term VectorSACLoss on equal networks; the constructors
    draw random numbers, so both start from the same generator state."""
    actor, critic = nets()
    torch.manual_seed(3)
    ref = SACLoss(copy.deepcopy(actor), copy.deepcopy(critic), loss_function="l2",
                  alpha_init=alpha_init, action_spec=SPEC)
    ref.make_value_estimator(ValueEstimators.TD0, gamma=0.9)
    torch.manual_seed(3)
    ours = VectorSACLoss(actor, critic, term_names=["r"], weights=[1.0], entropy_head=False,
                         gamma=0.9, reward_key="reward", loss_function="l2",
                         alpha_init=alpha_init, action_spec=SPEC)
    return ref, ours


def test_one_term_equals_torchrl_sacloss():
    ref, ours = sacloss_pair(0.7)
    td = transitions(32)
    torch.manual_seed(11)
    a = ref(td.clone())
    torch.manual_seed(11)
    b = ours(td.clone())
    for key in ("loss_actor", "loss_qvalue", "loss_alpha"):
        torch.testing.assert_close(a[key], b[key])


def test_one_term_gradients_equal_torchrl_sacloss_and_alpha_loss_stays_off_the_actor():
    """The summed loss (what the recipe backpropagates) gives SACLoss's gradients; the
    temperature's loss alone gives the actor none (an attached log-prob made -log(alpha)
    * log pi an entropy bonus of weight ~5)."""
    ref, ours = sacloss_pair(0.01)
    td = transitions(32)
    grads = []
    for loss in (ref, ours):
        torch.manual_seed(11)
        out = loss(td.clone())
        actor_params = list(loss.actor_network_params.flatten_keys().values())
        from_alpha = torch.autograd.grad(out["loss_alpha"], actor_params, allow_unused=True,
                                         retain_graph=True)
        assert all(g is None or not g.any() for g in from_alpha), type(loss).__name__
        params = [*actor_params, loss.log_alpha,
                  *loss.qvalue_network_params.flatten_keys().values()]
        total = out["loss_actor"] + out["loss_qvalue"] + out["loss_alpha"]
        grads.append(torch.autograd.grad(total, params, allow_unused=True))
    for g_ref, g_ours in zip(*grads):
        if g_ref is None:
            assert g_ours is None or not g_ours.any()
        else:
            torch.testing.assert_close(g_ref, g_ours)


def test_nstep_target_on_hand_made_segment():
    # one segment of 4 valid steps + 1 padding; 2 heads; gamma 0.5, n = 2
    r = torch.tensor([[1.0, 2, 3, 4, 99]]).unsqueeze(-1).repeat(1, 1, 2)
    r[..., 1] *= -1
    v = torch.tensor([[10.0, 20, 30, 40, 99]]).unsqueeze(-1).repeat(1, 1, 2)
    term = torch.tensor([[False, False, False, True, False]])
    mask = torch.tensor([[True, True, True, True, False]])
    g = segment_nstep_targets(r, v, term, mask, gamma=0.5, n_steps=2)
    expected0 = torch.tensor([1 + 0.5 * 2 + 0.25 * 20, 2 + 0.5 * 3 + 0.25 * 30,
                              3 + 0.5 * 4 + 0.25 * 40 * 0, 4 + 0.5 * 40 * 0, 0])
    torch.testing.assert_close(g[0, :, 0], expected0)
    expected1 = torch.tensor([-1 - 0.5 * 2 + 0.25 * 20, -2 - 0.5 * 3 + 0.25 * 30,
                              -3 - 0.5 * 4, -4.0, 0])
    torch.testing.assert_close(g[0, :, 1], expected1)
    # n = 1 is the ordinary one-step target; bonus is ignored at k = 0
    g1 = segment_nstep_targets(r, v, term, mask, 0.5, 1, bonus=torch.full_like(r, 7.0))
    torch.testing.assert_close(g1[0, :4, 0], torch.tensor([1 + 5.0, 2 + 10, 3 + 15, 4.0]))


def test_nstep_entropy_bonus_ignores_saturated_stored_actions():
    """The intermediate steps' entropy bonus comes from fresh samples at their states, so a
    stored action at the box edge (a muscle at exactly 0 or 1) cannot blow up the target."""
    actor, critic = nets(heads=2)
    loss = VectorSACLoss(actor, critic, term_names=["a"], weights=[1.0], gamma=0.9,
                         n_steps=3, alpha_init=0.5, action_spec=SPEC)
    seg = transitions(4 * 6).reshape(4, 6)
    mask = torch.ones(4, 6, dtype=torch.bool)
    edge = seg.clone()
    edge["action"] = torch.sign(edge["action"]).clamp_min(0) * 2 - 1  # exactly -1 or +1
    torch.manual_seed(7)
    inside = loss._targets(seg.reshape(-1), mask)
    torch.manual_seed(7)
    at_edge = loss._targets(edge.reshape(-1), mask)
    assert torch.isfinite(at_edge).all()
    torch.testing.assert_close(at_edge, inside)



def test_nstep_update_runs_the_actor_twice_and_its_sample_feeds_the_bonus():
    """One update samples the actor at the next states and once at the segment states: that
    sample serves the actor loss and, detached, the intermediate steps' entropy bonus."""
    actor, critic = nets(heads=2)
    loss = VectorSACLoss(actor, critic, term_names=["a"], weights=[1.0], gamma=0.9,
                         n_steps=3, alpha_init=0.5, action_spec=SPEC)
    seg = transitions(4 * 6).reshape(4, 6)
    calls = []
    first = next(m for m in actor.modules() if isinstance(m, torch.nn.Linear))
    handle = first.register_forward_hook(lambda *_: calls.append(1))
    loss(seg.clone())
    handle.remove()
    assert len(calls) == 2
    flat, mask = seg.reshape(-1), torch.ones(4, 6, dtype=torch.bool)
    boot = loss._bootstrap(flat)
    logp = torch.full((24,), -3.0)
    t1 = loss._targets(flat, mask, boot, logp)
    t2 = loss._targets(flat, mask, boot, logp - 1.0)  # bonus +alpha per intermediate step
    gap = (t2 - t1).view(4, 6, 2)
    # entropy head: alpha (gamma + gamma^2) with two intermediate steps, alpha gamma with one
    # (the segment's second-last step), none at its last step; the term head is untouched
    want = torch.tensor([0.5 * (0.9 + 0.81)] * 4 + [0.5 * 0.9, 0.0]).expand(4, 6)
    torch.testing.assert_close(gap[..., 1], want)
    torch.testing.assert_close(gap[..., 0], torch.zeros(4, 6))


def test_box_target_entropy_scales_with_the_action_box():
    from torchrl.data import Bounded as B

    from loco.algos.common import target_entropy

    muscles = B(torch.zeros(22), torch.ones(22), shape=(22,))
    assert target_entropy("box", muscles) == pytest.approx(-22 + 22 * math.log(0.5))  # -37.2
    assert target_entropy("box", SPEC) == pytest.approx(-2.0)  # [-1, 1]: TorchRL's "auto"
    assert target_entropy("auto", muscles) == "auto" and target_entropy(-5.0, muscles) == -5.0


def test_value_rescaling_inverts_exactly():
    h = value_transform(1e-3)
    x = torch.cat([torch.linspace(-1e4, 1e4, 2001, dtype=torch.float64),
                   torch.logspace(-6, 6, 200, dtype=torch.float64)])
    torch.testing.assert_close(h.inverse(h(x)), x, rtol=1e-6, atol=1e-6)
    assert torch.allclose(h(torch.tensor([3.0])), torch.tensor([1.0 + 3e-3]))


def test_heads_learn_their_analytic_values():
    """Constant rewards [1, -0.5], no termination: Q_i = r_i / (1 - gamma) for any policy."""
    gamma = 0.5
    actor, critic = nets(heads=3)
    loss = VectorSACLoss(actor, critic, term_names=["a", "b"], weights=[1.0, 1.0],
                         gamma=gamma, n_steps=3, value_rescale_eps=1e-3, alpha_init=0.01,
                         action_spec=SPEC)
    target = SoftUpdate(loss, tau=0.1)
    opt = torch.optim.Adam(loss.qvalue_network_params.values(True, True), 5e-3)
    seg = transitions(16 * 8).reshape(16, 8)
    seg["next", "reward_terms"] = torch.tensor([1.0, -0.5]).expand(16, 8, 2).clone()
    seg["next", "terminated"].zero_()
    seg["next", "done"].zero_()
    for _ in range(250):
        out = loss(seg.clone())
        opt.zero_grad()
        out["loss_qvalue"].backward()
        opt.step()
        target.step()
    assert out["q_a"] == pytest.approx(loss.h(torch.tensor(2.0)).item(), abs=0.05)
    assert out["q_b"] == pytest.approx(loss.h(torch.tensor(-1.0)).item(), abs=0.05)


def test_zero_weight_term_trains_its_head_but_not_the_actor():
    actor, critic = nets(heads=2)
    loss = VectorSACLoss(actor, critic, term_names=["a", "b"], weights=[0.0, 0.0],
                         entropy_head=False, action_spec=SPEC, alpha_init=1e-8)
    out = loss(transitions(16, terms=2))
    out["loss_actor"].backward(retain_graph=True)
    grads = [p.grad for p in loss.actor_network_params.values(True, True)]
    # only the (negligible) entropy term reaches the actor when every weight is zero
    assert all(g is None or g.abs().max() < 1e-6 for g in grads)
    out["loss_qvalue"].backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0
               for p in loss.qvalue_network_params.values(True, True))


def test_sac_vec_recipe_trains_with_segment_replay_and_resumes(tmp_path):
    import pandas as pd
    from conftest import make_cfg, train_in_process

    from loco.loop.config import prepare_config

    args = ["+algo=sac_vec", "progress=false", "eval_episodes=1", "frames_per_batch=100",
            "collector.init_random_frames=200", "buffer.batch_size=16", "algo.utd_ratio=0.05",
            "algo.actor.hidden=32", "algo.critic.hidden=32", "eval_every=0",
            "checkpoint_every=300", "checkpoint.buffer=true"]
    run_dir = tmp_path / "run"
    run = train_in_process(make_cfg(*args, "total_frames=300"), run_dir)
    assert run.updates == 10 and len(run.buffer) > 0
    stored = set(run.buffer.storage[0].keys(True, True))  # what the loss reads, no more
    assert {"observation", "action", ("next", "reward"), ("next", "done"), "mask"} <= stored
    assert not stored & {"loc", "scale", "episode_reward", ("next", "episode_reward_terms")}
    tree = run.buffer.sampler._sum_tree
    prio = [float(tree[i]) for i in range(len(run.buffer))]
    assert len(set(prio)) > 1, "priorities were updated from TD errors"
    cols = pd.read_csv(run_dir / "metrics.csv").columns
    assert {"q_reward", "q_entropy", "loss_qvalue"} <= set(cols)
    resumed = prepare_config(make_cfg(*args, "total_frames=500", f"resume={run_dir}"))
    run2 = train_in_process(resumed, run_dir)
    assert run2.frames == 500 and run2.updates == 20
    assert len(run2.buffer) > len(run.buffer), "the saved segments were restored, then extended"


def test_heads_are_matched_by_name_when_terms_change():
    from loco.objectives.head_transfer import transfer_heads

    a1, c1 = nets(heads=3, seed=0)
    old = VectorSACLoss(a1, c1, term_names=["alive", "effort"], weights=[1, 1],
                        action_spec=SPEC)
    a2, c2 = nets(heads=3, seed=1)
    new = VectorSACLoss(a2, c2, term_names=["effort", "imu_roll"], weights=[1, 0.5],
                        action_spec=SPEC)
    fresh = new.state_dict()["qvalue_network_params.module.2.weight"].clone()
    report = transfer_heads(new, old.state_dict(), old.head_names())
    assert report == {"kept": ["effort", "entropy"], "added": ["imu_roll"], "dropped": ["alive"]}
    for prefix in ("qvalue_network_params", "target_qvalue_network_params"):
        w_old = old.state_dict()[f"{prefix}.module.2.weight"]
        w_new = new.state_dict()[f"{prefix}.module.2.weight"]
        torch.testing.assert_close(w_new[:, 0], w_old[:, 1])  # effort
        torch.testing.assert_close(w_new[:, 2], w_old[:, 2])  # entropy
    torch.testing.assert_close(new.state_dict()["qvalue_network_params.module.2.weight"][:, 1],
                               fresh[:, 1])  # imu_roll stays fresh
    torch.testing.assert_close(new.state_dict()["qvalue_network_params.module.0.weight"],
                               old.state_dict()["qvalue_network_params.module.0.weight"])
    assert new.weights.tolist() == [1.0, 0.5], "the new run's weights are kept"


def test_heads_transfer_when_terms_are_added():
    """Section 2.2's use: a critic pretrained on some terms, more terms added (the term
    weights have another length then, which is not a model mismatch)."""
    from loco.objectives.head_transfer import transfer_heads

    a1, c1 = nets(heads=3, seed=0)
    old = VectorSACLoss(a1, c1, term_names=["alive", "effort"], weights=[1, 1],
                        action_spec=SPEC)
    a2, c2 = nets(heads=5, seed=1)
    new = VectorSACLoss(a2, c2, term_names=["alive", "effort", "imu_roll", "imu_yaw"],
                        weights=[1, 1, 0.5, 0.5], action_spec=SPEC)
    report = transfer_heads(new, old.state_dict(), old.head_names())
    assert report == {"kept": ["alive", "effort", "entropy"], "added": ["imu_roll", "imu_yaw"],
                      "dropped": []}
    w_old = old.state_dict()["qvalue_network_params.module.2.weight"]
    w_new = new.state_dict()["qvalue_network_params.module.2.weight"]
    torch.testing.assert_close(w_new[:, [0, 1, 4]], w_old)
    assert new.weights.tolist() == [1.0, 1.0, 0.5, 0.5]


def test_pretrained_run_with_other_terms_matches_heads(tmp_path):
    from conftest import make_cfg, train_in_process

    from loco.algos import sac_vec

    args = ["+algo=sac_vec", "progress=false", "frames_per_batch=100", "buffer=plain",
            "collector.init_random_frames=100", "buffer.batch_size=16", "algo.utd_ratio=0.05",
            "algo.actor.hidden=32", "algo.critic.hidden=32", "eval_every=0",
            "total_frames=200"]
    first = train_in_process(make_cfg(*args, "algo.entropy_head=true"), tmp_path / "a")
    cfg = make_cfg(*args, "algo.entropy_head=false", f"algo.pretrained={tmp_path / 'a'}")
    from loco.envs import make_env

    env = make_env(cfg.env)
    modules = sac_vec.build(cfg, env)
    loss = sac_vec.make_loss(cfg, modules, env)
    sac_vec.load_pretrained(cfg.algo.pretrained, modules, loss)
    assert loss.head_names() == ["reward"]
    key = "qvalue_network_params.module.out.weight"
    torch.testing.assert_close(loss.state_dict()[key][:, 0],
                               first.modules["loss"].state_dict()[key][:, 0])
    with pytest.raises(ValueError, match="differ from this run"):
        loss.load_state_dict(first.modules["loss"].state_dict())


def test_pretrained_names_a_run_folder_or_a_checkpoint_file(tmp_path):
    """`algo.pretrained` takes a run folder (last.pt), a snapshot file, or the snapshot's
    path without .pt; anything else is an error that says what to give."""
    from loco.algos.sac_vec import pretrained_file

    ckpts = tmp_path / "run" / "checkpoints"
    ckpts.mkdir(parents=True)
    (ckpts / "last.pt").write_bytes(b"")
    (ckpts / "frames_000340000.pt").write_bytes(b"")
    assert pretrained_file(str(tmp_path / "run")) == ckpts / "last.pt"
    assert pretrained_file(str(ckpts / "frames_000340000.pt")) == ckpts / "frames_000340000.pt"
    assert pretrained_file(str(ckpts / "frames_000340000")) == ckpts / "frames_000340000.pt"
    with pytest.raises(FileNotFoundError, match="neither a run folder"):
        pretrained_file(str(ckpts / "frames_000350000"))


def test_open_loop_prior_sets_the_gaussian_actors_action_and_std():
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from loco.models.action_prior import start_gaussian_at

    spec = Bounded(0.0, 1.0, shape=(4,))
    torch.manual_seed(0)
    actor = tanh_normal_actor(3, spec, [16, 16])
    target = torch.tensor([0.1, 0.9, 0.5, 0.3])
    start_gaussian_at(actor, target, spec.space.low, spec.space.high, std=0.05)
    td = TensorDict(observation=torch.randn(64, 3) * 3, batch_size=[64])
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        out = actor(td.clone())
    assert (out["action"] - target).abs().max() < 0.02  # whatever the observation
    assert (out["scale"] - 0.05).abs().max() < 0.005
    out = actor(td.clone())  # sampled actions stay near the prior, log-probs have gradients
    assert (out["action"] - target).abs().mean() < 0.05
    out["action_log_prob" if "action_log_prob" in out.keys() else "sample_log_prob"].sum() \
        .backward()
    first = [m for m in actor.modules() if isinstance(m, torch.nn.Linear)][0]
    assert first.weight.grad.abs().sum() > 0
    with pytest.raises(ValueError, match="positive"):
        start_gaussian_at(actor, target, spec.space.low, spec.space.high, std=0.0)
    with pytest.raises(ValueError, match="3 actions"):
        start_gaussian_at(actor, target[:3], spec.space.low, spec.space.high)


def test_sac_vec_recipe_starts_at_the_open_loop_prior(tmp_path):
    import json

    from conftest import make_cfg, train_in_process
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from loco.envs.gym_task import load_env_config
    from loco.envs.mujoco_batch import make_loco_env

    env = make_loco_env(load_env_config("stand"), seed=0)
    names = list(env.task.body.muscles)
    prior = torch.linspace(0.1, 0.6, len(names))
    path = tmp_path / "prior.json"
    path.write_text(json.dumps({"muscles": names, "excitation": prior.tolist()}))
    cfg = make_cfg("+algo=sac_vec", "env=stand", "progress=false", "eval_every=0",
                   "env.num_worlds=2", "frames_per_batch=20", "total_frames=20",
                   "buffer.batch_size=64", "algo.actor.hidden=32", "algo.critic.hidden=32",
                   f"algo.init_excitation={path}", "algo.init_std=0.1")
    run = train_in_process(cfg, tmp_path / "run")
    assert run.updates == 0  # the buffer never filled a batch: the actor is as initialised
    obs = env.reset()
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        out = run.modules["actor"](obs)
    assert (out["action"] - prior).abs().max() < 0.02
    assert (out["scale"] - 0.1).abs().max() < 0.01


def test_max_std_bounds_the_scale_and_the_prior_still_applies():
    from loco.models.action_prior import start_gaussian_at

    spec = Bounded(0.0, 1.0, shape=(4,))
    torch.manual_seed(0)
    actor = tanh_normal_actor(3, spec, [16], max_std=0.2)
    td = TensorDict(observation=torch.randn(256, 3) * 100, batch_size=[256])
    scale = actor(td.clone())["scale"]
    assert scale.max() <= 0.2 and scale.min() > 0  # whatever the network outputs
    start_gaussian_at(actor, torch.full((4,), 0.3), spec.space.low, spec.space.high, std=0.1)
    td = TensorDict(observation=torch.randn(256, 3) * 3, batch_size=[256])
    assert (actor(td.clone())["scale"] - 0.1).abs().max() < 0.01
    with pytest.raises(ValueError, match="max_std"):
        start_gaussian_at(actor, torch.full((4,), 0.3), spec.space.low, spec.space.high,
                          std=0.5)


def test_critic_warmup_moves_the_critic_only(tmp_path, monkeypatch):
    from conftest import make_cfg, train_in_process

    from loco.loop.run import Run

    start = {}
    track = Run.track

    def recording_track(self, modules, *args, **kwargs):
        start.update({k: copy.deepcopy(m.state_dict()) for k, m in modules.items()})
        return track(self, modules, *args, **kwargs)

    monkeypatch.setattr(Run, "track", recording_track)
    args = ["+algo=sac_vec", "progress=false", "eval_every=0", "frames_per_batch=100",
            "collector.init_random_frames=100", "buffer.batch_size=8", "algo.utd_ratio=0.05",
            "algo.actor.hidden=32", "algo.critic.hidden=32", "total_frames=300",
            "algo.critic_warmup_frames=300"]
    run = train_in_process(make_cfg(*args), tmp_path / "run")
    assert run.updates > 0
    for k, v in run.modules["actor"].state_dict().items():
        assert torch.equal(v, start["actor"][k]), f"actor {k} moved during the warmup"
    loss_now = run.modules["loss"].state_dict()
    assert torch.equal(loss_now["log_alpha"], start["loss"]["log_alpha"])
    moved = [k for k, v in loss_now.items() if k.startswith("qvalue_network_params")
             and not torch.equal(v, start["loss"][k])]
    assert moved, "the critic trained"
    for k, v in loss_now.items():
        if k.startswith("actor_network_params"):
            assert torch.equal(v, start["loss"][k]), f"loss {k} moved during the warmup"
    run = train_in_process(make_cfg(*args[:-1]), tmp_path / "no_warmup")  # the control
    assert any(not torch.equal(v, start["actor"][k])
               for k, v in run.modules["actor"].state_dict().items())


def test_init_std_without_a_prior_is_refused(tmp_path):
    from conftest import make_cfg, train_in_process

    with pytest.raises(ValueError, match="init_excitation"):
        train_in_process(make_cfg("+algo=sac_vec", "progress=false", "algo.init_std=0.1"),
                         tmp_path / "run")


def test_scalar_reward_option_has_one_head_on_the_envs_weighted_reward():
    from conftest import make_cfg

    from loco.algos import sac_vec
    from loco.envs.gym_task import load_env_config
    from loco.envs.mujoco_batch import make_loco_env

    env = make_loco_env(load_env_config("stand"), seed=0)
    for vector, heads in ((True, len(env.reward_term_names) + 1), (False, 2)):
        cfg = make_cfg("+algo=sac_vec", "env=stand", f"algo.vector_reward={vector}",
                       "algo.actor.hidden=16", "algo.critic.hidden=16")
        modules = sac_vec.build(cfg, env)
        loss = sac_vec.make_loss(cfg, modules, env)
        assert loss.n_heads == heads
        assert loss.reward_key == ("reward_terms" if vector else "reward")
    td = env.rollout(3)  # the scalar reward is the weighted term vector (Eq. 7)
    torch.testing.assert_close(
        td["next", "reward"],
        td["next", "reward_terms"] @ torch.as_tensor(env.reward_weights, dtype=torch.float32)
        .view(-1, 1), rtol=1e-5, atol=1e-5)
    out = loss(sac_vec_batch(td))
    assert torch.isfinite(out["loss_qvalue"])


def sac_vec_batch(td: TensorDict) -> TensorDict:
    """A rollout `[N, T]` as `[N, T]` segments with a full mask."""
    td = td.clone()
    td["mask"] = torch.ones(td.shape, dtype=torch.bool)
    return td


def test_widen_first_layers_inserts_zero_columns_between_observation_and_action():
    """Added observation groups get zero input weights where they sit in the observation
    (one block or several, before the critic's action columns); a reordered or resized
    observation is refused. The distiller's one-block slot is `added_groups`."""
    from loco.objectives.widen_inputs import added_groups, kept_columns, widen_first_layers

    assert added_groups({"a": 3, "b": 2}, {"a": 3, "b": 2, "c": 4}) == (5, 4)
    assert added_groups({"a": 3, "b": 2}, {"a": 3, "c": 4, "d": 1, "b": 2}) == (3, 5)
    assert added_groups({"a": 3, "b": 2}, {"a": 3, "b": 2}) == (5, 0)
    with pytest.raises(ValueError, match="one block of groups added"):
        added_groups({"a": 3, "b": 2}, {"c": 1, "a": 3, "d": 1, "b": 2})
    assert kept_columns({"a": 3, "b": 2}, {"a": 3, "b": 2}) == [0, 1, 2, 3, 4]
    assert kept_columns({"a": 3, "b": 2}, {"c": 1, "a": 3, "d": 2, "b": 2}) == [1, 2, 3, 6, 7]
    for bad in ({"b": 2, "a": 3, "c": 4}, {"a": 4, "b": 2}, {"a": 3}):
        with pytest.raises(ValueError, match="with groups added"):
            kept_columns({"a": 3, "b": 2}, bad)
    # a critic's first layer: observation a (3), b (2), then 2 action columns; c (1) is
    # added before a and d (2) between a and b
    old = {"w": torch.arange(14.0).reshape(2, 7), "b": torch.ones(2), "h": torch.ones(4, 4)}
    own = {"w": torch.full((2, 10), 7.0), "b": torch.zeros(2), "h": torch.zeros(4, 4)}
    cols = kept_columns({"a": 3, "b": 2}, {"c": 1, "a": 3, "d": 2, "b": 2})
    out = widen_first_layers(old, own, cols, width=8)
    torch.testing.assert_close(out["w"][:, [1, 2, 3, 6, 7, 8, 9]], old["w"])
    assert out["w"][:, [0, 4, 5]].abs().sum() == 0
    assert out["b"] is old["b"] and out["h"] is old["h"]


def test_pretrained_walker_takes_the_target_group_at_zero_weight(tmp_path):
    """A walker pretrained without `v_tgt_here` loads into a run that observes it (and into
    one that observes the field too, two added blocks): the policy and the critic compute
    the same as before whatever the new inputs hold."""
    from conftest import make_cfg, train_in_process
    from tensordict import TensorDict

    from loco.algos import sac_vec
    from loco.envs import make_env
    from loco.loop.env_info import env_info

    args = ["+algo=sac_vec", "env=walk", "env.obs_exclude=[v_tgt]", "progress=false",
            "frames_per_batch=100", "collector.init_random_frames=100", "buffer.batch_size=8",
            "algo.utd_ratio=0.05", "eval_every=0", "algo.actor.hidden=32",
            "algo.critic.hidden=32", "env.num_worlds=2", "env.max_episode_steps=20"]
    first = train_in_process(make_cfg(*args, "total_frames=200"), tmp_path / "a")
    cfg = make_cfg(*args, "env.observe_target=true", f"algo.pretrained={tmp_path / 'a'}")
    env = make_env(cfg.env)
    groups = env_info(env)["obs_groups"]
    assert list(groups)[-1] == "v_tgt_here" and groups["v_tgt_here"] == 2
    modules = sac_vec.build(cfg, env)
    loss = sac_vec.make_loss(cfg, modules, env)
    env.close()
    sac_vec.load_pretrained(cfg.algo.pretrained, modules, loss, groups)
    width = sum(groups.values())
    obs = torch.randn(5, width)
    act = torch.rand(5, 22) * 2 - 1
    with torch.no_grad():
        new = modules["actor"](TensorDict({"observation": obs}, [5]))
        ref = first.modules["actor"](TensorDict({"observation": obs[:, :-2]}, [5]))
        torch.testing.assert_close(new["loc"], ref["loc"])
        q = {}
        for name, lo, x in (("new", loss, obs), ("ref", first.modules["loss"], obs[:, :-2])):
            for i in range(2):  # both twin critics, with the loss's own parameters
                with lo.qvalue_network_params[i].to_module(lo.qvalue_network):
                    q[name, i] = lo.qvalue_network(TensorDict(
                        {"observation": x, "action": act}, [5]))["state_action_value"]
        for i in range(2):
            torch.testing.assert_close(q["new", i], q["ref", i])
    # two blocks added (the field inside, the target at the end): the same actor as before
    both = make_cfg(*args, "env.obs_exclude=[]", "env.observe_target=true",
                    f"algo.pretrained={tmp_path / 'a'}")
    env = make_env(both.env)
    groups2 = env_info(env)["obs_groups"]
    assert list(groups2)[-2:] == ["v_tgt", "v_tgt_here"]
    mods2 = sac_vec.build(both, env)
    env.close()
    sac_vec.load_pretrained(both.algo.pretrained, mods2, sac_vec.make_loss(both, mods2, env),
                            groups2, verbose=False)
    obs2 = torch.randn(5, sum(groups2.values()))
    with torch.no_grad():
        torch.testing.assert_close(
            mods2["actor"](TensorDict({"observation": obs2}, [5]))["loc"],
            first.modules["actor"](TensorDict({"observation": obs2[:, :97]}, [5]))["loc"])
    # the other way round (a group the pretrained run had is gone): refused, naming both
    train_in_process(make_cfg(*args, "env.observe_target=true", "total_frames=100"),
                     tmp_path / "b")
    wrong = make_cfg(*args, f"algo.pretrained={tmp_path / 'b'}")
    env = make_env(wrong.env)
    groups, modules = env_info(env)["obs_groups"], sac_vec.build(wrong, env)
    loss = sac_vec.make_loss(wrong, modules, env)
    env.close()
    with pytest.raises(ValueError, match="with groups added"):
        sac_vec.load_pretrained(wrong.algo.pretrained, modules, loss, groups)
