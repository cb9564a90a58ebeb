"""Invertible value rescaling h(x) = sign(x)(sqrt(|x|+1) - 1) + eps x (R2D2, Pohlen et al.
2018), as TorchRL's SignedHyperbolicValueTransform; `None` means no rescaling."""

from __future__ import annotations

import torch
from torchrl.modules import SignedHyperbolicValueTransform


class IdentityTransform(torch.nn.Module):
    def forward(self, value: torch.Tensor) -> torch.Tensor:
        return value

    def inverse(self, value: torch.Tensor) -> torch.Tensor:
        return value


def value_transform(epsilon: float | None) -> torch.nn.Module:
    """h with `.inverse`; identity when epsilon is None or 0."""
    return SignedHyperbolicValueTransform(epsilon) if epsilon else IdentityTransform()
