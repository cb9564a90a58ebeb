"""Any gymnasium id as a TorchRL env with loco's standard transforms.

Transforms: DoubleToFloat, StepCounter (episode length), RewardSum (episode return), and
optionally ObservationNorm with statistics from random steps.
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import torch
from omegaconf import DictConfig, OmegaConf
from torchrl.envs import (
    Compose,
    DoubleToFloat,
    EnvBase,
    GymEnv,
    ObservationNorm,
    RewardSum,
    StepCounter,
    TransformedEnv,
)


def check_gym_id(env_id: str) -> None:
    """Raise ValueError with close matches when `env_id` is not registered."""
    try:
        gym.spec(env_id)
    except gym.error.Error as err:
        close = difflib.get_close_matches(env_id, list(gym.registry.keys()), n=5, cutoff=0.5)
        hint = f" Did you mean: {', '.join(close)}?" if close else ""
        raise ValueError(
            f"env.id={env_id!r} is not a registered gymnasium environment ({err}).{hint}"
        ) from None


def make_gym_env(
    cfg: DictConfig, seed: int | None = None, env_state: Mapping[str, Any] | None = None
) -> EnvBase:
    """Build `GymEnv(cfg.id)` with the standard transforms; see conf/env/gym.yaml."""
    check_gym_id(cfg.id)
    raw = cfg.get("kwargs") or {}
    kwargs = dict(OmegaConf.to_container(raw, resolve=True) if OmegaConf.is_config(raw) else raw)
    if cfg.get("max_episode_steps"):
        kwargs["max_episode_steps"] = int(cfg.max_episode_steps)
    base = GymEnv(cfg.id, device="cpu", **kwargs)
    if "observation" not in base.observation_spec.keys():
        raise ValueError(
            f"{cfg.id} has observation keys {list(base.observation_spec.keys())}; env=gym "
            "expects a single Box observation (`observation`)."
        )
    transforms = [DoubleToFloat(), StepCounter(), RewardSum()]
    norm = None
    if cfg.get("obs_norm", False):
        shape = base.observation_spec["observation"].shape
        norm = ObservationNorm(
            loc=torch.zeros(shape), scale=torch.ones(shape), in_keys=["observation"],
            standard_normal=True,
        )
        transforms.append(norm)
    env = TransformedEnv(base, Compose(*transforms))
    if seed is not None:
        env.set_seed(int(seed))
    if norm is not None:
        if env_state:
            env.transform.load_state_dict(dict(env_state))
        else:
            _init_obs_norm(env, norm, int(cfg.get("obs_norm_steps", 1000)))
    return env


def _init_obs_norm(env: TransformedEnv, norm: ObservationNorm, steps: int) -> None:
    """Set loc/scale from `steps` random-action frames (collected with identity stats)."""
    obs = env.rollout(steps, break_when_any_done=False)["observation"]
    norm.loc.copy_(obs.mean(0))
    norm.scale.copy_(obs.std(0).clamp_min(1e-4))
