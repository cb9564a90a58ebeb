"""Imitation as a prior for `ppo_imitation` (paper 002 section 3): behaviour cloning of the
reference gait's joint targets before PPO (`algo.bc_pretrain=true`, settings `algo.bc`).

The reference gives joint angles, not controls, so the expert is a PD tracker of the
reference on the powered prosthesis joints: for each motor driving joint j,

    u_j = clip(kp (q_ref_j(phase') - q_j) + kd (qd_ref_j(phase') - qd_j), -1, 1)

with phase' the gait phase of the next control step (where the joint should be) - the
classic impedance-style prior of powered knee/ankle prostheses. Muscles have no expert (no
excitations are known for the reference), so only the motor outputs get a loss (muscle
outputs move only through the shared hidden layers). States come from rollouts in which
the policy's muscle commands are executed and the motors follow the expert (so the data
covers the tracked gait). The policy regresses its mean action on the motor dimensions
onto u (MSE), which works for every `algo.action_dist`. The expert is a function of the
gait phase, so the phase must be observed: `env.observe_phase=true` (an error says so
otherwise).
"""

from __future__ import annotations

import numpy as np
import torch
from omegaconf import DictConfig
from tensordict import TensorDict
from torch import nn
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

MOTOR_TRN_JOINT = 0  # mjTRN_JOINT


def motor_joints(task) -> tuple[np.ndarray, list[str], np.ndarray, np.ndarray]:
    """(action indices of the motors, their joint names, qpos addresses, dof addresses)."""
    m = task.model
    idx = np.asarray(task.mot, int)
    if len(idx) == 0:
        raise ValueError("algo.bc_pretrain needs a body with motors (the BC prior fits the "
                         "prosthesis motors); this body has none.")
    joints = []
    for a in idx:
        if int(m.actuator_trntype[a]) != MOTOR_TRN_JOINT:
            raise ValueError(f"motor {m.actuator(a).name} does not drive a joint directly")
        joints.append(m.joint(int(m.actuator_trnid[a, 0])).name)
    q_adr = np.array([m.joint(j).qposadr[0] for j in joints], int)
    v_adr = np.array([m.joint(j).dofadr[0] for j in joints], int)
    return idx, joints, q_adr, v_adr


def pd_expert(task, sim, kp: float, kd: float) -> np.ndarray:
    """The expert motor commands `[N, n_motors]` for the current state (module docstring)."""
    idx, joints, q_adr, v_adr = motor_joints(task)
    missing = [j for j in joints if j not in task.gait.names]
    if missing:
        raise KeyError(f"the reference gait has no {missing} (it has {task.gait.names})")
    cols = [task.gait.names.index(j) for j in joints]
    phase = task.phase_at(task.t + 1)  # the target of the step this command acts in
    q_ref, qd_ref = task.gait.at_phase(phase)
    q_ref, qd_ref = np.asarray(q_ref)[:, cols], np.asarray(qd_ref)[:, cols]
    q, qd = sim.buf["qpos"][:, q_adr], sim.buf["qvel"][:, v_adr]
    return np.clip(kp * (q_ref - q) + kd * (qd_ref - qd), -1.0, 1.0)


def mean_action(actor: nn.Module, td: TensorDict) -> torch.Tensor:
    """The policy's expected action (differentiable) for any of the PPO distributions."""
    dist = actor.get_dist(td)
    try:
        return dist.mean
    except NotImplementedError:  # TanhNormal: tanh of the location
        return dist.deterministic_sample


def collect(env: EnvBase, actor: nn.Module, frames: int, kp: float, kd: float
            ) -> tuple[TensorDict, torch.Tensor]:
    """`frames` states (observation keys) with the expert's motor commands."""
    base = getattr(env, "base_env", env)
    task, sim = base.task, base.sim
    idx = motor_joints(task)[0]
    obs, targets, n = [], [], 0
    td = env.reset()
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        while n < frames:
            expert = torch.as_tensor(pd_expert(task, sim, kp, kd), dtype=torch.float32)
            td = actor(td)
            obs.append(td.select(*actor.in_keys).clone())
            targets.append(expert)
            td["action"][..., idx] = expert
            _, td = env.step_and_maybe_reset(td)
            n += int(np.prod(env.batch_size))
    return torch.cat(obs), torch.cat(targets)


def pretrain(cfg: DictConfig, env: EnvBase, actor: nn.Module) -> dict[str, float]:
    """Fit the actor's motor outputs to the PD expert; returns the MSE before and after."""
    bc = cfg.algo.bc
    if "phase" not in getattr(getattr(env, "base_env", env).task, "groups", {}):
        raise ValueError("algo.bc_pretrain=true needs the gait phase in the observation: set "
                         "env.observe_phase=true (the expert's targets depend on the phase).")
    idx = torch.as_tensor(motor_joints(getattr(env, "base_env", env).task)[0])
    data, target = collect(env, actor, int(bc.frames), float(bc.kp), float(bc.kd))
    params = [p for p in actor.parameters() if p.requires_grad]
    opt = torch.optim.Adam(params, lr=float(bc.lr))
    batch = int(bc.minibatch)

    def mse(rows: torch.Tensor | slice) -> torch.Tensor:
        return ((mean_action(actor, data[rows])[..., idx] - target[rows]) ** 2).mean()

    with torch.no_grad():
        before = float(mse(slice(None)))
    for _ in range(int(bc.epochs)):
        for rows in torch.randperm(len(target)).split(batch):
            opt.zero_grad(set_to_none=True)
            mse(rows).backward()
            opt.step()
    with torch.no_grad():
        after = float(mse(slice(None)))
    print(f"bc_prior: motor MSE {before:.4f} -> {after:.4f} on {len(target)} states")
    return {"bc_mse_before": before, "bc_mse_after": after, "bc_states": float(len(target))}
