"""Residual LayerNorm MLP (paper 000 section 3: 4 layers, hidden 256, LayerNorm before the
activation, residual connections)."""

from __future__ import annotations

import torch
from torch import nn


class ResidualMLP(nn.Module):
    """Linear-LN-act, then (depth - 2) blocks h + act(LN(Linear(h))), then a linear head."""

    def __init__(self, in_features: int, out_features: int, hidden: int = 256, depth: int = 4,
                 activation: type[nn.Module] = nn.ReLU, layer_norm: bool = True):
        super().__init__()
        if depth < 2:
            raise ValueError(f"depth must be >= 2 (input and output layers), got {depth}")

        def block(i: int) -> nn.Sequential:
            norm = nn.LayerNorm(hidden) if layer_norm else nn.Identity()
            return nn.Sequential(nn.Linear(i, hidden), norm, activation())

        self.inp = block(in_features)
        self.blocks = nn.ModuleList(block(hidden) for _ in range(depth - 2))
        self.out = nn.Linear(hidden, out_features)

    def forward(self, *inputs: torch.Tensor) -> torch.Tensor:
        """Inputs (e.g. observation and action) are concatenated on the last dim."""
        h = self.inp(torch.cat(inputs, -1) if len(inputs) > 1 else inputs[0])
        for b in self.blocks:
            h = h + b(h)
        return self.out(h)
