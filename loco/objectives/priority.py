"""Segment priority of R2D2 (Kapturowski et al. 2019), used by paper 000's replay."""

from __future__ import annotations

import torch


def segment_priority(td_error: torch.Tensor, mask: torch.Tensor, eta: float = 0.9) -> torch.Tensor:
    """p = eta * max_t |delta_t| + (1 - eta) * mean_t |delta_t| over each segment's valid steps.

    td_error, mask: `[B, L]`; returns `[B]`.
    """
    err = td_error.abs() * mask
    mean = err.sum(1) / mask.sum(1).clamp_min(1)
    return eta * err.max(1)[0] + (1 - eta) * mean
