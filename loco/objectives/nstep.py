"""n-step TD targets inside fixed-length segments (R2D2, used by paper 000 section 2).

A segment is `[B, L]` consecutive transitions of one episode, the valid ones first
(`mask`). Position t bootstraps after m_t = min(n, valid_len - t) steps:

    G_t = sum_{k<m_t} gamma^k (r_{t+k} + [k>=1] bonus_{t+k}) + gamma^m_t (1 - term) V_{t+m_t-1}

where V_j is the value of transition j's next state and `bonus` (e.g. SAC's entropy bonus
-alpha log pi(a|s_{t+k}) of a fresh action sample at that state) is paid only at
intermediate steps, so n=1 gives the one-step target exactly.
"""

from __future__ import annotations

import torch


def segment_nstep_targets(
    rewards: torch.Tensor,
    next_values: torch.Tensor,
    terminated: torch.Tensor,
    mask: torch.Tensor,
    gamma: float,
    n_steps: int,
    bonus: torch.Tensor | None = None,
) -> torch.Tensor:
    """n-step targets of shape `[B, L, H]` from per-step tensors.

    rewards, next_values, bonus: `[B, L, H]`; terminated, mask: `[B, L]` booleans. Steps past
    a segment's valid length get target 0 (they are masked out of the loss).
    """
    if n_steps < 1:
        raise ValueError(f"n_steps must be >= 1, got {n_steps}")
    B, L, _ = rewards.shape
    valid_len = mask.sum(1, keepdim=True)  # [B, 1]
    t = torch.arange(L, device=rewards.device).expand(B, L)
    m = torch.clamp(valid_len - t, min=0).clamp(max=n_steps)  # [B, L] steps used at t
    target = torch.zeros_like(rewards)
    discount = 1.0
    for k in range(n_steps):
        used = (k < m).unsqueeze(-1).to(rewards.dtype)  # step t+k is inside the n-step window
        idx = (t + k).clamp(max=L - 1)
        r_k = torch.gather(rewards, 1, idx.unsqueeze(-1).expand_as(rewards))
        if k >= 1 and bonus is not None:
            r_k = r_k + torch.gather(bonus, 1, idx.unsqueeze(-1).expand_as(bonus))
        target = target + discount * used * r_k
        discount *= gamma
    last = (t + m - 1).clamp(min=0)  # transition whose next state bootstraps
    v_last = torch.gather(next_values, 1, last.unsqueeze(-1).expand_as(next_values))
    term_last = torch.gather(terminated.to(rewards.dtype), 1, last)
    gamma_m = torch.pow(torch.as_tensor(gamma, dtype=rewards.dtype), m.to(rewards.dtype))
    boot = (gamma_m * (1 - term_last) * (m > 0)).unsqueeze(-1) * v_last
    return (target + boot) * mask.unsqueeze(-1)
