"""Uniform replay: TorchRL's TensorDictReplayBuffer over a LazyTensorStorage."""

from __future__ import annotations

import torch
from omegaconf import DictConfig
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from loco.buffers.nstep import FlattenTransitions, NStepTransitions


def make_plain_buffer(cfg: DictConfig, device: torch.device) -> TensorDictReplayBuffer:
    """`capacity` transitions, sampled uniformly `batch_size` at a time, stored on `device`.

    `extend` takes collector rollouts (`[N, T]` or `[T]`); with `n_steps > 1` each stored
    transition carries the discounted n-step reward and the state n steps later
    (`loco.buffers.nstep`), discounted at `gamma`.
    """
    n_steps = int(cfg.get("n_steps", 1))
    if n_steps < 1:
        raise ValueError(f"buffer.n_steps={n_steps}: use 1 (one-step TD) or more.")
    transform = (NStepTransitions(n_steps, float(cfg.gamma)) if n_steps > 1
                 else FlattenTransitions())
    return TensorDictReplayBuffer(
        storage=LazyTensorStorage(int(cfg.capacity), device=device),
        batch_size=int(cfg.batch_size), transform=transform,
    )
