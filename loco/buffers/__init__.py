"""Replay buffer builders over TorchRL storages; `make_buffer` picks one by `buffer.builder`."""

from __future__ import annotations

import torch
from omegaconf import DictConfig
from torchrl.data import ReplayBuffer

from loco.imports import import_object


def make_buffer(buffer_cfg: DictConfig, device: torch.device) -> ReplayBuffer:
    """Build the buffer named by `buffer.builder` (defaults to the plain uniform buffer)."""
    builder = buffer_cfg.get("builder", "loco.buffers.plain:make_plain_buffer")
    return import_object(builder)(buffer_cfg, device)
