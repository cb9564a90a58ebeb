"""SAC recipe: TorchRL `SACLoss` (twin Q, learned temperature) on a uniform replay buffer.

Haarnoja et al. 2018; the scalar-reward reference that `sac_vec` (paper 000) extends.
"""

from __future__ import annotations

import torch
from omegaconf import DictConfig
from torch import nn
from torchrl.objectives import SACLoss, SoftUpdate, ValueEstimators

from loco.algos.common import (
    action_spec,
    adam,
    loop_critics,
    mean_scalars,
    obs_dim,
    optimiser_step,
    target_entropy,
)
from loco.buffers import make_buffer
from loco.loop.run import Run
from loco.models.heads import q_critic, tanh_normal_actor


def build(cfg: DictConfig, env) -> dict[str, nn.Module]:
    """Actor and Q network sized from the env's specs."""
    a, spec = cfg.algo, action_spec(env)
    return {
        "actor": tanh_normal_actor(obs_dim(env), spec, a.hidden, a.activation),
        "qvalue": q_critic(obs_dim(env), spec.shape[-1], a.hidden, a.activation),
    }


def eval_policy(modules: dict[str, nn.Module]) -> nn.Module:
    return modules["actor"]


def make_loss(cfg: DictConfig, modules: dict[str, nn.Module], env) -> SACLoss:
    """SACLoss with TD(0) targets at `algo.gamma`."""
    a = cfg.algo
    loss = SACLoss(
        modules["actor"],
        modules["qvalue"],
        num_qvalue_nets=int(a.num_qvalue_nets),
        loss_function=a.loss_function,
        alpha_init=float(a.alpha_init),
        action_spec=action_spec(env),
        target_entropy=target_entropy(a.target_entropy, action_spec(env)),
        deactivate_vmap=loop_critics(cfg),
    )
    loss.make_value_estimator(ValueEstimators.TD0, gamma=float(a.gamma))
    return loss


def make_optimisers(cfg: DictConfig, loss: SACLoss) -> dict[str, torch.optim.Optimizer]:
    a = cfg.algo
    return {
        "actor": adam(loss.actor_network_params.flatten_keys().values(), a.lr_actor),
        "critic": adam(
            loss.qvalue_network_params.flatten_keys().values(), a.lr_critic
        ),
        "alpha": adam([loss.log_alpha], a.lr_alpha),
    }


def train(cfg: DictConfig, run: Run) -> None:
    env = run.make_env()
    modules = {k: m.to(run.device) for k, m in build(cfg, env).items()}
    env.close()
    loss = make_loss(cfg, modules, env).to(run.device)
    target = SoftUpdate(loss, tau=float(cfg.algo.tau))
    optims = make_optimisers(cfg, loss)
    buffer = make_buffer(cfg.buffer, run.device)
    run.track({**modules, "loss": loss}, optims, eval_policy(modules), buffer)

    updates_per_batch = max(1, round(cfg.frames_per_batch * cfg.algo.utd_ratio))
    random_frames = int(cfg.collector.init_random_frames)
    collector = run.collector(modules["actor"], random_frames=random_frames)
    for batch in collector:
        run.check(batch)
        buffer.extend(batch)
        logs = []
        if run.frames + batch.numel() >= random_frames and len(buffer) >= buffer.batch_size:
            for _ in range(updates_per_batch):
                loss_td = loss(buffer.sample())
                logs.append(optimiser_step(loss_td, optims.values(), run))
                target.step()
        collector.update_policy_weights_()
        run.record(batch, mean_scalars(logs), updates=len(logs))
    collector.shutdown()
