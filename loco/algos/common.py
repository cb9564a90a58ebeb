"""Small pieces every recipe's update step uses: spec lookups, one optimiser step, loss means."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import torch
from tensordict import TensorDictBase
from torchrl.data import TensorSpec
from torchrl.envs import EnvBase

from loco.loop.guards import check_losses_finite
from loco.loop.run import Run


def obs_dim(env: EnvBase, key: str = "observation") -> int:
    return int(env.observation_spec[key].shape[-1])


def action_spec(env: EnvBase) -> TensorSpec:
    return env.action_spec_unbatched


def loss_terms(loss_td: TensorDictBase) -> TensorDictBase:
    """The entries that are minimised (TorchRL's `loss_*` convention)."""
    return loss_td.select(*[k for k in loss_td.keys() if k.startswith("loss_")])


def optimiser_step(
    loss_td: TensorDictBase,
    optims: Iterable[torch.optim.Optimizer],
    run: Run,
    max_grad_norm: float | None = None,
    params: Iterable[torch.nn.Parameter] | None = None,
) -> TensorDictBase:
    """Sum the `loss_*` terms, check they are finite, backprop, clip, step every optimiser."""
    terms = loss_terms(loss_td)
    check_losses_finite(terms, run.frames, run.updates)
    optims = list(optims)
    for opt in optims:
        opt.zero_grad(set_to_none=True)
    sum(terms.values()).backward()
    if max_grad_norm:
        torch.nn.utils.clip_grad_norm_(list(params), max_grad_norm)
    for opt in optims:
        opt.step()
    return loss_td.detach()


def mean_scalars(tds: Sequence[TensorDictBase]) -> dict[str, float]:
    """Per-key mean over updates, as python floats (one device sync per batch)."""
    if not tds:
        return {}
    stacked = torch.stack([td.select(*scalar_keys(td)) for td in tds]).float().mean(0)
    return {k: float(v) for k, v in stacked.items()}


def scalar_keys(td: TensorDictBase) -> list[str]:
    return [k for k, v in td.items() if isinstance(k, str) and v.numel() == 1]
