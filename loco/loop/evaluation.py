"""Deterministic evaluation episodes (the policy's mode, no exploration noise).

An evaluation is a function of the policy and a seed: `seed` reseeds the env before the
first episode, so `python -m loco.evaluate` on a checkpoint replays the evaluation training
logged for it (`evaluation_seed`), and another seed draws fresh episodes.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch
from tensordict.nn import TensorDictModuleBase
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

EVAL_SEED_OFFSET = 1_000_003  # training's evaluation env: run seed + this + frames


def evaluation_seed(run_seed: int, frames: int) -> int:
    """The seed of the evaluation training runs at `frames` (one per evaluation, so each is
    reproducible from its checkpoint alone)."""
    return int(run_seed) + EVAL_SEED_OFFSET + int(frames)


def _forward_m(env: EnvBase) -> float:
    """Metres the (single-world) env's body moved forward since its reset; NaN when the task
    does not measure it (non-walking tasks, gym envs)."""
    base = getattr(env, "base_env", env)
    task, sim = getattr(base, "task", None), getattr(base, "sim", None)
    if task is None or sim is None:
        return math.nan
    out = task.episode_forward(sim, np.array([0]))
    return math.nan if out is None else float(out[0])


def _targets(env: EnvBase) -> float:
    """Targets the (single-world) env's body reached since its reset; NaN when the task has
    none (non-walking tasks, difficulty 0, gym envs)."""
    task = getattr(getattr(env, "base_env", env), "task", None)
    out = None if task is None else task.episode_targets(np.array([0]))
    return math.nan if out is None else float(out[0])


def evaluate_episodes(env: EnvBase, policy: TensorDictModuleBase, episodes: int,
                      max_steps: int = 100_000, seed: int | None = None) -> list[dict[str, Any]]:
    """Run `episodes` deterministic episodes (after reseeding the env with `seed` when
    given); one row each: steps, seconds (steps x the task's control step; NaN when the env
    has none), return, whether it lasted to the step limit without a termination (a fall or
    an early termination), the metres walked forward and the targets reached (NaN when not
    measured)."""
    if seed is not None:
        env.set_seed(int(seed))
    base = getattr(env, "base_env", env)
    dt = getattr(getattr(base, "task", None), "control_dt", None)
    rows = []
    with set_exploration_type(ExplorationType.DETERMINISTIC), torch.no_grad():
        for i in range(int(episodes)):
            rollout = env.rollout(max_steps, policy, auto_cast_to_device=True)
            steps = int(rollout.shape[-1])
            ended = rollout.get(("next", "terminated"), None)
            rows.append({
                "episode": i, "steps": steps,
                "seconds": steps * float(dt) if dt else math.nan,
                "return": float(rollout["next", "reward"].sum()),
                "lasted": bool(ended is None or not bool(ended.any())),
                "distance_m": _forward_m(env),
                "targets": _targets(env),
            })
    return rows


def summarise(rows: list[dict[str, Any]]) -> dict[str, float]:
    """Mean/std/min/max of return, the mean length and the share of episodes that lasted
    (e.g. the share that walked the whole episode); the mean seconds, distance and targets
    reached when measured."""
    r = torch.tensor([row["return"] for row in rows])
    out = {
        "eval_return": float(r.mean()),
        "eval_return_std": float(r.std()) if len(rows) > 1 else 0.0,
        "eval_return_min": float(r.min()),
        "eval_return_max": float(r.max()),
        "eval_length": sum(row["steps"] for row in rows) / len(rows),
        "eval_lasted": sum(row["lasted"] for row in rows) / len(rows),
        "eval_episodes": float(len(rows)),
    }
    seconds = [row["seconds"] for row in rows if not math.isnan(row["seconds"])]
    if seconds:
        out["eval_seconds"] = sum(seconds) / len(seconds)
    distances = [row["distance_m"] for row in rows if not math.isnan(row["distance_m"])]
    if distances:
        out["eval_distance"] = sum(distances) / len(distances)
    targets = [row["targets"] for row in rows if not math.isnan(row.get("targets", math.nan))]
    if targets:
        out["eval_targets"] = sum(targets) / len(targets)
    return out


def evaluate_policy(
    env: EnvBase, policy: TensorDictModuleBase, episodes: int, max_steps: int = 100_000,
    seed: int | None = None,
) -> dict[str, float]:
    """`summarise(evaluate_episodes(...))`: the row training writes to eval.csv."""
    return summarise(evaluate_episodes(env, policy, episodes, max_steps, seed))
