"""Small pieces every recipe's update step uses: spec lookups, the optimiser and one step of
it, loss means."""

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


def target_entropy(value: float | str, spec: TensorSpec) -> float | str:
    """SAC's target entropy: a number, "auto" (TorchRL: -dim A, the heuristic for [-1, 1]
    actions) or "box" (the same spread relative to the action box: -dim A + sum log((high -
    low) / 2); -37.2 for 22 muscle excitations in [0, 1], where "auto" asks for twice the
    relative noise)."""
    if value != "box":
        return value
    low, high = spec.space.low, spec.space.high
    return float(-low.numel() + torch.log((high - low) / 2).sum())


def adam(params: Iterable[torch.Tensor], lr: float) -> torch.optim.Adam:
    """Adam with PyTorch's fused step (one kernel over every parameter, on CPU and CUDA);
    PyTorch's default on CPU loops over the parameters in Python, ~5x slower for the
    dozens of small tensors of an actor-critic."""
    params = list(params)
    fused = all(p.is_floating_point() and p.device.type in ("cpu", "cuda") for p in params)
    return torch.optim.Adam(params, float(lr), fused=fused or None)


def loop_critics(cfg) -> bool:
    """Whether a loss runs its critic ensemble as a loop of plain calls (TorchRL's
    `deactivate_vmap`) instead of under `vmap`: on CPU, where the loop's matmuls are as fast
    as the batched ones and a vmapped LayerNorm takes PyTorch's unfused path (~8x slower)."""
    from loco.loop.config import resolve_device

    return resolve_device(str(cfg.device)).type == "cpu"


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
    """Per-key mean over updates, as python floats (one device sync per batch); a key only
    some updates log (e.g. the actor's loss under TD3's delay) is averaged over those."""
    if not tds:
        return {}
    keys = [scalar_keys(td) for td in tds]
    if all(k == keys[0] for k in keys):
        stacked = torch.stack([td.select(*keys[0]) for td in tds]).float().mean(0)
        return {k: float(v) for k, v in stacked.items()}
    names = list(dict.fromkeys(k for ks in keys for k in ks))
    means = torch.stack([
        torch.stack([td.get(k).float().reshape(()) for td in tds if k in td.keys()]).mean()
        for k in names
    ])
    return dict(zip(names, means.tolist()))


def scalar_keys(td: TensorDictBase) -> list[str]:
    return [k for k, v in td.items() if isinstance(k, str) and v.numel() == 1]
