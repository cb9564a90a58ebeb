"""Vector-reward SAC recipe (paper 000): one Q head per reward term (+ entropy head),
n-step targets inside segments, value rescaling, segment-prioritised replay.

Reads the env's `reward_term_names` / `reward_weights` (loco tasks); a plain gymnasium env
is treated as one term `reward` with weight 1.
"""

from __future__ import annotations

import json
from pathlib import Path

import torch
from omegaconf import DictConfig
from torch import nn
from torchrl.objectives import SoftUpdate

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
from loco.loop.checkpoint import load_file
from loco.loop.env_info import FILE as ENV_INFO
from loco.loop.env_info import env_info
from loco.loop.run import Run
from loco.models.action_prior import initial_excitation, start_gaussian_at
from loco.models.heads import q_critic, tanh_normal_actor
from loco.objectives.actor_anchor import ActorAnchor
from loco.objectives.head_transfer import transfer_heads
from loco.objectives.sac_vec import VectorSACLoss
from loco.objectives.widen_inputs import kept_columns, widen_first_layers


def reward_terms(env, vector: bool = True) -> tuple[list[str], list[float], str]:
    """Term names, weights and the batch key holding the reward vector; with ``vector``
    false (``algo.vector_reward``) the env's scalar reward w.r as one term (the ablation of
    Eq. 7-9: one Q head, as TorchRL's SACLoss)."""
    base = getattr(env, "base_env", env)
    names = getattr(base, "reward_term_names", None)
    if names is None or not vector:
        return ["reward"], [1.0], "reward"
    return list(names), [float(w) for w in base.reward_weights], "reward_terms"


def _net(spec: DictConfig) -> dict:
    net = {"hidden": [int(spec.hidden)] * (int(spec.depth) - 1),
           "activation": spec.activation, "layer_norm": bool(spec.layer_norm),
           "residual": bool(spec.residual)}
    if spec.get("max_std") is not None:
        net["max_std"] = float(spec.max_std)
    return net


def build(cfg: DictConfig, env) -> dict[str, nn.Module]:
    """Actor and a critic with one output per reward term (+1 with the entropy head)."""
    a, spec = cfg.algo, action_spec(env)
    names, _, _ = reward_terms(env, bool(a.get("vector_reward", True)))
    heads = len(names) + int(a.entropy_head)
    actor_net, critic_net = _net(a.actor), _net(a.critic)
    actor = tanh_normal_actor(
        obs_dim(env), spec, actor_net.pop("hidden"), actor_net.pop("activation"), **actor_net
    )
    actor.max_std = actor_net.get("max_std")  # read by load_pretrained
    return {
        "actor": actor,
        "qvalue": q_critic(
            obs_dim(env), spec.shape[-1], critic_net.pop("hidden"), critic_net.pop("activation"),
            out_features=heads, **critic_net,
        ),
    }


def eval_policy(modules: dict[str, nn.Module]) -> nn.Module:
    return modules["actor"]


def make_loss(cfg: DictConfig, modules: dict[str, nn.Module], env) -> VectorSACLoss:
    a = cfg.algo
    names, weights, key = reward_terms(env, bool(a.get("vector_reward", True)))
    return VectorSACLoss(
        modules["actor"], modules["qvalue"], term_names=names, weights=weights,
        entropy_head=bool(a.entropy_head), n_steps=int(a.n_steps), gamma=float(a.gamma),
        value_rescale_eps=a.value_rescale_eps, priority_eta=float(a.priority_eta),
        reward_key=key, loss_function=a.loss_function, alpha_init=float(a.alpha_init),
        action_spec=action_spec(env),
        target_entropy=target_entropy(a.target_entropy, action_spec(env)),
        deactivate_vmap=loop_critics(cfg),
    )


