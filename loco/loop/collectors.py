"""TorchRL collectors chosen by `collector.name`: sync (one process), multi / multi_async
(processes) or ray (Ray actors, possibly on other machines; see `loco.loop.ray_collector`)."""

from __future__ import annotations

from collections.abc import Callable

import torch
from omegaconf import DictConfig
from tensordict.nn import TensorDictModuleBase
from torchrl.collectors import BaseCollector, Collector, MultiAsyncCollector, MultiSyncCollector
from torchrl.envs import EnvBase
from torchrl.weight_update import SharedMemWeightSyncScheme


def make_collector(
    cfg: DictConfig,
    env_fn: Callable[[], EnvBase],
    policy: TensorDictModuleBase,
    frames_done: int,
    device: torch.device,
    random_frames: int = 0,
) -> BaseCollector:
    """Collector for the frames still to go (`total_frames - frames_done`).

    `random_frames` (off-policy warm-up) counts from the start of the run, so a resumed run
    does not repeat it.
    """
    remaining = int(cfg.total_frames) - int(frames_done)
    if remaining <= 0:
        raise ValueError(f"nothing to collect: total_frames={cfg.total_frames} already reached.")
    if int(cfg.total_frames) % int(cfg.frames_per_batch):
        raise ValueError(
            f"total_frames={cfg.total_frames} is not a multiple of frames_per_batch="
            f"{cfg.frames_per_batch}; the collector would overshoot. Round total_frames."
        )
    kwargs = dict(
        frames_per_batch=int(cfg.frames_per_batch),
        total_frames=remaining,
        init_random_frames=max(0, int(random_frames) - int(frames_done)) or None,
        policy_device=device,
        env_device="cpu",
        storing_device=device,
        auto_register_policy_transforms=True,  # e.g. InitTracker for OU exploration
    )
    name = cfg.collector.name
    workers = int(cfg.collector.get("num_workers", 1))
    if name == "multi_async" and int((cfg.get("buffer") or {}).get("n_steps", 1)) > 1:
        raise ValueError("buffer.n_steps > 1 joins consecutive batches per world, which "
                         "collector=multi_async interleaves across workers; use "
                         "collector=multi, sync or ray, or buffer.n_steps=1.")
    if name == "ray":  # Ray is imported there, only when chosen
        from loco.loop.ray_collector import make_ray_collector

        collector = make_ray_collector(
            cfg, env_fn, policy, frames_per_batch=kwargs["frames_per_batch"],
            total_frames=remaining, init_random_frames=kwargs["init_random_frames"] or 0,
            device=device, collector_kwargs={"auto_register_policy_transforms": True},
        )
    elif name == "sync":
        collector = Collector(env_fn, policy, **kwargs)
    elif name in ("multi", "multi_async"):
        cls = MultiSyncCollector if name == "multi" else MultiAsyncCollector
        # atomic: workers act with the weights of the last update_policy_weights_() call,
        # never a half-updated mix while the optimiser steps.
        schemes = {"policy": SharedMemWeightSyncScheme(atomic=True)}
        collector = cls([env_fn] * workers, policy, weight_sync_schemes=schemes, **kwargs)
    else:
        raise ValueError(f"collector.name={name!r}: choose sync, multi, multi_async or ray.")
    collector.set_seed(int(cfg.seed) + int(frames_done))
    return collector
