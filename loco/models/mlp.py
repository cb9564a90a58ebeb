"""Plain MLPs (optionally LayerNorm) from config values."""

from __future__ import annotations

from collections.abc import Sequence

from torch import nn
from torchrl.modules import MLP

ACTIVATIONS = {"relu": nn.ReLU, "tanh": nn.Tanh, "elu": nn.ELU, "gelu": nn.GELU, "silu": nn.SiLU}


def mlp(
    in_features: int,
    out_features: int,
    hidden: Sequence[int],
    activation: str = "relu",
    layer_norm: bool = False,
    residual: bool = False,
) -> nn.Module:
    """Linear(-LayerNorm)-activation blocks then a linear head; `residual` needs equal widths."""
    if activation not in ACTIVATIONS:
        raise ValueError(f"activation={activation!r}: choose one of {sorted(ACTIVATIONS)}.")
    if residual:
        from loco.models.residual import ResidualMLP

        widths = set(hidden)
        if len(widths) != 1:
            raise ValueError(f"residual MLP needs equal hidden widths, got {list(hidden)}")
        return ResidualMLP(in_features, out_features, widths.pop(), len(hidden) + 1,
                           ACTIVATIONS[activation], layer_norm)
    return MLP(
        in_features=in_features,
        out_features=out_features,
        num_cells=list(hidden),
        activation_class=ACTIVATIONS[activation],
        norm_class=nn.LayerNorm if layer_norm else None,
        norm_kwargs=[{"normalized_shape": h} for h in hidden] if layer_norm else None,
    )
