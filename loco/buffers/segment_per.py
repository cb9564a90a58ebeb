"""Segment-prioritised replay (paper 000 section 2.1, R2D2): overlapping segments of
consecutive transitions stored as items of TorchRL's TensorDictPrioritizedReplayBuffer.

The priority of a segment is set from its TD errors by the loss
(`loco.objectives.priority.segment_priority`); the priority exponent alpha and the
importance-sampling exponent beta anneal linearly over `anneal_updates` updates (TorchRL's
sampler re-transforms stored priorities when alpha changes).
"""

from __future__ import annotations

import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase
from torchrl.data import LazyTensorStorage, TensorDictPrioritizedReplayBuffer

from loco.buffers.segments import Segmenter


class SegmentReplayBuffer(TensorDictPrioritizedReplayBuffer):
    """`extend(rollout)` cuts `[T]`/`[N, T]` rollouts into segments; `sample()` is `[B, L]`."""

    def __init__(self, *, segmenter: Segmenter, schedule: dict[str, float], **kwargs):
        super().__init__(**kwargs)
        self.segmenter = segmenter
        self.schedule = schedule

    def extend(self, rollout: TensorDictBase, *args, **kwargs):
        segments = self.segmenter(rollout)
        if segments is None:
            return torch.zeros(0, dtype=torch.long)
        return super().extend(segments, *args, **kwargs)

    def anneal(self, updates: int) -> None:
        """Set alpha and beta for the given update count (linear, then constant)."""
        s = self.schedule
        frac = min(1.0, updates / max(1, s["anneal_updates"]))
        alpha = s["alpha_init"] + frac * (s["alpha_final"] - s["alpha_init"])
        beta = s["beta_init"] + frac * (s["beta_final"] - s["beta_init"])
        if abs(self.sampler.alpha - alpha) > 1e-6:
            self.sampler.alpha = alpha
        self.sampler.beta = beta

    def update_segment_priority(self, sample: TensorDictBase, key: str = "td_error") -> None:
        """Write the loss's per-segment priority (stored on every step) back to the tree."""
        self.update_priority(sample["index"][:, 0], sample[key][:, 0].detach())


def make_segment_buffer(cfg: DictConfig, device: torch.device) -> SegmentReplayBuffer:
    """`capacity` transitions' worth of segments of `segment_length` with `overlap`."""
    length, overlap = int(cfg.segment_length), int(cfg.overlap)
    stride = length - overlap
    schedule = {k: float(cfg[k]) for k in ("alpha_init", "alpha_final", "beta_init",
                                           "beta_final", "anneal_updates")}
    return SegmentReplayBuffer(
        segmenter=Segmenter(length, overlap),
        schedule=schedule,
        alpha=schedule["alpha_init"],
        beta=schedule["beta_init"],
        storage=LazyTensorStorage(max(1, int(cfg.capacity) // stride), device=device),
        batch_size=int(cfg.batch_size),
        priority_key="td_error",
    )
