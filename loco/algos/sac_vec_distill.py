"""Paper 000 section 2.3: distil a vector-SAC teacher that saw only the body state into a
larger student that also sees the target field (Eq. 17, from the teacher's states, v ~
N(0, noise_std) in place of the field), then RL fine-tuning of the student with `sac_vec`'s
loop on the configured env (difficulty 1 by default).

The teacher (`algo.teacher`: a run folder, a checkpoint or `agent:<name>`) must have left
the field out (`env.obs_exclude=[v_tgt]`). Its states are its saved replay buffer
(`checkpoint.buffer=stop`, the default, or `true`) or, where it saved none (a registered
agent keeps modules only), `algo.teacher_frames` frames of its own stochastic rollouts in
the setting it was evaluated in (its `eval_env`). The field goes where the student's
observation has it (its `v_tgt` group), the teacher's groups around it. A run stopped during
distillation redoes it on resume; afterwards `run.extra["distilled"]` skips it.

`algo.dagger_rounds` > 0 adds DAgger rounds after Eq. 17's updates (Ross, Gordon and Bagnell
2011; not in paper 000): the student walks `algo.dagger_frames` frames in its evaluation
setting, the teacher labels the states it visits (the field dropped for the teacher, noise
in its place for the student, as in Eq. 17), and `algo.dagger_updates` updates follow on
batches of teacher states plus visited states, so the student learns to recover where its
own errors take it, which the teacher's states never show.
"""

from __future__ import annotations

from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf
from tensordict import TensorDict

from loco.algos import sac_vec
from loco.algos.common import adam
from loco.buffers import make_buffer
from loco.envs import make_env
from loco.loop.checkpoint import buffer_folder, compact_dumps, load_file
from loco.loop.env_info import env_info
from loco.loop.guards import check_losses_finite
from loco.loop.metrics import CsvTable
from loco.loop.run import Run, eval_env_config
from loco.objectives.distill import DistillationLoss, without_field
from loco.objectives.sac_vec import VectorSACLoss
from loco.objectives.widen_inputs import added_groups

build = sac_vec.build
eval_policy = sac_vec.eval_policy


def field_slot(teacher: dict[str, int], student: dict[str, int]) -> tuple[int, int]:
    """(offset, width) in the student's observation of the groups the teacher lacks: the
    student's groups must be the teacher's, in order and size, with one contiguous block
    added (the target field)."""
    try:
        at, width = added_groups(teacher, student)
    except ValueError:
        width = 0
    if not width:
        raise ValueError(f"student observation groups {student} must be the teacher's "
                         f"{teacher} with the target field added in one place; check "
                         "env.obs_exclude and the observation settings of both")
    return at, width


def eval_rollout(cfg: DictConfig, actor, frames: int, seed: int,
                 env_state: dict | None = None) -> tuple[torch.Tensor, TensorDict, int]:
    """`frames` observations [frames, n] of `actor`'s stochastic rollouts in `cfg`'s
    evaluation setting (config `eval_env`) on its `num_worlds` worlds, reset as they end;
    also the rollout itself and its steps per world."""
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    env_cfg = eval_env_config(OmegaConf.to_container(cfg.env, resolve=True), cfg)
    worlds = int(cfg.env.get("num_worlds") or 1)
    if "num_worlds" in env_cfg:
        env_cfg["num_worlds"] = worlds
    env = make_env(env_cfg, seed=seed, env_state=env_state)
    steps = -(-int(frames) // worlds)
    with set_exploration_type(ExplorationType.RANDOM), torch.no_grad():
        td = env.rollout(steps, actor, break_when_any_done=False, auto_cast_to_device=True)
    env.close()
    return td["observation"].reshape(-1, td["observation"].shape[-1])[: int(frames)], td, steps


def teacher_states(tcfg: DictConfig, payload: dict, actor, frames: int,
                   batch_size: int, device: torch.device):
    """A replay buffer of `frames` observations from the teacher's own stochastic rollouts
    in its evaluation setting."""
    from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

    obs, _, _ = eval_rollout(tcfg, actor, frames, int(tcfg.seed) + 4_000_037,
                             payload["env_state"])
    buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(len(obs), device=device),
                                    batch_size=int(batch_size))
    buffer.extend(TensorDict({"observation": obs}, batch_size=obs.shape[:1]))
    return buffer


