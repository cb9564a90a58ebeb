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
from collections.abc import Sequence

import torch
from torch import nn

from loco.models.mlp import mlp


class MiniObservers(nn.Module):
    """One MLP per observation group; returns the concatenated latents."""

    def __init__(self, group_dims: Sequence[int], latent: int, hidden: Sequence[int],
                 activation: str = "relu"):
        super().__init__()
        self.nets = nn.ModuleList(mlp(d, latent, hidden, activation) for d in group_dims)
        self.out_features = latent * len(group_dims)

    def forward(self, *groups: torch.Tensor) -> torch.Tensor:
        return torch.cat([torch.relu(net(g)) for net, g in zip(self.nets, groups)], -1)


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
        logits = self.coordinator(self.coord_observers(*groups))
        return torch.softmax(logits.unflatten(-1, (self.n_actions, len(self.units))), -1)

    def forward(self, *groups: torch.Tensor) -> torch.Tensor:
        if self.active is not None:
            return self.units[self.active](*groups)
        actions = torch.stack([unit(*groups) for unit in self.units], -1)
        return (self.weights(*groups) * actions).sum(-1)

    def add_unit(self, copy_from: int) -> int:
        """Pool expansion: a new policy starting as a copy of policy `copy_from`; the
        coordinator is rebuilt for K + 1 policies. Returns the new policy's index."""
        self.units.append(copy.deepcopy(self.units[copy_from]))
        device = next(self.parameters()).device
        self.coordinator = self._new_coordinator().to(device)
        return len(self.units) - 1

    def reset_coordinator(self) -> None:
        """A fresh coordination network (policy aggregation, section 2.3 stage 2)."""
        device = next(self.parameters()).device
        self.coordinator = self._new_coordinator().to(device)
        self.coord_observers = MiniObservers(
            self._unit_args["group_dims"], self._unit_args["latent"],
            self._unit_args["observer_hidden"], self.activation,
        ).to(device)
