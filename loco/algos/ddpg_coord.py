"""DDPG with the mini-observer / multi-policy / coordination actor and staged training
(paper 004 sections 2.2-2.3).

`algo.stages` is a list run in order within one run (frames add up to `total_frames`):
- `train_policy` (policy k alone, fresh critic and buffer; the best-evaluated state of the
  policy is kept at the end of the stage),
- `aggregate` (all policies + a new coordination network, fresh critic and buffer),
- `expand` (a new policy copied from policy `copy_from`, coordinator rebuilt for K+1, or
  with `coordinator: widen` grown so that the actor's output is unchanged),
- `refine` (policies frozen, and their mini-observers with `freeze_observers`; only the
  coordinator and the critic train).
A stage may set its own `lr_actor` / `lr_critic` and discount `gamma` (default: the algo's;
a longer horizon for refinement values standing past the 1 s that gamma 0.99 sees).
Every stage ends with a milestone evaluation (35 test episodes by default). A run stopped
anywhere resumes inside its stage.
"""

from __future__ import annotations

import torch
from omegaconf import DictConfig, ListConfig
from tensordict.nn import TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.objectives import SoftUpdate

from loco.algos.common import action_spec, adam, mean_scalars
from loco.algos.ddpg import (
    actor_due,
    carry_twin_critics,
    critic_params,
    make_exploration,
    make_loss,
    sync_critic_module,
    update,
)
from loco.buffers import make_buffer
from loco.buffers.nstep import drop_pending
from loco.loop.evaluation import evaluation_seed
from loco.loop.milestones import milestone_report
from loco.loop.run import Run
from loco.models.action_prior import initial_excitation
from loco.models.coordination import CoordinatedActor
from loco.models.heads import q_critic

KINDS = ("train_policy", "aggregate", "expand", "refine")
MILESTONE_SEED = 1_000_003  # milestone episodes are drawn apart from the periodic evaluations


def observation_groups(env) -> list[tuple]:
    """(key, size) per observation group; a flat observation is one group."""
    spec = env.observation_spec
    if "obs" in spec.keys():
        return [(("obs", g), int(spec["obs", g].shape[-1])) for g in spec["obs"].keys()]
    return [("observation", int(spec["observation"].shape[-1]))]


def check_stages(cfg: DictConfig) -> list[DictConfig]:
    stages = cfg.algo.stages
    if not isinstance(stages, ListConfig) or not stages:
        raise ValueError("algo.stages must be a non-empty list of stages (see conf/algo/).")
    for i, st in enumerate(stages):
        if st.kind not in KINDS:
            raise ValueError(f"algo.stages[{i}].kind={st.kind!r}: choose one of {KINDS}.")
        if st.kind == "expand" and st.get("coordinator", "rebuild") not in ("rebuild", "widen"):
            raise ValueError(f"algo.stages[{i}].coordinator={st.coordinator!r}: choose rebuild "
                             "(a fresh coordinator) or widen (the actor's output unchanged).")
        if int(st.frames) % int(cfg.frames_per_batch):
            raise ValueError(f"algo.stages[{i}].frames={st.frames} is not a multiple of "
                             f"frames_per_batch={cfg.frames_per_batch}.")
    total = sum(int(st.frames) for st in stages)
    if total != int(cfg.total_frames):
        raise ValueError(f"algo.stages add up to {total} frames but total_frames="
                         f"{cfg.total_frames}; set total_frames={total}.")
    return list(stages)


def n_units_at(cfg: DictConfig, stage: int) -> int:
    """Policies in the actor during stage `stage` (expansions up to and including it)."""
    stages = cfg.algo.stages
    base = int(cfg.algo.n_policies)
    return base + sum(1 for st in stages[: stage + 1] if st.kind == "expand")


def build(cfg: DictConfig, env, stage: int | None = None) -> dict[str, nn.Module]:
    """The coordinated actor (as many policies as at `stage`, default: the last) and critic."""
    a, spec = cfg.algo, action_spec(env)
    groups = observation_groups(env)
    stage = len(a.stages) - 1 if stage is None else stage
    net = CoordinatedActor(
        [d for _, d in groups], spec.shape[-1], spec.space.low, spec.space.high,
        n_policies=n_units_at(cfg, stage), latent=int(a.latent),
        observer_hidden=a.observer_hidden, policy_hidden=a.policy_hidden,
        coord_hidden=a.coord_hidden, activation=a.activation,
    )
    actor = TensorDictModule(net, in_keys=[k for k, _ in groups], out_keys=["action"])
    obs_dim = int(env.observation_spec["observation"].shape[-1])
    return {"actor": actor, "critic": new_critic(cfg, env, obs_dim)}


