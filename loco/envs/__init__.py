"""Environment factory: `make_env(env_cfg)` builds the TorchRL env named by `env.factory`.

Every factory takes the env config, a seed and an optional `env_state` (the state dict of
the env's transforms, e.g. observation-normalisation statistics, so that worker processes
and resumed runs use the same statistics) and returns a TorchRL `EnvBase`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from omegaconf import DictConfig, OmegaConf

from loco.imports import import_object

if TYPE_CHECKING:  # (imported by the configs' schemas, which need no torch)
    from torchrl.envs import EnvBase


def _register_gym_ids() -> None:
    from loco.envs.gym_task import register_all

    register_all()


def make_env(
    env_cfg: DictConfig | Mapping[str, Any],
    seed: int | None = None,
    env_state: Mapping[str, Any] | None = None,
    curricula: Mapping[str, Mapping[str, Any]] | None = None,
) -> EnvBase:
    """Build the env described by `env_cfg` (its `factory` key names the builder);
    `curricula` (name -> state) continues its task's self-paced schedules
    (`loco.envs.curriculum`), as a resumed run's training env does."""
    cfg = OmegaConf.create(dict(env_cfg)) if not isinstance(env_cfg, DictConfig) else env_cfg
    if "factory" not in cfg:
        raise KeyError("env config has no `factory` key (e.g. loco.envs.gym:make_gym_env).")
    factory = import_object(cfg.factory)
    env = factory(cfg, seed=seed, env_state=env_state)
    if curricula:
        from loco.envs.curriculum import load_curricula

        load_curricula(env, curricula)
    return env


def env_state(env: EnvBase) -> dict[str, Any]:
    """The transform state to ship to workers and checkpoints (empty without transforms)."""
    transform = getattr(env, "transform", None)
    return dict(transform.state_dict()) if transform is not None else {}


_register_gym_ids()  # loco/Stand-v0, loco/Walk-v0, loco/WalkPlanar-v0, loco/AmputeeWalk-v0
