"""Fixed observation normalisation for the loco tasks (``env.obs_norm=true``; not in the
papers): per-feature mean and std of the observation under uniform random excitations.

The L2M body state mixes scales: muscle fibre velocities of the short ankle muscles reach
+-60 optimal lengths/s while angles are ~0.1 rad, so unnormalised they dominate the first
layer of every network. The statistics depend only on the env config (a fixed seed, its
own worlds), so every collector worker and every resumed run computes the same ones
without shipping state; they are cached per process.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from functools import lru_cache
from typing import Any

import numpy as np

STATS_SEED = 20_190_601  # fixed: the statistics are a property of the task, not the run
STATS_WORLDS = 16


def obs_norm_stats(cfg: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """(loc, scale) [obs_dim] from ``cfg.obs_norm_steps`` (default 200) control steps of
    ``STATS_WORLDS`` worlds with uniform random actions; scale is clamped at 1e-3 so that
    constant features stay finite."""
    key = json.dumps({k: v for k, v in dict(cfg).items() if k not in ("num_worlds", "obs_norm")},
                     sort_keys=True, default=str)
    loc, scale = _stats(key)
    return loc.copy(), scale.copy()


@lru_cache(maxsize=8)
def _stats(key: str) -> tuple[np.ndarray, np.ndarray]:
    import torch

    from loco.envs.mujoco_batch import MujocoBatchEnv, build_task

    cfg = json.loads(key) | {"num_worlds": STATS_WORLDS, "obs_norm": False}
    env = MujocoBatchEnv(build_task(cfg), seed=STATS_SEED)
    rng = np.random.default_rng(STATS_SEED)
    low, high = env.sim.ctrl_low, env.sim.ctrl_high
    obs = [env.reset()["observation"].numpy().copy()]
    for _ in range(int(cfg["obs_norm_steps"])):
        action = torch.as_tensor(rng.uniform(low, high, (STATS_WORLDS, len(low))),
                                 dtype=torch.float32)
        nxt, done = env._advance(action)
        obs.append(nxt["observation"].numpy().copy())
        if done.any():
            env._reset_worlds(np.flatnonzero(done))
    x = np.concatenate(obs)
    return x.mean(0), np.maximum(x.std(0), 1e-3)