def teacher_checkpoint(source: str | Path) -> tuple[Path, Path]:
    """(run folder, checkpoint file) of `algo.teacher`: a run folder, a checkpoint or
    `agent:<name>` (`sac_vec.pretrained_file`)."""
    path = sac_vec.pretrained_file(str(source))
    return (path.parent.parent if path.parent.name == "checkpoints" else path.parent), path


def load_teacher(source: str | Path, device: torch.device, batch_size: int | None = None,
                 frames: int | None = None):
    """The teacher's VectorSACLoss (actor + critics), a buffer of its states (its saved
    replay buffer, else `frames` of its rollouts) and its observation groups."""
    run_dir, path = teacher_checkpoint(source)
    tcfg = OmegaConf.load(run_dir / "config.yaml")
    if batch_size:
        tcfg.buffer.batch_size = int(batch_size)
    payload = load_file(path)
    if not payload.get("buffer_dir") and not frames:
        raise ValueError(f"teacher {source} saved no replay buffer; train it with "
                         "checkpoint.buffer=stop (the default) or true, to its end, or set "
                         "algo.teacher_frames to distil on its own rollouts.")
    env = make_env(tcfg.env, seed=0, env_state=payload["env_state"])
    modules = sac_vec.build(tcfg, env)
    teacher = sac_vec.make_loss(tcfg, modules, env)
    groups = env_info(env)["obs_groups"]
    env.close()
    modules["actor"].load_state_dict(payload["modules"]["actor"])
    teacher.load_state_dict(payload["modules"]["loss"])
    if payload.get("buffer_dir"):
        buffer = make_buffer(tcfg.buffer, device)
        compact_dumps(buffer).loads(buffer_folder(path.parent, payload["buffer_dir"]))
    else:
        buffer = teacher_states(tcfg, payload, modules["actor"], int(frames),
                                int(tcfg.buffer.batch_size), device)
    return teacher.to(device), buffer, groups


def student_states(cfg: DictConfig, actor, frames: int, field_at: int, field_dim: int,
                   seed: int, env_state: dict | None = None) -> tuple[torch.Tensor, float]:
    """`frames` observations the student visits acting (stochastically, on its real
    observation, as it will act) in its evaluation setting, the field's columns dropped (the
    teacher's view; Eq. 17 then puts noise in their place), and the mean length in steps of
    the episodes that ended (the rollout's length where none did)."""
    obs, td, steps = eval_rollout(cfg, actor, frames, seed, env_state)
    return without_field(obs.cpu(), field_at, field_dim), _ended_length(td, steps)


def _ended_length(td: TensorDict, steps: int) -> float:
    """Mean length of the episodes that ended in a rollout [(worlds,) steps]; `steps` where
    none did."""
    done = td["next", "done"].reshape(-1, steps).cpu()
    lengths = []
    for row in done:
        ends = torch.nonzero(row).flatten()
        lengths += torch.diff(ends, prepend=torch.tensor([-1])).tolist()
    return float(sum(lengths)) / len(lengths) if lengths else float(steps)


def _distill_updates(loss: DistillationLoss, opt, sample, updates: int, run: Run,
                     log: CsvTable, first: int, extra: dict) -> None:
    """`updates` steps of Eq. 17 on `sample()` batches, logged every 50 and at the last."""
    for i in range(int(updates)):
        out = loss(sample())
        check_losses_finite(out, run.frames, first + i)
        opt.zero_grad(set_to_none=True)
        (out["loss_distill_policy"] + out["loss_distill_critic"]).backward()
        opt.step()
        if i % 50 == 0 or i == int(updates) - 1:
            log.append({"frames": run.frames, "update": first + i, **extra,
                        **{k: float(v.detach()) for k, v in out.items()}})


