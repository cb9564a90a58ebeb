"""Start a pretrained actor and critic on a wider observation (new groups added).

A run whose observation adds groups to the pretrained run's (e.g. ``env.observe_target``
appended, the target field a field-blind teacher left out back in its place, or both) gets
the old first-layer weights with zero columns for the new inputs, so the loaded policy and
critic compute what they did until training makes use of the new inputs (the critic's
input is the observation then the action: the columns go inside the observation's part).
"""

from __future__ import annotations

from collections.abc import Mapping

import torch


def added_groups(old: Mapping[str, int], new: Mapping[str, int]) -> tuple[int, int]:
    """(offset, width) in the new observation of the groups ``new`` adds to ``old``: ``new``
    must be ``old`` (same groups, order and sizes) with one contiguous block of groups added
    anywhere; otherwise an error naming both."""
    kept_columns(old, new)  # the same groups, order and sizes
    names = list(new)
    added = [i for i, g in enumerate(names) if g not in old]
    if added and added != list(range(added[0], added[-1] + 1)):
        raise ValueError(f"pretrained run observed groups {dict(old)}, this run {dict(new)}: "
                         "the groups added must be one block of groups added in one place")
    if not added:
        return sum(old.values()), 0
    return sum(new[g] for g in names[:added[0]]), sum(new[names[i]] for i in added)


def kept_columns(old: Mapping[str, int], new: Mapping[str, int]) -> list[int]:
    """The column in the new observation of each column of the old one: ``new`` must hold
    ``old``'s groups (same order and sizes) with any groups added anywhere, in any number
    of places; otherwise an error naming both."""
    kept = [g for g in new if g in old]
    if kept != list(old) or any(new[g] != old[g] for g in kept):
        raise ValueError(f"pretrained run observed groups {dict(old)}, this run {dict(new)}: "
                         "a pretrained actor/critic can only take its own groups (same order "
                         "and sizes) with groups added; match the env's observation settings")
    start, cols = 0, []
    for g, width in new.items():
        if g in old:
            cols.extend(range(start, start + width))
        start += width
    return cols


def widen_first_layers(state: Mapping[str, torch.Tensor], own: Mapping[str, torch.Tensor],
                       cols: list[int], width: int) -> dict[str, torch.Tensor]:
    """``state`` with each weight that is narrower than ``own``'s by the added inputs (the
    last dim; twin critics stack theirs, [2, out, in]) spread over the new observation of
    ``width`` values: old column j to ``cols[j]``, the critic's action columns after the
    observation, zeros for the added groups; everything else unchanged."""
    out = dict(state)
    extra = width - len(cols)
    if extra == 0:
        return out
    for key, value in state.items():
        mine = own.get(key)
        if (torch.is_tensor(value) and torch.is_tensor(mine) and value.dim() == mine.dim() >= 2
                and mine.shape[:-1] == value.shape[:-1]
                and mine.shape[-1] - value.shape[-1] == extra):
            to = list(cols) + list(range(width, mine.shape[-1]))  # then the action's columns
            wide = torch.zeros_like(mine)
            wide[..., to] = value
            out[key] = wide
    return out
