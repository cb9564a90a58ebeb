"""Single-world gymnasium envs over the same `Task` code (``loco/Stand-v0``, ``loco/Walk-v0``,
``loco/WalkPlanar-v0``, ``loco/AmputeeWalk-v0``), registered on ``import loco.envs``.

``gymnasium.make("loco/Walk-v0", difficulty=2)`` reads conf/env/walk.yaml and applies the
keyword overrides (any env config key, e.g. ``reward={"terms": {...}}``). The scalar reward
is the weighted sum of the terms; ``info["reward_terms"]`` holds the term vector and
``info["unstable"]`` flags a physics instability (the episode is then truncated).
"""

from __future__ import annotations

import copy
import functools
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

from loco.envs.sim import BatchSim
from loco.paths import conf_dir

GYM_IDS = {"loco/Stand-v0": "stand", "loco/Walk-v0": "walk", "loco/WalkPlanar-v0": "walk_planar",
           "loco/AmputeeWalk-v0": "amputee_walk"}


def load_env_config(name: str, **overrides: Any) -> dict[str, Any]:
    """The env config ``env=<name>`` composes (conf/env/<name>.yaml with its defaults list),
    or a plain YAML file's, with top-level keys replaced by ``overrides``."""
    if (conf_dir() / "env" / f"{name}.yaml").is_file():
        cfg = copy.deepcopy(_composed_env(name))
    else:
        cfg = yaml.safe_load(Path(name).read_text())
    cfg.update(overrides)
    return cfg


@functools.lru_cache(maxsize=32)
def _composed_env(name: str) -> dict[str, Any]:
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    from loco.loop.config import register_resolvers

    register_resolvers()
    if GlobalHydra.instance().is_initialized():  # inside a Hydra app: loco's conf/ is loaded
        cfg = compose("config", overrides=[f"env={name}"])
    else:
        with initialize_config_dir(str(conf_dir()), version_base="1.3"):
            cfg = compose("config", overrides=[f"env={name}"])
    return OmegaConf.to_container(cfg.env, resolve=True)


class LocoGymEnv(gym.Env):
    """One world of a loco task as a gymnasium env (see module docs)."""

    metadata = {"render_modes": []}

    def __init__(self, env: str = "stand", **overrides: Any) -> None:
        from loco.envs.mujoco_batch import build_task, drop_groups

        self.cfg = load_env_config(env, **overrides)
        self.task = build_task(self.cfg, n=1)
        drop_groups(self.task, self.task.cfg["obs_exclude"])
        self._norm = None
        if self.task.cfg["obs_norm"]:  # the batched env's statistics (loco.envs.obs_norm)
            from loco.envs.obs_norm import obs_norm_stats

            self._norm = obs_norm_stats(self.task.cfg)
        self.sim = BatchSim(self.task.model, 1, self.task.control_dt, self.task.fields,
                            max_qvel=float(self.task.cfg["max_qvel"]))
        self.reward_term_names = list(self.task.reward.names)
        self.reward_weights = self.task.reward.weights.copy()
        dim = self.task.obs_dim
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (dim,), np.float32)
        self.action_space = gym.spaces.Box(self.sim.ctrl_low.astype(np.float32),
                                           self.sim.ctrl_high.astype(np.float32))
        self._obs = np.zeros((1, dim), np.float32)
        self._terms = np.zeros((1, len(self.reward_term_names)), np.float32)

    def _observe(self, s) -> np.ndarray:
        start = 0
        for size, fn in self.task.groups.values():
            self._obs[:, start:start + size] = fn(s)
            start += size
        np.nan_to_num(self._obs, copy=False, nan=0.0, posinf=0.0, neginf=0.0)
        if self._norm is not None:
            return ((self._obs[0] - self._norm[0]) / self._norm[1]).astype(np.float32)
        return self._obs[0].copy()

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self.task.seed(seed)
        idx = np.zeros(1, int)
        self.task.reset(self.sim, idx)
        s = self.task.state(self.sim, np.zeros((1, self.sim.model.nu)))
        self.task.commit(s, idx)
        return self._observe(s), {}

    def step(self, action: np.ndarray):
        a = np.asarray(action, dtype=np.float64).reshape(1, -1)
        unstable = bool(self.sim.step(a)[0])
        task = self.task
        task.t += 1
        s = task.state(self.sim, a)
        obs = self._observe(s)
        task.reward.compute(s, self._terms)
        if unstable:
            self._terms[:] = 0.0
        reward = float(task.reward.scalar(self._terms)[0, 0])
        terminated = bool(task.terminated(s)[0]) and not unstable
        truncated = bool(task.t[0] >= task.episode_steps) or unstable
        task.commit(s)
        info = {"reward_terms": self._terms[0].copy(), "unstable": unstable}
        return obs, reward, terminated, truncated, info


def register_all() -> None:
    """Register the loco gymnasium ids (idempotent)."""
    for env_id, name in GYM_IDS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point="loco.envs.gym_task:LocoGymEnv",
                         kwargs={"env": name})
