"""PPO recipe: TorchRL `ClipPPOLoss` with GAE advantages, epochs of shuffled minibatches.

Schulman et al. 2017; the reference that `ppo_imitation` (paper 002) extends.
"""

from __future__ import annotations

from collections.abc import Iterable

import torch
from omegaconf import DictConfig
from torch import nn
from torchrl.data import LazyTensorStorage, SamplerWithoutReplacement, TensorDictReplayBuffer
from torchrl.objectives import ClipPPOLoss, ValueEstimators

from loco.algos.common import action_spec, adam, mean_scalars, obs_dim, optimiser_step
from loco.loop.run import Run
from loco.models.heads import tanh_normal_actor, v_critic


def build(cfg: DictConfig, env) -> dict[str, nn.Module]:
    a = cfg.algo
    return {
        "actor": tanh_normal_actor(
            obs_dim(env), action_spec(env), a.hidden, a.activation,
            state_independent_scale=True, init_log_std=float(a.init_log_std),
        ),
        "critic": v_critic(obs_dim(env), a.hidden, a.activation),
    }


def eval_policy(modules: dict[str, nn.Module]) -> nn.Module:
    return modules["actor"]


def make_loss(cfg: DictConfig, modules: dict[str, nn.Module]) -> ClipPPOLoss:
    """ClipPPOLoss plus its GAE value estimator (gamma, lambda from `algo`)."""
    a = cfg.algo
    loss = ClipPPOLoss(
        modules["actor"], modules["critic"],
        clip_epsilon=float(a.clip_epsilon),
        entropy_bonus=float(a.entropy_coeff) > 0,
        entropy_coeff=float(a.entropy_coeff),
        critic_coeff=float(a.critic_coeff),
        loss_critic_type=a.loss_critic_type,
        normalize_advantage=bool(a.normalize_advantage),
    )
    loss.make_value_estimator(
        ValueEstimators.GAE, gamma=float(a.gamma), lmbda=float(a.gae_lambda)
    )
    return loss


def train(cfg: DictConfig, run: Run, build_fn=None, prepare_fn=None) -> None:
    """PPO on the modules of `build_fn` (default: this recipe's `build`). `prepare_fn(cfg,
    run, env, modules)` runs once on a fresh run before PPO (e.g. a behaviour-cloning prior);
    its scalars go to `run.extra["prepare"]` (saved with the checkpoints)."""
    env = run.make_env()
    modules = {k: m.to(run.device) for k, m in (build_fn or build)(cfg, env).items()}
    if prepare_fn is not None and run.frames == 0:
        run.extra["prepare"] = prepare_fn(cfg, run, env, modules)
    env.close()
    loss = make_loss(cfg, modules).to(run.device)
    optim = adam(loss.parameters(), cfg.algo.lr)
    run.track({**modules, "loss": loss}, {"optim": optim}, modules["actor"])
    ppo_iterations(cfg, run, modules["actor"], loss, [optim])


def ppo_iterations(
    cfg: DictConfig,
    run: Run,
    actor: nn.Module,
    loss: ClipPPOLoss,
    optims: Iterable[torch.optim.Optimizer],
) -> None:
    """Collect `frames_per_batch`, then `algo.epochs` epochs of shuffled minibatches of
    `algo.minibatch_size` (GAE recomputed each epoch), one metrics row per batch. Shared by
    every PPO-based recipe."""
    a = cfg.algo
    optims = list(optims)
    # One pass over this buffer = one epoch of shuffled minibatches of the current batch.
    minibatches = TensorDictReplayBuffer(
        storage=LazyTensorStorage(int(cfg.frames_per_batch), device=run.device),
        sampler=SamplerWithoutReplacement(),
        batch_size=int(a.minibatch_size),
    )
    params = list(loss.parameters())
    collector = run.collector(actor)
    for batch in collector:
        run.check(batch)
        logs = []
        for _ in range(int(a.epochs)):
            with torch.no_grad():
                loss.value_estimator(batch)
            minibatches.extend(batch.reshape(-1))
            for minibatch in minibatches:
                logs.append(optimiser_step(loss(minibatch), optims, run, a.max_grad_norm,
                                           params))
        collector.update_policy_weights_()
        run.record(batch, mean_scalars(logs), updates=len(logs))
    collector.shutdown()
