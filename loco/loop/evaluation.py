"""Deterministic evaluation episodes (the policy's mode, no exploration noise)."""

from __future__ import annotations

import torch
from tensordict.nn import TensorDictModuleBase
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type


def evaluate_policy(
    env: EnvBase, policy: TensorDictModuleBase, episodes: int, max_steps: int = 100_000
) -> dict[str, float]:
    """Run `episodes` episodes and return mean/std/min/max of return, the mean length and
    the share of episodes that ran to the step limit without being terminated (a fall or
    an early termination): e.g. the share that walked the whole episode."""
    returns, lengths, lasted = [], [], []
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        for _ in range(episodes):
            rollout = env.rollout(max_steps, policy, auto_cast_to_device=True)
            returns.append(float(rollout["next", "reward"].sum()))
            lengths.append(int(rollout.shape[-1]))
            ended = rollout.get(("next", "terminated"), None)
            lasted.append(ended is None or not bool(ended.any()))
    r = torch.tensor(returns)
    return {
        "eval_return": float(r.mean()),
        "eval_return_std": float(r.std()) if len(returns) > 1 else 0.0,
        "eval_return_min": float(r.min()),
        "eval_return_max": float(r.max()),
        "eval_length": sum(lengths) / len(lengths),
        "eval_lasted": sum(lasted) / len(lasted),
        "eval_episodes": float(episodes),
    }