def _flat_states(batch: TensorDict) -> TensorDict:
    """A replay batch's observations as [B, n] (segments: their valid steps only)."""
    if "mask" in batch.keys():
        batch = batch.reshape(-1)[batch["mask"].reshape(-1)]
    obs = batch["observation"].reshape(-1, batch["observation"].shape[-1])
    return TensorDict({"observation": obs}, batch_size=obs.shape[:1])


def distill(cfg: DictConfig, run: Run, student: VectorSACLoss,
            student_groups: dict[str, int], actor: torch.nn.Module) -> None:
    """Eq. 17 for `algo.distill_updates` updates, then `algo.dagger_rounds` DAgger rounds
    with `actor` (the student's policy module) acting; losses go to `distill.csv`."""
    from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

    a = cfg.algo
    teacher, buffer, teacher_groups = load_teacher(a.teacher, run.device, a.distill_batch,
                                                   a.teacher_frames)
    field_at, field_dim = field_slot(teacher_groups, student_groups)
    loss = DistillationLoss(student, teacher, field_dim, float(a.noise_std), field_at=field_at)
    params = [p for p in student.actor_network_params.values(True, True)] + \
             [p for p in student.qvalue_network_params.values(True, True)]
    opt = adam(params, a.distill_lr)
    (run.dir / "distill.csv").unlink(missing_ok=True)  # a redone distillation starts over
    log = CsvTable(run.dir / "distill.csv")
    rounds = int(a.get("dagger_rounds") or 0)
    if rounds and not (a.get("dagger_frames") and a.get("dagger_updates")):
        raise ValueError(f"algo.dagger_rounds={rounds} needs algo.dagger_frames and "
                         "algo.dagger_updates (student frames and updates per round)")
    extra = {"round": 0, "student_episode_steps": float("nan")} if rounds else {}
    _distill_updates(loss, opt, lambda: _flat_states(buffer.sample()), a.distill_updates,
                     run, log, 0, extra)
    if rounds:
        visited = TensorDictReplayBuffer(
            storage=LazyTensorStorage(rounds * int(a.dagger_frames), device=run.device),
            batch_size=int(a.distill_batch))
    first = int(a.distill_updates)
    for r in range(1, rounds + 1):
        obs, length = student_states(cfg, actor, int(a.dagger_frames), field_at, field_dim,
                                     seed=int(cfg.seed) + 5_000_011 * r,
                                     env_state=run.env_state or None)
        visited.extend(TensorDict({"observation": obs.to(run.device)}, batch_size=obs.shape[:1]))

        def sample():
            return torch.cat([_flat_states(buffer.sample()), _flat_states(visited.sample())])

        _distill_updates(loss, opt, sample, a.dagger_updates, run, log, first,
                         {"round": r, "student_episode_steps": length})
        first += int(a.dagger_updates)
    with torch.no_grad():  # targets start from the distilled critic
        student.target_qvalue_network_params.data.copy_(student.qvalue_network_params.data)


def train(cfg: DictConfig, run: Run) -> None:
    if cfg.algo.get("anchor_weight") is not None:
        raise ValueError("algo.anchor_weight is sac_vec's (a fine-tune kept near "
                         "algo.pretrained); sac_vec_distill does not read it: set it to null")
    env = run.make_env()
    modules = {k: m.to(run.device) for k, m in build(cfg, env).items()}
    loss = sac_vec.make_loss(cfg, modules, env).to(run.device)
    groups = env_info(env)["obs_groups"]
    env.close()
    if cfg.algo.pretrained and not run.restores_modules:
        # a later stage, or a student trained on: its modules, no second distillation
        sac_vec.load_pretrained(cfg.algo.pretrained, modules, loss, groups)
        run.extra["distilled"] = True
    if not run.extra.get("distilled"):
        distill(cfg, run, loss, groups, modules["actor"])
        run.extra["distilled"] = True
    sac_vec.fit(cfg, run, modules, loss)
