"""Paper 000 section 2.3: distil a vector-SAC teacher that saw only the body state into a
larger student that also sees the target field (Eq. 17, from the teacher's saved replay
buffer, v ~ N(0, noise_std) in place of the field), then RL fine-tuning of the student with
`sac_vec`'s loop on the configured env (difficulty 1 by default).

The teacher run must have left the field out (`env.obs_exclude=[v_tgt]`) and saved its
buffer (`checkpoint.buffer=stop`, the default, or `true`). A run stopped during
distillation redoes it on resume; afterwards `run.extra["distilled"]` skips it.
"""

from __future__ import annotations

from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf

from loco.algos import sac_vec
from loco.buffers import make_buffer
from loco.envs import make_env
from loco.loop.checkpoint import buffer_folder, compact_dumps, load_file
from loco.loop.guards import check_losses_finite
from loco.loop.metrics import CsvTable
from loco.loop.run import Run
from loco.objectives.distill import DistillationLoss
from loco.objectives.sac_vec import VectorSACLoss

build = sac_vec.build
eval_policy = sac_vec.eval_policy


def load_teacher(run_dir: str | Path, device: torch.device, batch_size: int | None = None):
    """The teacher's VectorSACLoss (actor + critics), its replay buffer and observation size."""
    run_dir = Path(run_dir)
    tcfg = OmegaConf.load(run_dir / "config.yaml")
    if batch_size:
        tcfg.buffer.batch_size = int(batch_size)
    payload = load_file(run_dir / "checkpoints" / "last.pt")
    if not payload.get("buffer_dir"):
        raise ValueError(f"teacher run {run_dir} saved no replay buffer; train it with "
                         "checkpoint.buffer=stop (the default) or true, to its end (distillation "
                         "samples the teacher's states).")
    env = make_env(tcfg.env, seed=0, env_state=payload["env_state"])
    modules = sac_vec.build(tcfg, env)
    teacher = sac_vec.make_loss(tcfg, modules, env)
    obs_dim = int(env.observation_spec["observation"].shape[-1])
    env.close()
    modules["actor"].load_state_dict(payload["modules"]["actor"])
    teacher.load_state_dict(payload["modules"]["loss"])
    buffer = make_buffer(tcfg.buffer, device)
    compact_dumps(buffer).loads(buffer_folder(Path(run_dir) / "checkpoints", payload["buffer_dir"]))
    return teacher.to(device), buffer, obs_dim


def distill(cfg: DictConfig, run: Run, student: VectorSACLoss, student_obs_dim: int) -> None:
    """Eq. 17 for `algo.distill_updates` updates; losses go to `distill.csv`."""
    a = cfg.algo
    teacher, buffer, teacher_obs_dim = load_teacher(a.teacher, run.device, a.distill_batch)
    field_dim = student_obs_dim - teacher_obs_dim
    if field_dim <= 0:
        raise ValueError(f"student observation ({student_obs_dim}) must extend the teacher's "
                         f"({teacher_obs_dim}) with the target field; check env.obs_exclude.")
    loss = DistillationLoss(student, teacher, field_dim, float(a.noise_std))
    params = [p for p in student.actor_network_params.values(True, True)] + \
             [p for p in student.qvalue_network_params.values(True, True)]
    opt = torch.optim.Adam(params, float(a.distill_lr))
    log = CsvTable(run.dir / "distill.csv")
    for update in range(int(a.distill_updates)):
        batch = buffer.sample()
        if "mask" in batch.keys():  # segments: keep the valid steps
            batch = batch.reshape(-1)[batch["mask"].reshape(-1)]
        out = loss(batch)
        check_losses_finite(out, run.frames, update)
        opt.zero_grad(set_to_none=True)
        (out["loss_distill_policy"] + out["loss_distill_critic"]).backward()
        opt.step()
        if update % 50 == 0 or update == int(a.distill_updates) - 1:
            log.append({"frames": run.frames, "update": update,
                        **{k: float(v.detach()) for k, v in out.items()}})
    with torch.no_grad():  # targets start from the distilled critic
        student.target_qvalue_network_params.data.copy_(student.qvalue_network_params.data)


def train(cfg: DictConfig, run: Run) -> None:
    env = run.make_env()
    modules = {k: m.to(run.device) for k, m in build(cfg, env).items()}
    loss = sac_vec.make_loss(cfg, modules, env).to(run.device)
    obs_dim = int(env.observation_spec["observation"].shape[-1])
    env.close()
    if not run.extra.get("distilled"):
        distill(cfg, run, loss, obs_dim)
        run.extra["distilled"] = True
    sac_vec.fit(cfg, run, modules, loss)
