"""The fine-tune's anchor to its pretrained actor (`loco.objectives.actor_anchor`)."""

from __future__ import annotations

import csv

import pytest
import torch
from conftest import make_cfg, train_in_process

from loco.algos import sac_vec
from loco.envs import make_env
from loco.objectives.actor_anchor import ActorAnchor
from loco.objectives.distill import gaussian_kl

TINY = ["+algo=sac_vec", "progress=false", "eval_every=0", "frames_per_batch=100",
        "buffer=plain", "buffer.batch_size=8", "algo.utd_ratio=0.05", "algo.actor.hidden=16",
        "algo.critic.hidden=16"]


def test_the_anchor_is_zero_at_its_copy_and_the_gaussian_kl_away_from_it():
    cfg = make_cfg(*TINY)
    env = make_env(cfg.env, seed=0)
    modules = sac_vec.build(cfg, env)
    loss = sac_vec.make_loss(cfg, modules, env)
    anchor = ActorAnchor(modules["actor"], weight=2.0)
    batch = env.rollout(6)
    assert anchor.kl(loss, batch).item() == 0.0
    with torch.no_grad():
        for p in modules["actor"].parameters():
            p.add_(0.3 * torch.randn_like(p))
    kl = anchor.kl(loss, batch)
    obs = batch.select("observation")
    now, ref = modules["actor"].get_dist_params(obs.clone()), anchor.anchor.get_dist_params(obs)
    by_hand = gaussian_kl(now["loc"], now["scale"], ref["loc"], ref["scale"]).mean()
    torch.testing.assert_close(kl, by_hand)
    assert kl.item() > 0
    term = anchor(loss, batch)
    torch.testing.assert_close(term, 2.0 * kl)
    term.backward()  # the actor gets the gradient, the frozen copy none
    assert any(p.grad is not None and p.grad.abs().sum() > 0
               for p in modules["actor"].parameters())
    assert all(p.grad is None for p in anchor.anchor.parameters())


def test_an_anchor_needs_the_pretrained_actor_and_a_positive_weight():
    env = make_env(make_cfg(*TINY).env, seed=0)
    with pytest.raises(ValueError, match="algo.pretrained"):
        sac_vec.make_anchor(make_cfg(*TINY, "algo.anchor_weight=1.0"), env, torch.device("cpu"))
    with pytest.raises(ValueError, match="anchor_weight=0"):
        ActorAnchor(torch.nn.Linear(1, 1), weight=0)


def test_a_fine_tune_logs_its_anchor_and_a_resume_anchors_to_the_pretrained_actor(tmp_path):
    """KL 0 while only the critic trains, positive once the actor moves; the anchor built
    again (as a resume builds it) is the pretrained run's actor, not the fine-tune's."""
    first = train_in_process(make_cfg(*TINY, "total_frames=200",
                                      "collector.init_random_frames=100"), tmp_path / "a")
    cfg = make_cfg(*TINY, "total_frames=400", "collector.init_random_frames=0",
                   f"algo.pretrained={tmp_path / 'a'}", "algo.anchor_weight=10.0",
                   "algo.critic_warmup_frames=200", "algo.lr_actor=1e-2")
    tuned = train_in_process(cfg, tmp_path / "b")
    with open(tmp_path / "b" / "metrics.csv") as f:
        rows = list(csv.DictReader(f))
    kl = [float(r["anchor_kl"]) for r in rows if r.get("anchor_kl")]
    assert kl[0] == 0.0 and kl[-1] > 0.0, kl
    anchor = sac_vec.make_anchor(cfg, make_env(cfg.env, seed=0), torch.device("cpu"))
    ref = first.modules["actor"].state_dict()
    assert all(torch.equal(v, ref[k]) for k, v in anchor.anchor.state_dict().items())
    moved = tuned.modules["actor"].state_dict()
    assert any(not torch.equal(v, moved[k]) for k, v in anchor.anchor.state_dict().items())


def test_distillation_refuses_an_anchor_it_would_not_use(tmp_path):
    from loco.algos import sac_vec_distill

    cfg = make_cfg("+algo=sac_vec_distill", "algo.teacher=nowhere", "algo.anchor_weight=1.0")
    with pytest.raises(ValueError, match="anchor_weight"):
        sac_vec_distill.train(cfg, run=None)
