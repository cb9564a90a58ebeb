"""Check a body against the tasks before training on it:
``python -m loco.assets_build check <body yaml> [--tasks stand walk] [--mjcf scene.xml]``.

For each task, in order, and stopping at the first stage with problems: the body YAML
against its MJCF (`loco.envs.body.load_body`: every name), the L2M reading of it
(`loco.envs.l2m_state.L2MBody`: root, leg joints and signs, muscle groups, floor and GRF
sensors at the keyframe), what the Walk task reads beyond the YAML (``env.parts``, the
``imu.framequat`` sensor), the start height against ``env.fall_height``; then it builds the
env (one world), runs it at zero excitation (an episode that ends on its first step is a
body the task cannot read: the reason is named) and a few random steps. Prints one line
per task, ``ok`` or its problems, each naming the YAML or config key and an example to add
(docs/bring_your_own_body.md lists them). Exit 1 when any task fails.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

TASKS = ("stand", "walk")
ERRORS = (ValueError, KeyError, IndexError, FileNotFoundError)


def _lines(e: Exception) -> list[str]:
    text = str(e.args[0]) if isinstance(e, KeyError) and e.args else str(e)
    lines = [ln.strip().removeprefix("- ") for ln in text.strip().splitlines() if ln.strip()]
    return lines or [type(e).__name__]


def walk_needs(cfg: Mapping[str, Any], body) -> list[str]:
    """What the Walk task reads beyond the body YAML: the ``env.parts`` and a framequat."""
    m, out = body.model, []
    parts = cfg.get("parts") or {}
    for key, kind in (("pelvis", "body"), ("foot_l", "body"), ("foot_r", "body"),
                      ("head", "site")):
        name = parts.get(key)
        objtype = mujoco.mjtObj.mjOBJ_SITE if kind == "site" else mujoco.mjtObj.mjOBJ_BODY
        if name is None or mujoco.mj_name2id(m, objtype, str(name)) < 0:
            example = ('add <site name="head"/> to the head body of the MJCF' if kind == "site"
                       else f"name one of the body's bodies, e.g. env.parts.{key}=<body>")
            out.append(f"env.parts.{key}: the Walk task tracks the {kind} {name!r}, not in "
                       f"body {body.name}; {example} or set env.parts.{key}")
    quat = body.imu.get("framequat", "imu_quat")
    s = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, str(quat))
    if s < 0 or m.sensor_type[s] != mujoco.mjtSensor.mjSENS_FRAMEQUAT:
        site = body.imu.get("site", "imu")
        out.append(f"imu.framequat: the Walk task reads the pelvis orientation from a "
                   f"<framequat> sensor named {quat!r}, not in body {body.name}; add "
                   f'<framequat name="imu_quat" objtype="site" objname="{site}"/> to the MJCF '
                   "and imu: {framequat: imu_quat} to the YAML")
    return out


def _zero_run(env, steps: int = 5) -> str | None:
    """A line when an episode at zero excitation ends on its first step, with the reason."""
    import torch

    td = env.reset()
    for t in range(1, steps + 1):
        td["action"] = torch.zeros(env.action_spec.shape)
        full, td = env.step_and_maybe_reset(td)
        nxt = full["next"]
        if not bool(nxt["done"][0, 0]):
            continue
        if t > 1:
            return None
        q = env.task.l2m.compute(env.sim.buf) if bool(nxt["terminated"][0, 0]) else None
        why = ("physics unstable (NaN or MuJoCo warning): check the keyframe, timestep and "
               "contacts" if bool(nxt["info", "unstable"][0, 0]) else
               "terminated at pelvis height "
               f"{q['pelvis'][0, 0]:.3f} m (fall_height {env.task.cfg['fall_height']})"
               if q is not None else "truncated: env.max_episode_steps is 1")
        return f"episodes at zero excitation end after 1 step: {why}"
    return None


def task_problems(task: str, body: str, mjcf: str | None = None) -> list[str]:
    """The problems of one task on one body (empty: it builds, resets and steps)."""
    from loco.envs.config import validated
    from loco.envs.gym_task import load_env_config
    from loco.envs.l2m_state import L2MBody, start_height_problem
    from loco.envs.mujoco_batch import MujocoBatchEnv
    from loco.envs.tasks import TASKS, load_task_body

    try:
        cfg = validated(load_env_config(task, body=body, num_worlds=1,
                                        **({"mjcf": mjcf} if mjcf else {})))
        spec = load_task_body(cfg)
        l2m = L2MBody(spec)
    except ERRORS as e:
        return _lines(e)
    out = walk_needs(cfg, spec) if "parts" in cfg else []
    fallen = start_height_problem(l2m, float(cfg["fall_height"]))
    if fallen:
        out.append(fallen)
    if out:
        return out
    try:  # what make_loco_env does, on the body already loaded
        env = MujocoBatchEnv(TASKS[str(cfg["task"])](cfg, spec, 1), seed=0)
        try:
            line = _zero_run(env)
            if line:
                return [line]
            td = env.rollout(3, break_when_any_done=False)
            if not np.isfinite(td["next", "observation"].numpy()).all():
                return ["non-finite observations in 3 random steps"]
        finally:
            env.close()
    except ERRORS as e:
        return _lines(e)
    return []


def check_body(body: str, tasks: tuple[str, ...] = TASKS, mjcf: str | None = None
               ) -> dict[str, str | None]:
    """Per task: None when the body builds, resets and steps there, else its problems
    (one per line, each naming the key to set)."""
    out: dict[str, str | None] = {}
    for task in tasks:
        problems = task_problems(task, body, mjcf)
        out[task] = "\n".join(problems) if problems else None
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m loco.assets_build check",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("body", help="a body YAML (or the name of one in assets/models/bodies/)")
    ap.add_argument("--tasks", nargs="+", default=list(TASKS))
    ap.add_argument("--mjcf", default=None, help="scene file instead of the YAML's")
    args = ap.parse_args(argv)
    body = str(Path(args.body)) if Path(args.body).is_file() else args.body
    results = check_body(body, tuple(args.tasks), args.mjcf)
    for task, problem in results.items():
        if problem is None:
            print(f"{task}: ok")
            continue
        first, *rest = problem.splitlines()
        print(f"{task}: {first}" + "".join(f"\n  - {line}" for line in rest))
    if any(p is not None for p in results.values()):
        sys.exit(1)


if __name__ == "__main__":
    main()
