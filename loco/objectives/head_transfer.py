"""Reuse a pretrained vector critic when reward terms change (paper 000 section 2.2).

Heads are matched by term name: kept terms copy their output rows (online and target
critics), new terms keep their fresh initialisation, removed terms are dropped; all other
critic and actor parameters are copied as they are. A term with weight 0 still trains its
head but does not move the actor (the loss handles that).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import torch
from torch import nn

from loco.objectives.sac_vec import VectorSACLoss


def _output_layer(module: nn.Module) -> str:
    """Dotted name of the last Linear layer of a critic (its rows are the heads)."""
    names = [n for n, m in module.named_modules() if isinstance(m, nn.Linear)]
    if not names:
        raise ValueError("critic has no Linear layer to hold reward heads")
    return names[-1]


def transfer_heads(
    loss: VectorSACLoss, state: Mapping[str, torch.Tensor], old_heads: Sequence[str] | None = None
) -> dict[str, list[str]]:
    """Load `state` (a VectorSACLoss state dict) into `loss`, matching heads by name.

    `old_heads` defaults to the names saved in the state dict. Returns which heads were
    kept, added and dropped.
    """
    if old_heads is None:
        old_heads = state["_extra_state"]["heads"]
    new_heads = loss.head_names()
    out_layer = _output_layer(loss.qvalue_network)
    own = loss.state_dict()
    heads_keys = (f"{out_layer}.weight", f"{out_layer}.bias")
    skip = ("weights", "_extra_state")  # the term weights follow this run's terms
    mismatched = [k for k, v in state.items() if k in own and torch.is_tensor(v)
                  and k not in skip and not k.endswith(heads_keys) and own[k].shape != v.shape]
    if mismatched:
        raise ValueError(
            f"pretrained critic/actor do not fit this model (observation or layer sizes "
            f"differ) for {mismatched[:5]}; only the reward heads may change."
        )
    merged = dict(own)
    for key, value in state.items():
        if key not in own or key in skip:
            continue
        if key.endswith(heads_keys) and "qvalue" in key:
            fresh = own[key].clone()
            for i, name in enumerate(new_heads):
                if name in old_heads:
                    fresh[:, i] = value[:, list(old_heads).index(name)]
            merged[key] = fresh
        else:
            merged[key] = value
    merged["_extra_state"] = loss.get_extra_state()
    loss.load_state_dict(merged)
    return {
        "kept": [h for h in new_heads if h in old_heads],
        "added": [h for h in new_heads if h not in old_heads],
        "dropped": [h for h in old_heads if h not in new_heads],
    }
