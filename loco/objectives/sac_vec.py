"""Vector-reward SAC (paper 000 section 2.2, Eq. 7-9 and 16).

The twin critics output one Q per reward term (plus, by default, one for the entropy
bonus, Eq. 16). Each head's TD target uses its own reward coordinate (n-step inside a
segment, optionally value-rescaled); the critic loss sums over heads and twins; the actor
maximises sum_i w_i Q_i (+ Q_entropy) - alpha log pi (Eq. 8). With one term, weight 1, no
entropy head, n = 1 and no rescaling this is exactly TorchRL's `SACLoss` (tested).

Built on `SACLoss` for its functional parameters, twin-critic vmap, target parameters
(`SoftUpdate` works unchanged) and temperature tuning; only the targets, the critic loss
and the actor objective are replaced.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.objectives import SACLoss
from torchrl.objectives.sac import compute_rsample_log_prob
from torchrl.objectives.utils import distance_loss

from loco.objectives.nstep import segment_nstep_targets
from loco.objectives.priority import segment_priority
from loco.objectives.value_rescale import value_transform


class VectorSACLoss(SACLoss):
    """SAC over a reward vector; batches are `[B]` transitions or `[B, L]` segments."""

    def __init__(
        self,
        actor_network,
        qvalue_network,
        *,
        term_names: Sequence[str],
        weights: Sequence[float],
        entropy_head: bool = True,
        n_steps: int = 1,
        gamma: float = 0.99,
        value_rescale_eps: float | None = None,
        priority_eta: float = 0.9,
        reward_key: str = "reward_terms",
        **sac_kwargs,
    ) -> None:
        if len(term_names) != len(weights):
            raise ValueError(f"{len(term_names)} reward terms but {len(weights)} weights.")
        super().__init__(actor_network, qvalue_network, **sac_kwargs)
        self.term_names = list(term_names)
        self.register_buffer("weights", torch.as_tensor(list(weights), dtype=torch.float32))
        self.entropy_head = bool(entropy_head)
        self.n_steps = int(n_steps)
        self.discount = float(gamma)
        self.h = value_transform(value_rescale_eps)
        self.priority_eta = float(priority_eta)
        self.reward_key = reward_key

    @property
    def n_heads(self) -> int:
        """Critic outputs: one per term, plus the entropy head."""
        return len(self.term_names) + int(self.entropy_head)

    def head_names(self) -> list[str]:
        return self.term_names + (["entropy"] if self.entropy_head else [])

    def get_extra_state(self) -> dict:
        """Head names travel with the state dict, so a later run can match them by name."""
        return {"heads": self.head_names()}

    def set_extra_state(self, state: dict) -> None:
        if list(state.get("heads", [])) != self.head_names():
            raise ValueError(
                f"checkpoint critic heads {state.get('heads')} differ from this run's "
                f"{self.head_names()}; load it with algo.pretrained=<run dir> to match by name."
            )

    def _q(self, td: TensorDictBase, params: TensorDictBase) -> torch.Tensor:
        """All twin critics on `td`: `[num_qvalue_nets, batch, n_heads]`."""
        td = td.select(*self.qvalue_network.in_keys, strict=False)
        return self._vmap_qnetworkN0(td, params).get(self.tensor_keys.state_action_value)

    def _entropy_to_heads(self, q: torch.Tensor, entropy: torch.Tensor) -> torch.Tensor:
        """Add an entropy bonus to the entropy head, or to every head without one."""
        if self.entropy_head:
            return torch.cat([q[..., :-1], q[..., -1:] + entropy.unsqueeze(-1)], -1)
        return q + entropy.unsqueeze(-1)

    def _policy_sample(self, td: TensorDictBase) -> tuple[torch.Tensor, torch.Tensor]:
        """A reparameterised action and its log-prob from the actor's current parameters."""
        with set_exploration_type(ExplorationType.RANDOM), self.actor_network_params.to_module(
            self.actor_network, preserve_module_state=False
        ):
            return compute_rsample_log_prob(self.actor_network.get_dist(td))

    @torch.no_grad()
    def _bootstrap(self, flat: TensorDictBase) -> torch.Tensor:
        """`[B * L, n_heads]`: the smaller target twin's Q at each next state under a fresh
        action (value-rescaling undone), its entropy bonus added."""
        next_td = flat.get("next").copy()
        next_action, next_log_prob = self._policy_sample(next_td)
        next_td.set(self.tensor_keys.action, next_action)
        q_next = self.h.inverse(self._q(next_td, self.target_qvalue_network_params)).min(0)[0]
        return self._entropy_to_heads(q_next, -self._alpha * next_log_prob.reshape(-1))

    @torch.no_grad()
    def _targets(self, flat: TensorDictBase, mask: torch.Tensor,
                 boot: torch.Tensor | None = None,
                 state_log_prob: torch.Tensor | None = None) -> torch.Tensor:
        """Per-head (n-step, rescaled) TD targets `[B * L, n_heads]` from `_bootstrap` values
        and, for the intermediate steps' entropy bonus (n > 1), the actor's log-prob of a
        fresh action at each segment state; each is drawn here if not given."""
        B, L = mask.shape
        alpha = self._alpha
        boot = self._bootstrap(flat) if boot is None else boot
        if self.n_steps == 1:  # no intermediate states
            state_log_prob = None
        elif state_log_prob is None:  # a fresh sample, not the stored action's log-prob: that
            # diverges at a saturated (0/1) excitation
            state_log_prob = self._policy_sample(flat)[1]
        rewards = flat.get(("next", self.reward_key)).reshape(B * L, -1).to(boot.dtype)
        if rewards.shape[-1] != len(self.term_names):
            raise ValueError(
                f"batch key ('next', {self.reward_key!r}) has {rewards.shape[-1]} terms, the "
                f"loss was built for {len(self.term_names)} ({self.term_names})."
            )
        if self.entropy_head:
            rewards = torch.cat([rewards, torch.zeros_like(rewards[:, :1])], -1)
        bonus = None
        if state_log_prob is not None:
            bonus = self._entropy_to_heads(torch.zeros_like(boot),
                                           -alpha * state_log_prob.reshape(-1))
            bonus = bonus.view(B, L, -1)
        terminated = flat.get(("next", self.tensor_keys.terminated)).reshape(B, L)
        returns = segment_nstep_targets(
            rewards.view(B, L, -1), boot.view(B, L, -1), terminated, mask, self.discount,
            self.n_steps, bonus,
        )
        return self.h(returns)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        seg = tensordict if tensordict.ndim == 2 else tensordict.unsqueeze(1)
        B, L = seg.shape
        mask = seg.get("mask", None)
        mask = torch.ones(B, L, dtype=torch.bool, device=seg.device) if mask is None \
            else mask.reshape(B, L).bool()
        flat = seg.reshape(-1)
        weights = self._maybe_get_priority_weight(tensordict)
        if weights is not None:  # per segment ([B] or expanded to [B, L]) or per transition
            weights = weights.reshape(B, L) if weights.numel() == B * L else weights.view(B, 1)
        step_w = mask.float() * (1.0 if weights is None else weights)
        norm = mask.sum().clamp_min(1)

        # Critic: every head and twin regresses on its own (rescaled, n-step) target. The
        # actor's sample at the segment states serves the actor loss below and, detached, the
        # intermediate steps' entropy bonus (one actor pass instead of two; drawn after the
        # next states' sample, as SACLoss does).
        boot = self._bootstrap(flat)
        action, log_prob = self._policy_sample(flat)
        target = self._targets(flat, mask, boot, log_prob.detach())
        pred = self._q(flat, self.qvalue_network_params).view(-1, B, L, self.n_heads)
        per_step = distance_loss(pred, target.expand_as(pred), self.loss_function).sum(-1).sum(0)
        loss_qvalue = (per_step * step_w).sum() / norm
        td_error = (pred - target).abs().detach().sum(-1).max(0)[0] * mask
        priority = segment_priority(td_error, mask, self.priority_eta)
        # Segment priority eta * max|delta| + (1 - eta) * mean|delta| (R2D2), set on every
        # step of the segment like TorchRL's sampled `index`; per transition for flat batches.
        tensordict.set(
            self.tensor_keys.priority,
            priority.unsqueeze(1).expand(B, L) if tensordict.ndim == 2 else td_error.squeeze(1),
        )

        # Actor (Eq. 8): maximise w . Q (+ Q_entropy) - alpha log pi, critics detached.
        q_in = flat.select(*self.qvalue_network.in_keys, strict=False)
        q_in.set(self.tensor_keys.action, action)
        q = self.h.inverse(self._q(q_in, self.qvalue_network_params.detach())).min(0)[0]
        n_terms = len(self.term_names)
        value = (q[:, :n_terms] * self.weights).sum(-1)
        if self.entropy_head:
            value = value + q[:, -1]
        log_prob = log_prob.reshape(-1)
        loss_actor = ((self._alpha * log_prob - value).view(B, L) * step_w).sum() / norm
        # detached, as in SACLoss: the temperature's loss must not reach the actor (with it
        # attached, -log(alpha) * log pi pushed the actor to maximum entropy, |log alpha| ~ 5)
        loss_alpha = (self._alpha_loss(log_prob.detach()).view(B, L) * step_w).sum() / norm

        out = {
            "loss_actor": loss_actor,
            "loss_qvalue": loss_qvalue,
            "loss_alpha": loss_alpha,
            "alpha": self._alpha,
            "entropy": -log_prob.detach().mean(),
        }
        q_mean = pred.detach().mean((0, 1, 2))
        for i, name in enumerate(self.head_names()):
            out[f"q_{name}"] = q_mean[i]
        return TensorDict(out, batch_size=[])