def new_critic(cfg: DictConfig, env, obs_dim: int) -> nn.Module:
    """MLP critic on the observation groups (the keys the actor reads, so TD3Loss, which
    passes only the actor's inputs on, finds them) and the action; `algo.critic_layer_norm`
    adds LayerNorm after each hidden layer (not in paper 004; Ball et al. 2023 use it
    against critic divergence)."""
    keys = [k for k, _ in observation_groups(env)]
    return q_critic(obs_dim, action_spec(env).shape[-1], cfg.algo.critic_hidden, "relu",
                    obs_key=keys, layer_norm=bool(cfg.algo.get("critic_layer_norm", False)))


def eval_policy(modules: dict[str, nn.Module]) -> nn.Module:
    return modules["actor"]


def at_stage(cfg: DictConfig, modules: dict[str, nn.Module], stage: int) -> None:
    """Loaded modules as they acted in stage ``stage``: in a train_policy stage the actor is
    that policy alone (`CoordinatedActor.active`), not the untrained mixture."""
    st = check_stages(cfg)[stage]
    modules["actor"].module.active = int(st.policy) if st.kind == "train_policy" else None


def trainable(actor: CoordinatedActor, st: DictConfig) -> list[nn.Parameter]:
    """The actor parameters a stage trains; all others get requires_grad=False."""
    for p in actor.parameters():
        p.requires_grad_(False)
    if st.kind == "train_policy":
        mods = [actor.units[int(st.policy)]]
    elif st.kind == "refine":
        mods = [actor.coordinator, actor.coord_observers]
        if not st.get("freeze_observers", True):
            mods += [u.observers for u in actor.units]
    else:
        mods = [actor]
    params = [p for m in mods for p in m.parameters()]
    for p in params:
        p.requires_grad_(True)
    return params


def start_policies_at(actor: CoordinatedActor, excitation: torch.Tensor, device) -> None:
    """Open-loop prior (not in paper 004): every policy starts out emitting ``excitation``."""
    for unit in actor.units:
        unit.start_at(excitation.to(device))


def stage_bounds(stages: list[DictConfig]) -> list[int]:
    bounds = [0]
    for st in stages:
        bounds.append(bounds[-1] + int(st.frames))
    return bounds


def finished(run: Run) -> bool:
    """Every stage's milestone is written (a run stopped at its last frame may lack one)."""
    done = run.extra.get("stages_done")  # None: a run from before the marker
    return done is None or done >= len(check_stages(run.cfg))


