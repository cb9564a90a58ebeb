"""Staged runs: one run made of stages in order, each with its frames and its config changes.

``stages: [{name, frames, set, start, replay, curricula, milestone_episodes}, ...]`` (the
frames add up to ``total_frames``). A stage's config is the previous stage's (the first's:
the run's) with its ``set`` merged on top (``set: {env: {...}, algo: {lr_actor: ...},
eval_env: {...}}``: env pieces, rates, what an algorithm freezes, e.g.
``algo.critic_warmup_frames``), so a chain of fine-tunes states only what each one changes.
Where its modules come from is ``start``:

- ``continue`` (default): modules, optimisers and loss state go on as they were;
- ``modules``: the previous stage's modules with fresh optimisers; through
  ``algo.pretrained`` where the algorithm has it (critic heads matched by reward-term name,
  new observation groups at zero weight), so the env may change its terms and groups;
- a checkpoint path (a run folder, a ``.pt``): that snapshot's modules, through
  ``algo.pretrained``.

``replay: keep`` (default) hands the replay buffer on, ``empty`` starts it empty;
``curricula: reset`` (default) starts the stage's self-paced schedules at their configured
start, ``keep`` continues them. Every stage ends with a milestone evaluation
(``milestone_episodes``, default ``eval_episodes``; a row of ``stages.csv``) and its modules
saved as ``checkpoints/stage_<k>_<name>.pt``. A stage boundary is a checkpoint: a run
stopped anywhere, SIGKILL included, resumes in the stage it was in (`loco.loop.run.Run`).
"""

from __future__ import annotations

import copy
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, ListConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from loco.envs.config import SCHEMAS, validated

KEYS = {"name", "frames", "set", "start", "replay", "curricula", "milestone_episodes"}
OPEN = ("eval_env.",)  # free-form groups: a stage may add keys there


def stage_list(cfg: DictConfig | Mapping[str, Any]) -> list[DictConfig]:
    """The run's stages, checked (names, frames, modes, and that they add up to
    ``total_frames``); [] for a run without stages."""
    stages = cfg.get("stages")
    if not stages:
        return []
    if not isinstance(stages, ListConfig | list):
        raise ValueError("stages must be a list of {name, frames, set, ...} (see "
                         "loco/loop/stages.py)")
    names = []
    for i, st in enumerate(stages):
        unknown = sorted(set(st) - KEYS)
        if unknown:
            raise KeyError(f"stages[{i}] has unknown keys {unknown}; use {sorted(KEYS)}")
        if "name" not in st or "frames" not in st:
            raise KeyError(f"stages[{i}] needs a name and frames")
        if int(st.frames) <= 0 or int(st.frames) % int(cfg.frames_per_batch):
            raise ValueError(f"stages[{i}].frames={st.frames}: a positive multiple of "
                             f"frames_per_batch={cfg.frames_per_batch}")
        if i == 0 and str(st.get("start", "continue")) == "modules":
            raise ValueError("stages[0].start=modules: the first stage has no previous one; "
                             "leave start out or give a checkpoint path")
        if str(st.get("replay", "keep")) not in ("keep", "empty"):
            raise ValueError(f"stages[{i}].replay={st.replay!r}: keep or empty")
        if str(st.get("curricula", "reset")) not in ("reset", "keep"):
            raise ValueError(f"stages[{i}].curricula={st.curricula!r}: reset or keep")
        names.append(str(st.name))
    if len(set(names)) != len(names):
        raise ValueError(f"stage names repeat: {names}; give each stage its own name")
    total = sum(int(st.frames) for st in stages)
    if total != int(cfg.total_frames):
        raise ValueError(f"stages add up to {total} frames but total_frames="
                         f"{cfg.total_frames}; set total_frames={total}")
    return list(stages)


def stage_bounds(stages: list[DictConfig]) -> list[tuple[int, int]]:
    """(first frame, end frame) of each stage in the run's frame count."""
    out, at = [], 0
    for st in stages:
        out.append((at, at + int(st.frames)))
        at += int(st.frames)
    return out


def stage_at(stages: list[DictConfig], frames: int) -> int:
    """The stage a run at ``frames`` is in (len(stages) when it is done)."""
    for k, (_, end) in enumerate(stage_bounds(stages)):
        if frames < end:
            return k
    return len(stages)


def snapshot_path(run_dir: Path, k: int, stage: DictConfig) -> Path:
    """Where stage ``k``'s modules are kept when it ends."""
    return Path(run_dir) / "checkpoints" / f"stage_{k}_{stage.name}.pt"


def _unknown_key(node: Any, changes: Mapping[str, Any], path: str) -> str | None:
    """The first key of ``changes`` that plain config sections (algo, buffer, the top
    level) lack; schema-backed nodes check their own keys, free mappings take any."""
    if (not isinstance(node, DictConfig) or node._is_none() or node._is_missing()
            or not isinstance(changes, Mapping)):
        return None  # a value, or a piece not set yet (its schema checks what it gets)
    typed = node._metadata.object_type not in (None, dict)
    free = (typing.get_origin(node._metadata.ref_type) is dict or path in OPEN
            or path.startswith("env."))  # env: checked on its schema (`validated`)
    for key, value in changes.items():
        if key not in node:
            if not (typed or free):
                return f"{path}{key}"
            continue
        found = _unknown_key(node._get_node(key), value, f"{path}{key}.")
        if found:
            return found
    return None


def stage_config(cfg: DictConfig, k: int, run_dir: Path) -> DictConfig:
    """Stage ``k``'s config: the run's with the ``set`` of stages 0..k merged on in turn (a
    key not in the run's config is an error, except under eval_env), ``total_frames`` at the
    stage's end, and ``algo.pretrained`` pointing at the modules the stage starts from."""
    stages = stage_list(cfg)
    st = stages[k]
    out = copy.deepcopy(cfg)
    OmegaConf.set_readonly(out, False)
    OmegaConf.set_struct(out, False)
    for i, each in enumerate(stages[:k + 1]):  # each stage changes the one before it
        changes = each.get("set")
        changes = OmegaConf.to_container(changes, resolve=True) if changes else {}
        unknown = _unknown_key(out, changes, "")
        if unknown:
            raise KeyError(f"stages[{i}] ({each.name}).set: {unknown} is not a key of the "
                           "run's config (check the spelling)")
        try:
            out = OmegaConf.merge(out, changes)
        except OmegaConfBaseException as e:
            raise KeyError(f"stages[{i}] ({each.name}).set: {e}".splitlines()[0]) from None
    if SCHEMAS.get(str(out.env.get("task"))) is not None:
        try:
            validated(out.env)
        except KeyError as e:
            raise KeyError(f"stages[{k}] ({st.name}): {e.args[0]}") from None
    out.total_frames = stage_bounds(stages)[k][1]
    start = str(st.get("start", "continue"))
    if start != "continue":
        if "pretrained" not in out.algo:
            if start == "modules":
                return out  # same modules: handed on by name (`Run.begin_stage`)
            raise ValueError(f"stages[{k}].start={start}: algo {out.algo.name} has no "
                             "algo.pretrained to start from a checkpoint")
        source = (snapshot_path(Path(run_dir).resolve(), k - 1, stages[k - 1])
                  if start == "modules" else Path(start))
        out.algo.pretrained = str(source)
    return out

