"""Start a pretrained actor and critic on a wider observation (new groups appended).

A run that adds observation groups after the pretrained run's (e.g. ``env.observe_target``)
gets the old first-layer weights with zero columns for the new inputs, so the loaded policy
and critic compute what they did until training makes use of the new inputs (the critic's
input is the observation then the action: the columns go between them).
"""

from __future__ import annotations

from collections.abc import Mapping

import torch


def appended_groups(old: Mapping[str, int], new: Mapping[str, int]) -> tuple[int, int]:
    """(old observation width, width added) when ``new`` is ``old`` (same groups, order and
    sizes) with groups appended; otherwise an error naming both."""
    names = list(old)
    if list(new)[:len(names)] != names or any(new[g] != old[g] for g in names):
        raise ValueError(f"pretrained run observed groups {dict(old)}, this run {dict(new)}: "
                         "a pretrained actor/critic can only take groups appended after its "
                         "own (same order and sizes); match the env's observation settings")
    return sum(old.values()), sum(new[g] for g in list(new)[len(names):])


def widen_first_layers(state: Mapping[str, torch.Tensor], own: Mapping[str, torch.Tensor],
                       at: int, extra: int) -> dict[str, torch.Tensor]:
    """``state`` with each weight that is ``extra`` columns narrower than ``own``'s (the last
    dim; twin critics stack theirs, [2, out, in]) given zero columns at ``at`` (the end of
    the old observation); everything else unchanged."""
    out = dict(state)
    if extra == 0:
        return out
    for key, value in state.items():
        mine = own.get(key)
        if (torch.is_tensor(value) and torch.is_tensor(mine) and value.dim() == mine.dim() >= 2
                and mine.shape[:-1] == value.shape[:-1]
                and mine.shape[-1] - value.shape[-1] == extra):
            wide = torch.zeros_like(mine)
            wide[..., :at], wide[..., at + extra:] = value[..., :at], value[..., at:]
            out[key] = wide
    return out