def train(cfg: DictConfig, run: Run) -> None:
    a = cfg.algo
    if run.stage_start:
        raise ValueError("ddpg_coord runs its own algo.stages from frame 0: in a staged run "
                         "(stages=[...]) it can only be the first stage")
    stages = check_stages(cfg)
    bounds = stage_bounds(stages)
    # the stage the checkpoint was taken in: one stopped at a stage's end (its checkpoint has
    # that stage's modules and optimisers) re-enters it there and moves on from it
    done = run.extra.get("stages_done")  # None: a fresh run, or one from before the marker
    unfinished = run.frames < bounds[-1] or (done is not None and done < len(stages))
    start = next(i for i in range(len(stages)) if run.frames <= bounds[i + 1]) \
        if unfinished else len(stages)
    env = run.make_env()
    obs_dim = int(env.observation_spec["observation"].shape[-1])
    modules = {k: m.to(run.device) for k, m in build(cfg, env, stage=start).items()}
    actor_td, critic = modules["actor"], modules["critic"]
    actor: CoordinatedActor = actor_td.module
    explore = make_exploration(cfg, env, run.device)
    eval_env = run.make_env(seed_offset=2_000_003, single_world=True)
    env.close()
    resuming = run.frames > bounds[start]
    best = run.extra.setdefault("best", {})
    if run.frames == 0:
        run.extra["stages_done"] = 0  # milestones written (older checkpoints lack it)
    if run.frames == 0 and a.get("init_excitation") is not None:
        start_policies_at(actor, initial_excitation(a.init_excitation, env), run.device)

    prev_loss = None  # the last stage's loss (TD3's trained twins live there)
    for s in range(start, len(stages)):
        st = stages[s]
        fresh_stage = not (resuming and s == start)
        critic_reset = st.kind == "train_policy" or st.get("reset_critic", st.kind == "aggregate")
        if fresh_stage:
            if st.kind == "expand":
                actor.add_unit(int(st.copy_from), widen=st.get("coordinator") == "widen")
            if st.kind == "aggregate":
                actor.reset_coordinator()
            if critic_reset:
                critic = new_critic(cfg, env, obs_dim).to(run.device)
        actor.active = int(st.policy) if st.kind == "train_policy" else None
        params = trainable(actor, st)
        loss = make_loss(cfg, {"actor": actor_td, "qvalue": critic}, action_spec(env),
                         gamma=st.get("gamma", a.gamma))
        loss = loss.to(run.device)
        if fresh_stage and not critic_reset:
            carry_twin_critics(loss, prev_loss)
        target = SoftUpdate(loss, tau=float(a.tau))
        optims = {"actor": adam(params, st.get("lr_actor", a.lr_actor)),
                  "critic": adam(critic_params(loss), st.get("lr_critic", a.lr_critic))}
        reset_buffer = st.kind == "train_policy" or st.get("reset_buffer", st.kind == "aggregate")
        keep = fresh_stage and not reset_buffer and run.buffer is not None
        buffer = run.buffer if keep else make_buffer(cfg.buffer, run.device)
        modules = {"actor": actor_td, "critic": critic, "explore": explore, "loss": loss}
        run.track(modules, optims, actor_td, buffer)
        run.extra["stage"] = s
        if run.frames < bounds[s + 1]:
            _run_stage(cfg, run, st, s, bounds[s + 1], loss, target, optims, explore, buffer,
                       best)
        elif run.extra.get("stages_done", s + 1) > s:  # re-entered at its end, all written
            prev_loss = loss
            continue
        # (a checkpoint taken at the stage's last frame but before its milestone: redo it)
        sync_critic_module(loss, critic)
        prev_loss = loss
        if st.kind == "train_policy" and str(st.policy) in best:
            actor.units[int(st.policy)].load_state_dict(best[str(st.policy)]["state"])
        milestone_report(eval_env, actor_td, int(a.milestone_episodes),
                         int(cfg.env.get("max_episode_steps") or 1000), run.dir,
                         f"{s:02d}_{st.name}", run.frames,
                         seed=evaluation_seed(cfg.seed, run.frames) + MILESTONE_SEED)
        run.extra["stages_done"] = s + 1
        run.save()
    eval_env.close()


def _run_stage(cfg, run, st, s, until, loss, target, optims, explore, buffer, best) -> None:
    a = cfg.algo
    updates_per_batch = max(1, round(cfg.frames_per_batch * a.utd_ratio))
    random_frames = run.frames + int(st.get("random_frames", 0))
    # critic-only updates first, so that the actor does not follow a fresh critic's gradients
    # (on Stand it did not save an open-loop prior from a fresh critic either)
    warm_until = run.frames + int(st.get("critic_warmup_frames", a.get("critic_warmup_frames", 0)))
    policy = TensorDictSequential(loss.actor_network, explore)
    drop_pending(buffer)  # a kept buffer's n-step windows must not join the new resets
    collector = run.collector(policy, random_frames=random_frames, until=until)
    for batch in collector:
        run.check(batch)
        buffer.extend(batch)
        explore.step(batch.numel())
        logs = []
        if len(buffer) >= buffer.batch_size:
            for i in range(updates_per_batch):
                critic_only = run.frames < warm_until or not actor_due(a, run.updates + i)
                logs.append(update(loss, buffer.sample(), optims, run, critic_only=critic_only,
                                   bc_alpha=a.get("bc_alpha")))
                if actor_due(a, run.updates + i):  # TD3: targets move with the actor steps
                    target.step()
        collector.update_policy_weights_()
        result = run.record(batch, mean_scalars(logs), updates=len(logs), stage=s)
        if result is not None and st.kind == "train_policy":
            key = str(st.policy)
            if key not in best or result["eval_return"] > best[key]["return"]:
                unit = loss.actor_network.module.units[int(st.policy)]
                best[key] = {"return": result["eval_return"],
                             "state": {k: v.detach().clone() for k, v in unit.state_dict().items()}}
    collector.shutdown()



