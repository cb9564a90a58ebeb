"""Mini-observer / multi-policy / coordination actor of paper 004 (Figure 1, section 2.2).

- mini-observers: one small MLP per observation group, each encoding its group to a
  latent; the latents are concatenated;
- K policy networks map the latent to a full action inside the action bounds;
- a coordination network maps the state to per-actuator weights over the K policies
  (softmax over K for each actuator); the action is sum_k w_k a_k.

Each policy owns its mini-observers (a `PolicyUnit`), so policies trained separately in
stage 1 keep their encoders when aggregated; the coordinator has its own observers. With
`active = k` the actor is policy k alone (policy-training stage).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence

import torch
from torch import nn

from loco.models.mlp import mlp


class MiniObservers(nn.Module):
    """One MLP per observation group (group g -> hidden -> latent, ReLU on the latent);
    returns the concatenated latents.

    The G MLPs run together as batched matmuls (`torch.baddbmm` over groups), groups padded
    to the widest one with zero inputs (padded weights get no gradient): one call per layer
    instead of G small MLPs, which were most of the actor's cost. Each group's weights
    start like an `nn.Linear` of its own fan-in.
    """

    def __init__(self, group_dims: Sequence[int], latent: int, hidden: Sequence[int],
                 activation: str = "relu"):
        super().__init__()
        from loco.models.mlp import ACTIVATIONS

        if activation not in ACTIVATIONS:
            raise ValueError(f"activation={activation!r}: choose one of {sorted(ACTIVATIONS)}.")
        dims = [int(d) for d in group_dims]
        n, width = len(dims), max(dims)
        # column of the concatenated input feeding (group, slot); `total` = a zero column
        total, index, start = sum(dims), [], 0
        for d in dims:
            index.append(list(range(start, start + d)) + [total] * (width - d))
            start += d
        self.register_buffer("index", torch.tensor(index).flatten(), persistent=False)
        self.n_groups, self.width = n, width
        sizes = [width] + [int(h) for h in hidden] + [int(latent)]
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for i in range(len(sizes) - 1):
            fan_in = torch.tensor(dims if i == 0 else [sizes[i]] * n, dtype=torch.float32)
            bound = fan_in.rsqrt().view(n, 1, 1)
            w = (torch.rand(n, sizes[i], sizes[i + 1]) * 2 - 1) * bound
            if i == 0:  # padded input rows: zero weights (and zero inputs, so zero grads)
                for g, d in enumerate(dims):
                    w[g, d:] = 0.0
            self.weights.append(nn.Parameter(w))
            self.biases.append(nn.Parameter((torch.rand(n, 1, sizes[i + 1]) * 2 - 1) * bound))
        self.act = ACTIVATIONS[activation]()
        self.out_features = int(latent) * n

    def forward(self, *groups: torch.Tensor) -> torch.Tensor:
        x = torch.cat(groups, -1)
        lead = x.shape[:-1]
        x = x.reshape(-1, x.shape[-1])
        x = torch.cat([x, x.new_zeros(x.shape[0], 1)], -1).index_select(1, self.index)
        h = x.view(-1, self.n_groups, self.width).transpose(0, 1)  # [G, B, width]
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            h = torch.baddbmm(b, h, w)
            h = self.act(h) if i < last else torch.relu(h)
        return h.transpose(0, 1).reshape(*lead, self.out_features)


class PolicyUnit(nn.Module):
    """Mini-observers + one policy network -> action in [low, high] (sigmoid squash)."""

    def __init__(self, group_dims: Sequence[int], n_actions: int, low: torch.Tensor,
                 high: torch.Tensor, latent: int, observer_hidden: Sequence[int],
                 policy_hidden: Sequence[int], activation: str = "relu"):
        super().__init__()
        self.observers = MiniObservers(group_dims, latent, observer_hidden, activation)
        self.policy = mlp(self.observers.out_features, n_actions, policy_hidden, activation)
        self.register_buffer("low", low.clone())
        self.register_buffer("high", high.clone())

    def forward(self, *groups: torch.Tensor) -> torch.Tensor:
        raw = self.policy(self.observers(*groups))
        return self.low + (self.high - self.low) * torch.sigmoid(raw)

    @torch.no_grad()
    def start_at(self, action: torch.Tensor, weight_scale: float = 0.01) -> None:
        """Make the untrained unit output ~``action`` whatever it observes: the output
        layer's bias at the sigmoid's inverse of it, its weights scaled by ``weight_scale``
        (kept non-zero so gradients reach the hidden layers)."""
        head = [m for m in self.policy.modules() if isinstance(m, nn.Linear)][-1]
        if action.shape != head.bias.shape:
            raise ValueError(f"initial action has shape {tuple(action.shape)}, the policy "
                             f"outputs {tuple(head.bias.shape)}")
        u = ((action - self.low) / (self.high - self.low)).clamp(0.02, 0.98)
        head.bias.copy_(torch.log(u / (1 - u)))
        head.weight.mul_(weight_scale)


class CoordinatedActor(nn.Module):
    """K policy units mixed per actuator by a coordination network (paper 004 Figure 1)."""

    def __init__(self, group_dims: Sequence[int], n_actions: int, low: torch.Tensor,
                 high: torch.Tensor, n_policies: int = 2, latent: int = 16,
                 observer_hidden: Sequence[int] = (32,), policy_hidden: Sequence[int] = (64, 64),
                 coord_hidden: Sequence[int] = (64,), activation: str = "relu"):
        super().__init__()
        self.n_actions = n_actions
        self._unit_args = dict(group_dims=list(group_dims), n_actions=n_actions, low=low,
                               high=high, latent=latent, observer_hidden=list(observer_hidden),
                               policy_hidden=list(policy_hidden), activation=activation)
        self.units = nn.ModuleList(PolicyUnit(**self._unit_args) for _ in range(n_policies))
        self.coord_observers = MiniObservers(group_dims, latent, observer_hidden, activation)
        self.coord_hidden, self.activation = list(coord_hidden), activation
        self.coordinator = self._new_coordinator()
        self.active: int | None = None

    def _new_coordinator(self) -> nn.Module:
        return mlp(self.coord_observers.out_features, self.n_actions * len(self.units),
                   self.coord_hidden, self.activation)

    def weights(self, *groups: torch.Tensor) -> torch.Tensor:
        """Per-actuator mixing weights `[..., n_actions, K]` (softmax over K)."""
        return self._weights_kn(*groups).transpose(-1, -2)

    def _weights_kn(self, *groups: torch.Tensor) -> torch.Tensor:
        # laid out [..., K, n_actions]: softmax over a non-last dim of size K is ~6x faster
        # on CPU than over a last dim of size K
        logits = self.coordinator(self.coord_observers(*groups))
        return torch.softmax(logits.unflatten(-1, (len(self.units), self.n_actions)), -2)

    def forward(self, *groups: torch.Tensor) -> torch.Tensor:
        if self.active is not None:
            return self.units[self.active](*groups)
        actions = torch.stack([unit(*groups) for unit in self.units], -2)
        return (self._weights_kn(*groups) * actions).sum(-2)

    def add_unit(self, copy_from: int, widen: bool = False) -> int:
        """Pool expansion: a new policy starting as a copy of policy `copy_from`. The
        coordinator is rebuilt for K + 1 policies, or with `widen` grown so that the actor's
        output does not change: the new policy's logits copy `copy_from`'s, both lowered by
        log 2, so the two identical policies share its old weight and the others keep theirs
        (paper 004 section 2.3: the copy "protects the previously trained policies").
        Returns the new policy's index."""
        self.units.append(copy.deepcopy(self.units[copy_from]))
        device = next(self.parameters()).device
        if widen:
            self.coordinator = self._widened_coordinator(copy_from).to(device)
        else:
            self.coordinator = self._new_coordinator().to(device)
        return len(self.units) - 1

    @torch.no_grad()
    def _widened_coordinator(self, copy_from: int) -> nn.Module:
        new = copy.deepcopy(self.coordinator)  # every layer but the head keeps its weights
        head = [m for m in new.modules() if isinstance(m, nn.Linear)][-1]
        n = self.n_actions
        src = slice(copy_from * n, (copy_from + 1) * n)
        w = torch.cat([head.weight, head.weight[src]], 0)
        b = torch.cat([head.bias, head.bias[src]], 0)
        b[src] -= math.log(2.0)
        b[-n:] -= math.log(2.0)
        head.weight, head.bias = nn.Parameter(w), nn.Parameter(b)
        head.out_features = w.shape[0]
        return new

    def reset_coordinator(self) -> None:
        """A fresh coordination network (policy aggregation, section 2.3 stage 2)."""
        device = next(self.parameters()).device
        self.coordinator = self._new_coordinator().to(device)
        self.coord_observers = MiniObservers(
            self._unit_args["group_dims"], self._unit_args["latent"],
            self._unit_args["observer_hidden"], self.activation,
        ).to(device)
