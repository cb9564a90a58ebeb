"""Open-loop action priors (not in papers 000/004): start an untrained actor emitting a given
muscle excitation (e.g. the Stand vector of `experiments/scripts/stand_open_loop.py`) so that the
first episodes stand instead of falling within 0.6 s under random excitation."""

from __future__ import annotations

import json
from pathlib import Path

import torch
from tensordict.nn import NormalParamExtractor
from torch import nn
from torchrl.modules import ProbabilisticActor

from loco.models.heads import BoundedNormalParams


def initial_excitation(spec, env) -> torch.Tensor:
    """``algo.init_excitation``: a list of values in the env's action order (each in its
    actuator's control range: a muscle's [0, 1], a motor's [-1, 1]), or the path of a JSON file
    ``{"muscles": [...], "excitation": [...]}`` (experiments/scripts/stand_open_loop.py writes
    one) whose actuator names must match the action's."""
    task = getattr(getattr(env, "base_env", env), "task", None)
    if task is None:
        raise ValueError("algo.init_excitation needs a loco musculoskeletal env (its body "
                         "names the actuators); this env has no task body")
    names = [task.model.actuator(int(a)).name for a in task.action_ids()]
    if isinstance(spec, str):
        path = Path(spec)
        if not path.is_file():
            raise FileNotFoundError(f"algo.init_excitation={spec}: no such file (write one with "
                                    "`python experiments/scripts/stand_open_loop.py`)")
        raw = json.loads(path.read_text())
        if list(raw.get("muscles", [])) != names:
            raise ValueError(f"{path}: its muscles {raw.get('muscles')} are not this body's "
                             f"actuators {names}")
        values = raw["excitation"]
    else:
        values = list(spec)
    if len(values) != len(names):
        raise ValueError(f"algo.init_excitation has {len(values)} values; the body has "
                         f"{len(names)} actuators {names}")
    return torch.as_tensor(values, dtype=torch.float32)


def _invert(fn, target: torch.Tensor, lo: float = -30.0, hi: float = 30.0) -> torch.Tensor:
    """The input of the increasing map ``fn`` that gives ``target`` (bisection, elementwise)."""
    lo_t, hi_t = torch.full_like(target, lo), torch.full_like(target, hi)
    for _ in range(80):
        mid = (lo_t + hi_t) / 2
        below = fn(mid) < target
        lo_t, hi_t = torch.where(below, mid, lo_t), torch.where(below, hi_t, mid)
    return (lo_t + hi_t) / 2


@torch.no_grad()
def start_gaussian_at(actor: ProbabilisticActor, action: torch.Tensor, low: torch.Tensor,
                      high: torch.Tensor, std: float | None = None,
                      weight_scale: float = 0.01) -> None:
    """Make a squashed-Gaussian actor (`loco.models.heads.tanh_normal_actor`, network-output
    scale) emit ~``action`` as its deterministic action whatever it observes, with pre-squash
    standard deviation ``std`` (None: unchanged). The output layer's weights are scaled by
    ``weight_scale`` (non-zero so gradients still reach the hidden layers) and its bias set."""
    net = actor.module[0].module  # TensorDictModule(Sequential(mlp, NormalParamExtractor))
    head = [m for m in net.modules() if isinstance(m, nn.Linear)][-1]
    extractor = [m for m in net.modules()
                 if isinstance(m, (NormalParamExtractor, BoundedNormalParams))]
    n = action.numel()
    if head.bias.numel() != 2 * n or not extractor:
        raise ValueError(f"start_gaussian_at needs a network-output-scale actor with "
                         f"{n} actions (output layer of {2 * n}); got {head.bias.numel()}")
    low, high = low.to(head.bias), high.to(head.bias)
    u = ((action.to(head.bias) - low) / (high - low)).clamp(0.02, 0.98)
    head.bias[:n] = torch.atanh(2 * u - 1)
    if std is not None:
        if std <= 0:
            raise ValueError(f"initial std must be positive, got {std}")
        mapping = extractor[0]

        def scale_of(raw: torch.Tensor) -> torch.Tensor:
            return mapping(torch.cat([torch.zeros_like(raw), raw], -1))[1]

        raw = _invert(scale_of, torch.full_like(head.bias[n:], float(std)))
        if (scale_of(raw) - std).abs().max() > 1e-3 * std:
            raise ValueError(f"initial std {std} is outside what the actor's scale can take "
                             "(see algo.actor.max_std)")
        head.bias[n:] = raw
    head.weight.mul_(weight_scale)
