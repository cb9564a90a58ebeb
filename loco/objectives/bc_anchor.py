"""Behaviour-cloning anchor for a deterministic actor (TD3+BC, Fujimoto & Gu 2021, Eq. 3):

    loss_actor = -alpha * Q(s, pi(s)) / mean|Q(s, pi(s))|,   loss_bc = mean (pi(s) - a)^2

with `a` the replay buffer's actions. The Q term is scale free, so where the critic's action
gradient is small next to |Q| the policy stays near the actions it was trained on instead of
following that gradient at the optimiser's full step size (Adam moves every weight by ~lr per
update whatever the gradient's size). Not in paper 004; on Stand it slowed, but did not stop,
the critic's gradient toppling a standing policy (benchmarks/results/ddpg_coord_stand_variants.md).
"""

from __future__ import annotations

from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase


def anchor_actor_loss(
    loss_td: TensorDictBase, actor: TensorDictModuleBase, batch: TensorDictBase, alpha: float
) -> TensorDictBase:
    """`loss_td` of DDPGLoss/TD3Loss with `loss_actor` rescaled and `loss_bc` added.

    ``loss_actor`` there is -mean Q(s, pi(s)); its magnitude stands for mean|Q| (exact when
    the values share a sign, as with Stand's positive rewards).
    """
    q_scale = loss_td["loss_actor"].detach().abs().clamp_min(1e-6)
    out = loss_td.clone(False)
    out["loss_actor"] = alpha * loss_td["loss_actor"] / q_scale
    action = actor(batch.select(*actor.in_keys).clone(False))["action"]
    out["loss_bc"] = (action - batch["action"]).pow(2).mean()
    return out
