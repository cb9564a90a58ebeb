"""DDPG recipe: TorchRL `DDPGLoss` with Gaussian or Ornstein-Uhlenbeck exploration.

Lillicrap et al. 2016; the reference that `ddpg_coord` (paper 004) extends.
"""

from __future__ import annotations

import torch
from omegaconf import DictConfig
from tensordict import TensorDict
from tensordict.nn import TensorDictSequential
from torch import nn
from torchrl.modules import AdditiveGaussianModule, OrnsteinUhlenbeckProcessModule
from torchrl.objectives import DDPGLoss, LossModule, SoftUpdate, ValueEstimators

from loco.algos.common import (
    action_spec,
    adam,
    loop_critics,
    mean_scalars,
    obs_dim,
    optimiser_step,
)
from loco.buffers import make_buffer
from loco.loop.run import Run
from loco.models.heads import deterministic_actor, q_critic
from loco.objectives.bc_anchor import anchor_actor_loss
from loco.objectives.td3 import TD3Loss


def build(cfg: DictConfig, env) -> dict[str, nn.Module]:
    a, spec = cfg.algo, action_spec(env)
    return {
        "actor": deterministic_actor(obs_dim(env), spec, a.hidden, a.activation),
        "qvalue": q_critic(obs_dim(env), spec.shape[-1], a.hidden, a.activation),
    }


def eval_policy(modules: dict[str, nn.Module]) -> nn.Module:
    return modules["actor"]


def make_exploration(cfg: DictConfig, env, device: torch.device) -> nn.Module:
    """Additive Gaussian or OU noise whose scale anneals over `annealing_frames`."""
    e, spec = cfg.algo.exploration, action_spec(env)
    if e.kind == "gaussian":
        return AdditiveGaussianModule(
            spec=spec, sigma_init=float(e.sigma_init), sigma_end=float(e.sigma_end),
            annealing_num_steps=int(e.annealing_frames), device=device,
        )
    if e.kind == "ou":
        return OrnsteinUhlenbeckProcessModule(
            spec=spec, eps_init=1.0, eps_end=float(e.sigma_end) / float(e.sigma_init),
            annealing_num_steps=int(e.annealing_frames), theta=float(e.ou_theta),
            sigma=float(e.sigma_init), device=device,
        )
    raise ValueError(f"algo.exploration.kind={e.kind!r}: choose gaussian or ou.")


def make_loss(cfg: DictConfig, modules: dict[str, nn.Module], spec=None,
              gamma: float | None = None) -> LossModule:
    """DDPGLoss with target actor and critic, TD(0) targets at `gamma` (default
    `algo.gamma`); with
    `algo.twin_critics` TD3Loss instead (Fujimoto et al. 2018: two critics, the smaller
    target, target-policy noise `algo.policy_noise` clipped to `algo.noise_clip`; TorchRL's
    loss with the actor's step through the first critic only, `loco.objectives.td3`).
    n-step transitions (`buffer.n_steps`) carry `steps_to_next_obs`, which TD(0) turns into
    gamma^n."""
    a = cfg.algo
    if a.get("twin_critics", False):
        loss = TD3Loss(
            modules["actor"], modules["qvalue"], action_spec=spec,
            policy_noise=float(a.get("policy_noise", 0.2)),
            noise_clip=float(a.get("noise_clip", 0.5)), loss_function=a.loss_function,
            delay_actor=True, delay_qvalue=True, deactivate_vmap=loop_critics(cfg),
        )
    else:
        loss = DDPGLoss(modules["actor"], modules["qvalue"], loss_function=a.loss_function,
                        delay_actor=True, delay_value=True)
    loss.make_value_estimator(ValueEstimators.TD0,
                              gamma=float(a.gamma if gamma is None else gamma))
    return loss


def critic_params(loss: LossModule) -> list[torch.Tensor]:
    """The trained critic parameters of a DDPGLoss or TD3Loss."""
    params = getattr(loss, "qvalue_network_params", None)
    if params is None:
        params = loss.value_network_params
    return list(params.flatten_keys().values())


