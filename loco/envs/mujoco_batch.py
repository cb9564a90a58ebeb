"""A batched TorchRL env: N MuJoCo worlds of one model behind one `EnvBase` (batch_size [N]).

Per control step (``task.control_dt``, 0.01 s): the action batch goes to `BatchSim` (one
Python loop of ``mj_step`` over the worlds, physics substeps = control_dt / timestep), the
task computes its observation groups, reward terms and termination vectorised over the
worlds, and one TensorDict is built for the whole batch (no per-world tensordict work).

Output keys: ``observation`` (the concatenation of the groups), ``("obs", <group>)`` (views
of it), ``reward`` [N, 1] = the weighted sum of the terms (so scalar recipes run
unchanged), ``reward_terms`` [N, n_terms] (for vector-reward SAC; `reward_term_names` and
`reward_weights` are attributes and in `task_config`), ``done``/``terminated``/``truncated``
and ``("info", "unstable")``. A world whose physics became unstable (NaN, MuJoCo warning)
ends its episode as truncated with zero reward and finite (zeroed) observations;
`unstable_count` counts them. Worlds reset individually through TorchRL's ``"_reset"`` mask.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase, RewardSum, StepCounter, TransformedEnv

from loco.envs.sim import BatchSim
from loco.envs.tasks import TASKS, Task, load_task_body


class MujocoBatchEnv(EnvBase):
    """N worlds of one task (see module docs)."""

    def __init__(self, task: Task, seed: int | None = None) -> None:
        n = task.n
        super().__init__(batch_size=torch.Size([n]), device="cpu")
        self.task = task
        drop_groups(task, task.cfg.get("obs_exclude") or [])
        self.sim = BatchSim(task.model, n, task.control_dt, task.fields,
                            max_qvel=float(task.cfg.get("max_qvel", 200.0)))
        self.n_worlds = n
        self.reward_term_names = list(task.reward.names)
        self.reward_weights = torch.as_tensor(task.reward.weights, dtype=torch.float32)
        self.task_config = task.config_dict()
        sizes = task.group_sizes
        self._slices, start = {}, 0
        for g, k in sizes.items():
            self._slices[g] = slice(start, start + k)
            start += k
        self._obs_dim = start
        f32 = torch.float32
        self.observation_spec = Composite(
            observation=Unbounded((n, start), dtype=f32),
            obs=Composite({g: Unbounded((n, k), dtype=f32) for g, k in sizes.items()},
                          shape=(n,)),
            info=Composite(unstable=Categorical(2, (n, 1), dtype=torch.bool), shape=(n,)),
            shape=(n,),
        )
        low = torch.as_tensor(self.sim.ctrl_low, dtype=f32).expand(n, -1)
        high = torch.as_tensor(self.sim.ctrl_high, dtype=f32).expand(n, -1)
        self.action_spec = Bounded(low=low.clone(), high=high.clone(), shape=(n, len(low[0])),
                                   dtype=f32)
        self.reward_spec = Composite(
            reward=Unbounded((n, 1), dtype=f32),
            reward_terms=Unbounded((n, len(self.reward_term_names)), dtype=f32),
            shape=(n,),
        )
        self.done_spec = Composite(
            done=Categorical(2, (n, 1), dtype=torch.bool),
            terminated=Categorical(2, (n, 1), dtype=torch.bool),
            truncated=Categorical(2, (n, 1), dtype=torch.bool),
            shape=(n,),
        )
        self._zero_action = np.zeros((n, len(low[0])))
        self._set_seed(seed)

    @property
    def unstable_count(self) -> int:
        """Worlds whose episode ended on a physics instability since construction."""
        return self.sim.unstable_count

    # ---- EnvBase hooks -------------------------------------------------------------------
    def _set_seed(self, seed: int | None) -> None:
        self.task.seed(seed)

    def _observe(self, s) -> torch.Tensor:
        obs = torch.empty(self.n_worlds, self._obs_dim)
        o = obs.numpy()
        for g, (_, fn) in self.task.groups.items():
            o[:, self._slices[g]] = fn(s)
        np.nan_to_num(o, copy=False, nan=0.0, posinf=0.0, neginf=0.0)
        return obs

    def _pack(self, obs: torch.Tensor, unstable: np.ndarray) -> dict[str, Any]:
        groups = {g: obs[:, sl] for g, sl in self._slices.items()}
        return {
            "observation": obs,
            "obs": groups,
            "info": {"unstable": torch.from_numpy(unstable.copy())[:, None]},
        }

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        mask = None
        if tensordict is not None:
            mask = tensordict.get("_reset", None)
        if mask is None:
            idx = np.arange(self.n_worlds)
        else:
            idx = np.flatnonzero(mask.reshape(self.n_worlds, -1).any(-1).numpy())
        self.task.reset(self.sim, idx)
        s = self.task.state(self.sim, self._zero_action)
        self.task.commit(s, idx)
        obs = self._observe(s)
        n = self.n_worlds
        false = torch.zeros(n, 1, dtype=torch.bool)
        out = self._pack(obs, np.zeros(n, bool))
        out.update(done=false, terminated=false.clone(), truncated=false.clone())
        return TensorDict(out, batch_size=self.batch_size)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action").detach().numpy()
        task = self.task
        unstable = self.sim.step(action)
        task.t += 1
        s = task.state(self.sim, action)
        obs = self._observe(s)
        terms = torch.empty(self.n_worlds, len(self.reward_term_names))
        t = terms.numpy()
        task.reward.compute(s, t)
        t[unstable] = 0.0
        reward = torch.from_numpy(task.reward.scalar(t))
        terminated = task.terminated(s) & ~unstable
        truncated = (task.t >= task.episode_steps) | unstable
        task.commit(s)
        out = self._pack(obs, unstable)
        term_t = torch.from_numpy(terminated)[:, None]
        trunc_t = torch.from_numpy(truncated)[:, None]
        out.update(reward=reward, reward_terms=terms, terminated=term_t, truncated=trunc_t,
                   done=term_t | trunc_t)
        return TensorDict(out, batch_size=self.batch_size)


def drop_groups(task: Task, names: list[str]) -> None:
    """Leave observation groups out of the observation (`env.obs_exclude`), e.g. the target
    field for a teacher that should not see it (paper 000 section 2.3)."""
    unknown = [g for g in names if g not in task.groups]
    if unknown:
        raise KeyError(f"env.obs_exclude names unknown groups {unknown}; "
                       f"this task has {list(task.groups)}")
    for g in names:
        task.groups.pop(g)


def build_task(cfg: Mapping[str, Any], n: int | None = None) -> Task:
    """The task named by ``cfg.task`` on the body of ``cfg.body``/``cfg.terrain``."""
    name = str(cfg.get("task"))
    if name not in TASKS:
        raise KeyError(f"env.task={name!r} is not a task; choose from {sorted(TASKS)}")
    n = int(cfg.get("num_worlds", 1) if n is None else n)
    return TASKS[name](cfg, load_task_body(cfg), n)


def _plain(cfg: DictConfig | Mapping[str, Any]) -> dict[str, Any]:
    if OmegaConf.is_config(cfg):
        return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]
    return dict(cfg)


def make_loco_env(
    cfg: DictConfig | Mapping[str, Any],
    seed: int | None = None,
    env_state: Mapping[str, Any] | None = None,
) -> EnvBase:
    """`MujocoBatchEnv` of ``cfg.num_worlds`` worlds with StepCounter and RewardSum.

    `RewardSum` sums ``reward`` into ``episode_reward`` and ``reward_terms`` into
    ``episode_reward_terms`` (the per-term episode sums). ``env_state`` is accepted for
    the factory signature (these transforms carry no state).
    """
    cfg = _plain(cfg)
    base = MujocoBatchEnv(build_task(cfg), seed=seed)
    env = TransformedEnv(base, StepCounter())
    env.append_transform(RewardSum(in_keys=["reward", "reward_terms"],
                                   out_keys=["episode_reward", "episode_reward_terms"]))
    if env_state:
        env.transform.load_state_dict(dict(env_state))
    return env