def pretrained_file(source: str) -> Path:
    """The checkpoint `algo.pretrained` names: a run folder (its `checkpoints/last.pt`), a
    checkpoint file, or `<run dir>/checkpoints/<name>` without `.pt` (e.g. a snapshot
    `frames_000340000` kept by `checkpoint.snapshots=true`), or `agent:<name>` (a registered
    agent, `loco.agents`)."""
    from loco import agents

    path = Path(agents.resolve(source))
    for candidate in (path / "checkpoints" / "last.pt", path, path.with_suffix(".pt")):
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f"algo.pretrained={source}: neither a run folder with "
                            "checkpoints/last.pt nor a checkpoint file; give a run folder or "
                            "the path of a .pt file in its checkpoints/")


def load_pretrained(run_dir: str, modules: dict[str, nn.Module], loss: VectorSACLoss,
                    obs_groups: dict[str, int] | None = None, verbose: bool = True) -> None:
    """Start from another run's actor and critic (its last checkpoint or a named one),
    critic heads matched by term name; observation groups this run adds to the pretrained
    run's (``obs_groups``, read against its env_info.json; anywhere) start at zero
    weight."""
    path = pretrained_file(run_dir)
    payload = load_file(path)
    theirs = payload["config"].get("algo", {}).get("actor", {}).get("max_std")
    ours = getattr(modules["actor"], "max_std", None)
    if theirs != ours:
        raise ValueError(f"algo.pretrained={run_dir}: its actor was trained with "
                         f"algo.actor.max_std={theirs}, this run has {ours}; the same std "
                         "mapping is needed to load it (set algo.actor.max_std to match)")
    actor_state, loss_state = payload["modules"]["actor"], payload["modules"]["loss"]
    own_actor = modules["actor"].state_dict()
    if any(k in own_actor and own_actor[k].shape != v.shape for k, v in actor_state.items()):
        info = (path.parent.parent if path.parent.name == "checkpoints" else path.parent) / ENV_INFO
        groups = json.loads(info.read_text()).get("obs_groups") if info.is_file() else None
        if not (obs_groups and groups):
            raise ValueError(f"algo.pretrained={run_dir}: its actor's layers differ from this "
                             f"run's and {info} (its observation groups) is missing, so the "
                             "difference cannot be matched; pretrain with the same env settings")
        cols, width = kept_columns(groups, obs_groups), sum(obs_groups.values())
        actor_state = widen_first_layers(actor_state, own_actor, cols, width)
        loss_state = widen_first_layers(loss_state, loss.state_dict(), cols, width)
        if verbose:
            print(f"sac_vec: pretrained inputs widened by {width - len(cols)} (new groups "
                  "start at weight 0)")
    modules["actor"].load_state_dict(actor_state)
    report = transfer_heads(loss, loss_state)
    if verbose:
        print(f"sac_vec: pretrained from {run_dir}: heads {report}")


def make_anchor(cfg: DictConfig, env, device) -> ActorAnchor | None:
    """`algo.anchor_weight`'s anchor: a frozen copy of `algo.pretrained`'s actor as this run
    builds it (so a resumed run anchors to the same actor, not to its own); None without."""
    a = cfg.algo
    if a.get("anchor_weight") is None:
        return None
    if not a.get("pretrained"):
        raise ValueError("algo.anchor_weight keeps the actor near algo.pretrained's actor: "
                         "set algo.pretrained too, or algo.anchor_weight=null")
    ref = {k: m.to(device) for k, m in build(cfg, env).items()}
    load_pretrained(a.pretrained, ref, make_loss(cfg, ref, env).to(device),
                    env_info(env)["obs_groups"], verbose=False)
    return ActorAnchor(ref["actor"], float(a.anchor_weight))


def train(cfg: DictConfig, run: Run) -> None:
    env = run.make_env()
    modules = {k: m.to(run.device) for k, m in build(cfg, env).items()}
    a = cfg.algo
    if a.get("init_std") is not None and a.get("init_excitation") is None:
        raise ValueError("algo.init_std sets the open-loop prior's std: give "
                         "algo.init_excitation too (a list or a JSON file of one)")
    if a.get("init_excitation") is not None and not a.get("pretrained") and run.frames == 0:
        # open-loop prior (not on resume: the checkpoint has the actor)
        low, high = action_spec(env).space.low, action_spec(env).space.high
        start_gaussian_at(modules["actor"], initial_excitation(a.init_excitation, env),
                          low, high, std=a.get("init_std"))
    loss = make_loss(cfg, modules, env).to(run.device)
    pretrained = a.get("pretrained") and not run.restores_modules  # (a resume has them)
    groups = env_info(env)["obs_groups"] if pretrained else None
    anchor = make_anchor(cfg, env, run.device)
    env.close()
    if pretrained:
        load_pretrained(a.pretrained, modules, loss, groups)
    fit(cfg, run, modules, loss, anchor=anchor)