def carry_twin_critics(new: LossModule, old: LossModule | None) -> None:
    """A TD3Loss trains its own stacked copies of the critic, not the module it was built
    from: when a stage keeps the critic, carry the trained twins (and their targets) over.
    (A resumed run gets them back from the checkpoint's loss state instead, in Run.track.)"""
    if old is None or getattr(old, "qvalue_network_params", None) is None:
        return
    new.qvalue_network_params.data.update_(old.qvalue_network_params.data)
    new.target_qvalue_network_params.data.update_(old.target_qvalue_network_params.data)


def sync_critic_module(loss: LossModule, critic: nn.Module) -> None:
    """Write a TD3Loss's first trained critic into `critic` (what checkpoints and analysis
    read as the critic); DDPGLoss trains the module itself."""
    params = getattr(loss, "qvalue_network_params", None)
    if params is not None:
        TensorDict.from_module(critic).data.update_(params[0].data)


def actor_due(a: DictConfig, updates: int) -> bool:
    """TD3's delayed policy updates: the actor steps every `algo.actor_delay`-th update."""
    return updates % max(1, int(a.get("actor_delay", 1))) == 0


def update(loss: LossModule, batch, optims: dict, run: Run, critic_only: bool = False,
           bc_alpha: float | None = None):
    """One DDPG step; ``critic_only`` steps the critic alone (the actor stays bitwise);
    ``bc_alpha`` anchors the actor to the buffer's actions (`loco.objectives.bc_anchor`)."""
    if critic_only:  # the critic's loss alone: TD3's delayed steps skip the actor's forward
        return optimiser_step(critic_loss(loss, batch), [optims["critic"]], run)
    out = loss(batch)
    if bc_alpha is not None:
        out = anchor_actor_loss(out, loss.actor_network, batch, float(bc_alpha))
    return optimiser_step(out, optims.values(), run)


def critic_loss(loss: LossModule, batch) -> TensorDict:
    """`{loss_qvalue}` (TD3Loss.value_loss) or `{loss_value}` (DDPGLoss.loss_value): the
    same critic loss as the loss's forward, without computing the actor's (12 vs 17 ms per
    critic-only step of ddpg_coord with 3 policies)."""
    if isinstance(loss, DDPGLoss):
        value, _ = loss.loss_value(batch)
        return TensorDict({"loss_value": value})
    value, _ = loss.value_loss(batch)
    return TensorDict({"loss_qvalue": value})


def make_optimisers(cfg: DictConfig, loss: LossModule) -> dict[str, torch.optim.Optimizer]:
    a = cfg.algo
    return {
        "actor": adam(loss.actor_network_params.flatten_keys().values(), a.lr_actor),
        "critic": adam(critic_params(loss), a.lr_critic),
    }


def train(cfg: DictConfig, run: Run) -> None:
    env = run.make_env()
    modules = {k: m.to(run.device) for k, m in build(cfg, env).items()}
    explore = make_exploration(cfg, env, run.device)
    env.close()
    loss = make_loss(cfg, modules, action_spec(env)).to(run.device)
    target = SoftUpdate(loss, tau=float(cfg.algo.tau))
    optims = make_optimisers(cfg, loss)
    buffer = make_buffer(cfg.buffer, run.device)
    run.track({**modules, "explore": explore, "loss": loss}, optims, modules["actor"], buffer)

    updates_per_batch = max(1, round(cfg.frames_per_batch * cfg.algo.utd_ratio))
    random_frames = int(cfg.collector.init_random_frames)
    collector = run.collector(TensorDictSequential(modules["actor"], explore), random_frames)
    for batch in collector:
        run.check(batch)
        buffer.extend(batch)
        explore.step(batch.numel())
        logs = []
        if run.frames + batch.numel() >= random_frames and len(buffer) >= buffer.batch_size:
            for i in range(updates_per_batch):
                due = actor_due(cfg.algo, run.updates + i)
                logs.append(update(loss, buffer.sample(), optims, run, critic_only=not due,
                                   bc_alpha=cfg.algo.get("bc_alpha")))
                if due:  # TD3: targets move with the (delayed) actor steps
                    target.step()
        collector.update_policy_weights_()
        run.record(batch, mean_scalars(logs), updates=len(logs), sigma=_noise_scale(explore))
    collector.shutdown()


def _noise_scale(explore: nn.Module) -> float:
    scale = getattr(explore, "sigma", None)
    if scale is None:
        scale = getattr(explore, "eps", torch.tensor(float("nan")))
    return float(scale)
