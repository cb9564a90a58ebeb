"""The task seam: observation groups, reward state, termination, resets, episode length.

A `Task` works on all N worlds of a `BatchSim` at once. Per control step the env calls
``s = task.state(sim, action)`` (a namespace of ``[N, ...]`` arrays, side-effect free),
evaluates the observation groups ``task.groups`` (name -> function of ``s``), the reward
terms of ``task.reward`` (`loco.rewards.RewardSpec`) and ``task.terminated(s)``, then
``task.commit(s, idx)`` to advance per-world task memory (previous angles, footstep
accumulators, targets). ``task.reset(sim, idx)`` puts worlds ``idx`` in their initial state.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import mujoco
import numpy as np

from loco.envs.assist import apply_assist
from loco.envs.body import BodySpec, BodySpecError, load_body, read_body_yaml
from loco.envs.foot_contact import apply_foot_contact
from loco.envs.sim import BatchSim
from loco.paths import assets_dir
from loco.rewards import RewardSpec

GroupFn = Callable[[SimpleNamespace], np.ndarray]


def load_task_body(cfg: Mapping[str, Any]) -> BodySpec:
    """Body named by ``cfg.body`` (a YAML in assets/models/bodies/ or a path) on ``cfg.terrain``.

    ``cfg.mjcf`` (optional) overrides the scene file, for a bring-your-own model;
    ``cfg.foot_contact`` (optional) sets the feet's contact (`loco.envs.foot_contact`).
    """
    models = assets_dir() / "models"
    name = str(cfg.get("body", "gait14dof22musc"))
    spec_path = models / "bodies" / f"{name}.yaml"
    if not spec_path.is_file():
        spec_path = Path(name)
    if not spec_path.is_file():
        known = sorted(f.stem for f in (models / "bodies").glob("*.yaml"))
        raise BodySpecError(f"env.body={name}: no such body; choose one of {known} "
                            "(assets/models/bodies/) or give the path of your own body YAML "
                            "(format: loco.envs.body)")
    raw = read_body_yaml(spec_path)
    mjcf = cfg.get("mjcf")
    if not mjcf:
        terrain = str(cfg.get("terrain", "flat"))
        scenes = raw.get("mjcf", {})
        if terrain not in scenes:
            raise KeyError(f"body {name} has no {terrain!r} scene; choose from {list(scenes)}")
        scene = Path(scenes[terrain])
        # a shipped body's scenes are under assets/models/; another YAML's next to it
        mjcf = (models / scene if spec_path.parent == models / "bodies"
                or not (spec_path.parent / scene).is_file() else spec_path.parent / scene)
    body = load_body(mjcf, raw)
    apply_foot_contact(body.model, body.foot_geoms, cfg.get("foot_contact"))
    return body


class Task:
    """Base class; subclasses set `groups`, `fields` and implement the hooks."""

    name = "task"
    fields: tuple[str, ...] = ("qpos", "qvel", "act", "actuator_force", "actuator_length",
                               "actuator_velocity", "sensordata")

    # actuator index of each action slot (a permutation of the actuators; None: identity)
    action_actuators: np.ndarray | None = None

    def __init__(self, cfg: Mapping[str, Any], body: BodySpec, n: int) -> None:
        self.cfg, self.body, self.n = cfg, body, int(n)
        self.model: mujoco.MjModel = body.model
        self.episode_steps = int(cfg["max_episode_steps"] or 1000)  # a task may set its own
        self.control_dt = float(cfg["control_dt"])
        self.reward = RewardSpec.from_config(cfg["reward"])
        self.groups: dict[str, tuple[int, GroupFn]] = {}
        self.rng = np.random.default_rng()
        self.t = np.zeros(self.n, np.int64)  # control steps since reset, per world
        # training springs and dampers (`loco.envs.assist`), maybe lowered as episodes end
        self.assist = apply_assist(self.model, cfg["assist"])
        if (self.assist is not None and self.assist.by_distance
                and type(self).episode_forward is Task.episode_forward):
            raise ValueError(f"env.assist.adapt.target_m: task {type(self).__name__} does not "
                             "measure forward distance (the walk tasks do); use target_steps")

    def seed(self, seed: int | None) -> None:
        """Seed the task's random draws (initial noise, targets, random observations)."""
        self.rng = np.random.default_rng(seed)

    # ---- to override ---------------------------------------------------------------------
    def episode_forward(self, sim: BatchSim, idx: np.ndarray) -> np.ndarray | None:
        """Metres worlds ``idx`` moved forward since their reset (None: not measured; the
        walk tasks measure it, for ``env.assist.adapt.target_m``)."""
        return None

    def episode_targets(self, idx: np.ndarray) -> np.ndarray | None:
        """Targets worlds ``idx`` reached since their reset (None: the task has none)."""
        return None

    def action_ids(self) -> np.ndarray:
        """The actuator index of each action slot (``action_actuators``, else the identity)."""
        if self.action_actuators is None:
            return np.arange(self.model.nu)
        return np.asarray(self.action_actuators, int)

    def to_ctrl(self, action: np.ndarray) -> np.ndarray:
        """The actuator controls [N, nu] of an action batch: slot k drives actuator
        ``action_actuators[k]`` (None: the model's actuator order)."""
        if self.action_actuators is None:
            return action
        ctrl = np.empty_like(action)
        ctrl[:, self.action_actuators] = action
        return ctrl

    def after_step(self, sim: BatchSim) -> None:
        """Advance what the physics step changes before the observation is read (called
        after each control step, not after resets; default: nothing)."""

    def state(self, sim: BatchSim, action: np.ndarray) -> SimpleNamespace:
        raise NotImplementedError

    def terminated(self, s: SimpleNamespace) -> np.ndarray:
        return np.zeros(self.n, bool)

    def commit(self, s: SimpleNamespace, idx: np.ndarray | None = None) -> None:
        """Advance per-world memory after a step (``idx=None``: all worlds)."""

    def initial_state(self, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(qpos, qvel, act) rows for worlds ``idx``: the body's keyframe plus ``init_noise``."""
        m, k = self.model, len(idx)
        key = self.body.keyframe
        if key is not None:
            kid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, key)
            qpos0, qvel0 = m.key_qpos[kid].copy(), m.key_qvel[kid].copy()
            act0 = m.key_act[kid].copy() if m.na else np.zeros(0)
        else:
            qpos0, qvel0, act0 = m.qpos0.copy(), np.zeros(m.nv), np.zeros(m.na)
        qpos = np.tile(qpos0, (k, 1))
        noise = float(self.cfg["init_noise"])
        if noise:
            jq = self.body.joint_qpos
            qpos[:, jq] += self.rng.uniform(-noise, noise, (k, len(jq)))
        return qpos, np.tile(qvel0, (k, 1)), np.tile(act0, (k, 1))

    def reset(self, sim: BatchSim, idx: np.ndarray) -> None:
        """Initial state for worlds ``idx``; subclasses extend it to reset their memory."""
        if self.assist is not None:
            ended = self.t[idx]
            done = ended > 0
            forward = self.episode_forward(sim, idx) if self.assist.by_distance else None
            self.assist.episodes_ended(ended[done], None if forward is None else forward[done])
            self.assist.draw_worlds(idx, self.n, self.rng)
        qpos, qvel, act = self.initial_state(idx)
        sim.reset_worlds(idx, qpos, qvel, act)
        self.t[idx] = 0

    @property
    def curricula(self) -> dict[str, Any]:
        """What this task paces or may be told to continue (`loco.envs.curriculum`), by
        name: the training assist; subclasses add theirs (the start curriculum)."""
        return {} if self.assist is None else {"assist": self.assist}

    # ---- helpers -------------------------------------------------------------------------
    @property
    def group_sizes(self) -> dict[str, int]:
        return {g: size for g, (size, _) in self.groups.items()}

    @property
    def obs_dim(self) -> int:
        return sum(self.group_sizes.values())

    def config_dict(self) -> dict[str, Any]:
        """What the env exposes about its task (term names and weights, groups, length)."""
        return {
            "task": self.name, "episode_steps": self.episode_steps,
            "reward_terms": list(self.reward.names), "reward_weights": self.reward.as_dict(),
            "obs_groups": self.group_sizes,
        }
