"""Keep a fine-tuned actor near the actor it started from (not in paper 000).

    J_anchor = w * E_s KL(pi(.|s) || pi_0(.|s))

added to the actor's loss, on the states of each batch. pi_0 is a frozen copy of the
pretrained actor (`algo.pretrained`). A fine-tune that starts with an empty buffer fits its
critic to the narrow data of a good policy, and the critic's action gradient can walk the
actor off what it could do (KL-regularised fine-tuning; cf. the trust region of TRPO,
Schulman et al. 2015). The KL of the two tanh-squashed Gaussians is that of their Gaussians
(same bijection), so it is exact; `w` is in the actor loss's units (the weighted Q sum).
"""

from __future__ import annotations

import copy

import torch
from tensordict import TensorDictBase
from torch import nn

from loco.objectives.distill import gaussian_kl
from loco.objectives.sac_vec import VectorSACLoss


class ActorAnchor(nn.Module):
    """w * KL(pi || pi_0) on a batch's states; `pi_0` is a frozen copy of `actor` taken when
    this is built (build it after the pretrained weights are loaded)."""

    def __init__(self, actor: nn.Module, weight: float):
        super().__init__()
        if weight <= 0:
            raise ValueError(f"algo.anchor_weight={weight}: give a positive weight, or null "
                             "for no anchor")
        self.anchor = copy.deepcopy(actor)
        for p in self.anchor.parameters():
            p.requires_grad_(False)
        self.weight = float(weight)

    def kl(self, loss: VectorSACLoss, batch: TensorDictBase) -> torch.Tensor:
        """The mean KL(pi || pi_0) over the batch's states (nats, summed over actions)."""
        td = batch.select(*loss.actor_network.in_keys).reshape(-1)
        with torch.no_grad():
            ref = self.anchor.get_dist_params(td.clone(False))
        with loss.actor_network_params.to_module(loss.actor_network, preserve_module_state=False):
            out = loss.actor_network.get_dist_params(td.clone(False))
        return gaussian_kl(out["loc"], out["scale"], ref["loc"], ref["scale"]).mean()

    def forward(self, loss: VectorSACLoss, batch: TensorDictBase) -> torch.Tensor:
        """The anchor's term of the actor loss, w * KL."""
        return self.weight * self.kl(loss, batch)
