"""A batched TorchRL env: N MuJoCo worlds of one model behind one `EnvBase` (batch_size [N]).

Per control step (``task.control_dt``, 0.01 s): the action batch goes to `BatchSim` (one
Python loop of ``mj_step`` over the worlds, physics substeps = control_dt / timestep), the
task computes its observation groups, reward terms and termination vectorised over the
worlds, and one TensorDict is built for the whole batch (no per-world tensordict work).

Output keys: ``observation`` (the concatenation of the groups), ``("obs", <group>)`` (views
of it), ``reward`` [N, 1] = the weighted sum of the terms (so scalar recipes run
unchanged), ``reward_terms`` [N, n_terms] (for vector-reward SAC; `reward_term_names` and
`reward_weights` are attributes and in `task_config`), ``done``/``terminated``/``truncated``
and ``("info", "unstable")``, ``step_count``, ``is_init`` (True on an episode's first step,
what TorchRL's InitTracker gives OU exploration) and the episode sums ``episode_reward`` /
``episode_reward_terms``. With ``obs_norm`` the observation is standardised by fixed
statistics of the task (`loco.envs.obs_norm`). A world whose physics became unstable (NaN,
MuJoCo warning) ends its episode as truncated with zero reward and finite (zeroed) observations;
`unstable_count` counts them. Worlds reset individually through TorchRL's ``"_reset"`` mask,
or, in `step_and_maybe_reset` (what collectors call), in the same pass as the step.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from loco.envs.config import validated
from loco.envs.sim import BatchSim
from loco.envs.tasks import TASKS, Task, load_task_body


class MujocoBatchEnv(EnvBase):
    """N worlds of one task (see module docs)."""

    def __init__(self, task: Task, seed: int | None = None) -> None:
        n = task.n
        super().__init__(batch_size=torch.Size([n]), device="cpu")
        self.task = task
        drop_groups(task, task.cfg["obs_exclude"])
        threads = int(task.cfg["physics_threads"])
        per_world = task.assist is not None and task.assist.per_world  # draw, fade_s
        if threads > 1 and per_world:
            raise ValueError(f"env.physics_threads={threads} cannot step a per-world assist "
                             "(env.assist.draw / fade_s edit the shared model per world): "
                             "set env.physics_threads=1")
        self.sim = BatchSim(task.model, n, task.control_dt, task.fields,
                            max_qvel=float(task.cfg["max_qvel"]), threads=threads)
        if per_world:
            self.sim.before_world = task.assist.apply_world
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
            step_count=Unbounded((n, 1), dtype=torch.int64),
            is_init=Categorical(2, (n, 1), dtype=torch.bool),
            episode_reward=Unbounded((n, 1), dtype=f32),
            episode_reward_terms=Unbounded((n, len(self.reward_term_names)), dtype=f32),
            shape=(n,),
        )
        order = task.action_ids()
        low = torch.as_tensor(self.sim.ctrl_low[order], dtype=f32).expand(n, -1)
        high = torch.as_tensor(self.sim.ctrl_high[order], dtype=f32).expand(n, -1)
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
        self._ep_reward = torch.zeros(n, 1)
        self._ep_terms = torch.zeros(n, len(self.reward_term_names))
        self._obs_loc = self._obs_scale = None
        if task.cfg["obs_norm"]:
            from loco.envs.obs_norm import obs_norm_stats

            self._obs_loc, self._obs_scale = obs_norm_stats(task.cfg)
        self._set_seed(seed)

    @property
    def unstable_count(self) -> int:
        """Worlds whose episode ended on a physics instability since construction."""
        return self.sim.unstable_count

    def close(self, *, raise_if_closed: bool = True) -> None:
        self.sim.close()
        super().close(raise_if_closed=raise_if_closed)

    # ---- EnvBase hooks -------------------------------------------------------------------
    def _set_seed(self, seed: int | None) -> None:
        self.task.seed(seed)

    def _observe(self, s) -> torch.Tensor:
        obs = torch.empty(self.n_worlds, self._obs_dim)
        o = obs.numpy()
        for g, (_, fn) in self.task.groups.items():
            o[:, self._slices[g]] = fn(s)
        np.nan_to_num(o, copy=False, nan=0.0, posinf=0.0, neginf=0.0)
        if self._obs_loc is not None:  # env.obs_norm (loco.envs.obs_norm)
            o -= self._obs_loc
            o /= self._obs_scale
        return obs

    def _groups(self, obs: torch.Tensor) -> dict[str, torch.Tensor]:
        return {g: obs[:, sl] for g, sl in self._slices.items()}

    def _td(self, out: dict[str, Any]) -> TensorDictBase:
        # every value is built here with the spec's shape and dtype: skip the checks
        return TensorDict._new_unsafe(out, batch_size=self.batch_size, device=self.device)

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        mask = None
        if tensordict is not None:
            mask = tensordict.get("_reset", None)
        if mask is None:
            idx = np.arange(self.n_worlds)
        else:
            idx = np.flatnonzero(mask.reshape(self.n_worlds, -1).any(-1).numpy())
        obs = self._reset_worlds(idx)
        return self._td(self._after_reset(obs, torch.ones(self.n_worlds, 1, dtype=torch.bool)))

    def _after_reset(self, obs: torch.Tensor, is_init: torch.Tensor) -> dict[str, Any]:
        """The root entries of a (partly) reset batch: no world is done after a reset."""
        false = torch.zeros(self.n_worlds, 1, dtype=torch.bool)
        return {
            "observation": obs, "obs": self._groups(obs), "info": {"unstable": false.clone()},
            "done": false, "terminated": false.clone(), "truncated": false.clone(),
            "step_count": torch.from_numpy(self.task.t.copy())[:, None], "is_init": is_init,
            "episode_reward": self._ep_reward, "episode_reward_terms": self._ep_terms,
        }

    def _reset_worlds(self, idx: np.ndarray) -> torch.Tensor:
        """Put worlds ``idx`` in their initial state; the observation of all worlds."""
        self.task.reset(self.sim, idx)
        s = self.task.state(self.sim, self._zero_action)
        self.task.commit(s, idx)
        keep = torch.ones(self.n_worlds, 1)
        keep[torch.from_numpy(idx)] = 0.0
        self._ep_reward = self._ep_reward * keep
        self._ep_terms = self._ep_terms * keep
        return self._observe(s)

    def _advance(self, action: torch.Tensor) -> tuple[TensorDictBase, np.ndarray]:
        """One control step of every world: the ``next`` tensordict and the done mask."""
        action = action.detach().numpy()
        task = self.task
        if task.assist is not None and task.assist.fade_s is not None:
            task.assist.fade_worlds(task.t * task.control_dt)
        unstable = self.sim.step(task.to_ctrl(action))
        task.t += 1
        task.after_step(self.sim)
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
        done = terminated | truncated
        # new tensors each step (no in-place update): earlier outputs stay as they were
        self._ep_reward = self._ep_reward + reward
        self._ep_terms = self._ep_terms + terms
        nxt = self._td({
            "observation": obs, "obs": self._groups(obs),
            "info": {"unstable": torch.from_numpy(unstable.copy())[:, None]},
            "reward": reward, "reward_terms": terms,
            "terminated": torch.from_numpy(terminated)[:, None],
            "truncated": torch.from_numpy(truncated)[:, None],
            "done": torch.from_numpy(done)[:, None],
            "step_count": torch.from_numpy(task.t.copy())[:, None],
            "is_init": torch.zeros(self.n_worlds, 1, dtype=torch.bool),
            "episode_reward": self._ep_reward, "episode_reward_terms": self._ep_terms,
        })
        return nxt, done

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        return self._advance(tensordict.get("action"))[0]

    def _step_and_maybe_reset(
        self, tensordict: TensorDictBase
    ) -> tuple[TensorDictBase, TensorDictBase]:
        """`EnvBase.step_and_maybe_reset` in one pass: step, `step_mdp`, and the reset of the
        done worlds written straight into the next root (TorchRL's generic path re-enters
        `_reset` through a masked merge and re-checks every key: `benchmarks/env_throughput.py`).
        Unlike that path it leaves the root's other entries (the last ``action``, a policy's
        recurrent or noise state) as they were for reset worlds: policies overwrite the
        action, and recurrent or OU state restarts from ``is_init``."""
        if tensordict.device != self.device or self._post_step_mdp_hooks is not None:
            return super()._step_and_maybe_reset(tensordict)  # what the fast path skips
        nxt, done = self._advance(tensordict.get("action"))
        tensordict.set("next", nxt)
        root = self._step_mdp(tensordict)
        if done.any():
            obs = self._reset_worlds(np.flatnonzero(done))
            m = torch.from_numpy(done)[:, None]
            obs = torch.where(m, obs, root.get("observation"))
            root.update(self._after_reset(obs, m.clone()))
        return tensordict, root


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
    cfg = validated(cfg)  # every default filled in, an unknown key refused
    n = int(cfg["num_worlds"] if n is None else n)
    return TASKS[name](cfg, load_task_body(cfg), n)


def _plain(cfg: DictConfig | Mapping[str, Any]) -> dict[str, Any]:
    if OmegaConf.is_config(cfg):
        return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]
    return dict(cfg)


def make_loco_env(
    cfg: DictConfig | Mapping[str, Any],
    seed: int | None = None,
    env_state: Mapping[str, Any] | None = None,
) -> MujocoBatchEnv:
    """`MujocoBatchEnv` of ``cfg.num_worlds`` worlds.

    The env counts steps (``step_count``), marks first steps (``is_init``) and sums
    ``reward`` into ``episode_reward`` and ``reward_terms`` into ``episode_reward_terms``
    (the per-term episode sums) itself - what TorchRL's StepCounter, InitTracker and
    RewardSum would do - so that no transform stands between the collector and the env's
    one-pass `step_and_maybe_reset` (OU exploration then needs no InitTracker either).
    ``env_state`` is accepted for the factory signature (the env has no transform state).
    """
    return MujocoBatchEnv(build_task(_plain(cfg)), seed=seed)
