"""TD3 (Fujimoto et al. 2018) with the actor's loss through the first critic alone.

TD3's actor ascends Q_1(s, pi(s)) (Algorithm 1). TorchRL's `TD3Loss` evaluates both twins
there and keeps the first; here only the first is evaluated, which gives the same loss and
gradients at half the critic work of the actor's step.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.objectives import TD3Loss as _TD3Loss


class TD3Loss(_TD3Loss):
    """TorchRL's `TD3Loss`; `actor_loss` runs the first critic only."""

    def actor_loss(self, tensordict: TensorDictBase) -> tuple[torch.Tensor, dict]:
        weights = self._maybe_get_priority_weight(tensordict)
        td = tensordict.select(*self.actor_network.in_keys, strict=False)
        with self.actor_network_params.to_module(self.actor_network,
                                                 preserve_module_state=False):
            td = self.actor_network(td)
        first = self._cached_detach_qvalue_network_params[0]
        with first.to_module(self.qvalue_network, preserve_module_state=False):
            td = self.qvalue_network(td.select(*self.qvalue_network.in_keys, strict=False))
        q = td.get(self.tensor_keys.state_action_value).squeeze(-1)
        loss = self._reduce_loss(-q, tensordict=tensordict, weights=weights)
        self._clear_weakrefs(tensordict, "actor_network_params", "qvalue_network_params",
                             "target_actor_network_params", "target_qvalue_network_params")
        # [1, batch]: TorchRL's layout (one row per evaluated critic)
        return loss, {"state_action_value_actor": q.detach().unsqueeze(0)}