def replay_keys(loss: VectorSACLoss) -> list:
    """What the loss and the segmenter read: the observation, action, reward terms and done
    flags. The rest of a batch (the env's observation groups, the policy's loc/scale,
    episode statistics) stays out of the segment buffer: over half its memory on Walk."""
    keys = {k for k in loss.in_keys if not (isinstance(k, tuple) and k[0] == "next")}
    nxt = {("next", k) for k in keys if k != loss.tensor_keys.action}
    flags = {("next", k) for k in ("done", "terminated", "truncated", loss.reward_key)}
    return sorted(keys | nxt | flags, key=str)


def make_optimisers(cfg: DictConfig, loss: VectorSACLoss) -> dict[str, torch.optim.Optimizer]:
    a = cfg.algo
    return {
        "actor": adam(loss.actor_network_params.flatten_keys().values(), a.lr_actor),
        "critic": adam(loss.qvalue_network_params.flatten_keys().values(), a.lr_critic),
        "alpha": adam([loss.log_alpha], a.lr_alpha),
    }


def fit(cfg: DictConfig, run: Run, modules: dict[str, nn.Module], loss: VectorSACLoss,
        extra_modules: dict[str, nn.Module] | None = None,
        anchor: ActorAnchor | None = None) -> None:
    """The SAC loop: collect, segment/extend, sample, loss, step, targets, priorities, log;
    with `anchor`, its KL term joins the actor's loss (`loco.objectives.actor_anchor`)."""
    a = cfg.algo
    target = SoftUpdate(loss, tau=float(a.tau))
    optims = make_optimisers(cfg, loss)
    buffer = make_buffer(cfg.buffer, run.device)
    segmented = hasattr(buffer, "segmenter")
    if not segmented and int(cfg.buffer.get("n_steps", 1)) > 1:
        raise ValueError("sac_vec computes n-step targets inside segments (algo.n_steps, "
                         "buffer=segment_per); with buffer=plain keep buffer.n_steps=1.")
    run.track({**modules, **(extra_modules or {}), "loss": loss}, optims,
              eval_policy(modules), buffer)

    updates_per_batch = max(1, round(cfg.frames_per_batch * a.utd_ratio))
    warmup = int(a.get("critic_warmup_frames", 0))
    random_frames = int(cfg.collector.init_random_frames)
    keep = replay_keys(loss) if segmented else None
    collector = run.collector(modules["actor"], random_frames=random_frames)
    for batch in collector:
        run.check(batch)
        buffer.extend(batch if keep is None else batch.select(*keep, strict=False))
        logs = []
        if run.frames + batch.numel() >= random_frames and len(buffer) >= buffer.batch_size:
            for _ in range(updates_per_batch):
                if segmented:
                    buffer.anneal(run.updates + len(logs))
                sample = buffer.sample()
                loss_td = loss(sample)
                if anchor is not None:
                    kl = anchor.kl(loss, sample)
                    loss_td.set("loss_actor", loss_td.get("loss_actor") + anchor.weight * kl)
                    loss_td.set("anchor_kl", kl.detach())
                if run.frames - run.stage_start < warmup:  # critic-only: actor and alpha stay
                    optimiser_step(loss_td.exclude("loss_actor", "loss_alpha"),
                                   [optims["critic"]], run)
                    logs.append(loss_td.detach())
                else:
                    logs.append(optimiser_step(loss_td, optims.values(), run))
                target.step()
                if segmented:
                    buffer.update_segment_priority(sample)
        collector.update_policy_weights_()
        run.record(batch, mean_scalars(logs), updates=len(logs))
    collector.shutdown()
