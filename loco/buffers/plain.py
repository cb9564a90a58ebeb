"""Uniform replay: TorchRL's TensorDictReplayBuffer over a LazyTensorStorage."""

from __future__ import annotations

import torch
from omegaconf import DictConfig
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer


def make_plain_buffer(cfg: DictConfig, device: torch.device) -> TensorDictReplayBuffer:
    """`capacity` transitions, sampled uniformly `batch_size` at a time, stored on `device`."""
    return TensorDictReplayBuffer(
        storage=LazyTensorStorage(int(cfg.capacity), device=device),
        batch_size=int(cfg.batch_size),
    )
