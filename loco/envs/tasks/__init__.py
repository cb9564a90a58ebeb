"""Locomotion tasks over `BatchSim` worlds: Stand (004), Walk (000, L2M2019), AmputeeWalk (002).

A task is a `Task` subclass; `TASKS` maps the config's ``task:`` name to it.
"""

from __future__ import annotations

from loco.envs.tasks.amputee import AmputeeWalkTask
from loco.envs.tasks.base import Task, load_task_body
from loco.envs.tasks.stand import StandTask
from loco.envs.tasks.walk import WalkTask
from loco.envs.tasks.walk_l2m2019 import WalkL2M2019Task

TASKS: dict[str, type[Task]] = {
    "stand": StandTask, "walk": WalkTask, "walk_l2m2019": WalkL2M2019Task,
    "amputee_walk": AmputeeWalkTask,
}

__all__ = ["TASKS", "Task", "load_task_body", "StandTask", "WalkTask", "WalkL2M2019Task",
           "AmputeeWalkTask"]
