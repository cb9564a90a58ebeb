"""Walk with osim-rl's ``L2M2019Env`` semantics where they differ from `env=walk`
(``osim/env/osim.py`` of the osim-rl 3.0.11 sdist; `tests/envs/test_l2m2019_conformance.py`
runs its code against this task).

- Action: osim-rl's order, per leg (right, then left) HAB, HAD, HFL, GLU, HAM, RF, VAS,
  BFSH, GAS, SOL, TA (its ``act2mus``), mapped onto the body's actuators by name.
- Observation: osim-rl's 339-value vector, target field first (242, sampled 1 m apart from
  osim-rl's tabulated field, `loco.envs.vtgt_l2m2019`), then the 97 body values, with fibre
  force / Fmax, fibre length / l_opt and fibre velocity / l_opt per muscle
  (`loco.envs.fibre`). The field observed after a step is the one updated at that step.
- Reward timing: osim-rl computes the reward before it updates its footstep flag, so a
  footstep is paid one step after the touchdown (accumulated through the paying step);
  the velocity cost's target is the field before the step's update.
- Round rules: difficulty 3 is round 2 (episodes of 2,500 steps, velocity weight 3, +500
  on the step after a target is held, the step accumulators paid out on the last step of an
  unfallen episode with more than 5 footsteps); difficulties 0-2 are round 1 (1,000 steps,
  +10 on the last step of an unfallen episode; `loco.rewards.l2m2019_rounds`).
- Start: osim-rl's ``INIT_POSE``: every coordinate 0 but the pelvis height, 0.94 m, at rest.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import SimpleNamespace
from typing import Any

import mujoco
import numpy as np

from loco.envs.body import BodySpec, BodySpecError
from loco.envs.fibre import FibreState
from loco.envs.l2m_state import L2M_MUSCLES
from loco.envs.sim import BatchSim
from loco.envs.tasks.walk import WalkTask
from loco.envs.vtgt_l2m2019 import MapField

# osim-rl's action order per leg (HAB, HAD, HFL, GLU, HAM, RF, VAS, BFSH, GAS, SOL, TA)
ACTION_MUSCLES = L2M_MUSCLES
INIT_HEIGHT = 0.94  # m: osim-rl INIT_POSE pelvis height
MIN_FOOTSTEPS = 5  # round 2's end payout needs more footsteps than this


class WalkL2M2019Task(WalkTask):
    name = "walk_l2m2019"

    def __init__(self, cfg: Mapping[str, Any], body: BodySpec, n: int) -> None:
        super().__init__(cfg, body, n)
        if float(cfg["reference_init"]) > 0:
            raise ValueError("env.reference_init: walk_l2m2019 starts at osim-rl's INIT_POSE; "
                             "use env=walk for mid-gait starts")
        m = self.model
        if self.l2m.free is not None:
            raise BodySpecError(f"body {body.name}: walk_l2m2019 reads osim-rl's pelvis "
                                "coordinates (slide and hinge root joints), not a free joint")
        self.round2 = int(cfg["difficulty"]) == 3
        steps = cfg.get("max_episode_steps")
        self.episode_steps = int(steps) if steps else (2500 if self.round2 else 1000)
        self.field = MapField(n, int(cfg["difficulty"]), float(cfg["field_spacing"]),
                              tuple(cfg["sink_r"]), rng=self.rng,
                              reach_m=cfg["target_reach_m"])
        names = [f"{mus}_{side}" for side in ("r", "l") for mus in ACTION_MUSCLES]
        ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in names]
        missing = [a for a, i in zip(names, ids) if i < 0]
        if missing or m.nu != len(names):
            raise BodySpecError(
                f"body {body.name}: walk_l2m2019 drives the 22 L2M2019 muscles by name "
                f"(<muscle>_<r|l>); missing {missing}, the body has {m.nu} actuators")
        self.action_actuators = np.array(ids)
        self.fibre = (FibreState(names, cfg.get("fibre_params"))
                      if cfg["muscle_obs"] == "fibre" else None)
        self.pending_step = np.zeros(n, bool)  # touchdown last step: paid this step
        self.pending_target = np.zeros(n, bool)  # target held at last step's update
        self.footsteps = np.zeros(n, np.int64)  # touchdowns before this step
        self._v_tgt_before = np.zeros((n, 2))  # target at the pelvis before the update
        self._hit = np.zeros(n, bool)  # this step's update reached the target
        legs = {"r_leg": self.groups["r_leg"], "l_leg": self.groups["l_leg"]}
        self.groups = {"v_tgt": self.groups["v_tgt"], "pelvis": self.groups["pelvis"],
                       **{k: (44, self._leg_fn(k, fn)) for k, (_, fn) in legs.items()},
                       **{k: v for k, v in self.groups.items()
                          if k not in ("v_tgt", "pelvis", "r_leg", "l_leg")}}

    def _leg_fn(self, leg: str, fn):
        """The leg group with the muscle block (columns 11-43) from fibre quantities."""
        if self.fibre is None:
            return fn
        side = 0 if leg == "r_leg" else 1

        def leg_obs(s: SimpleNamespace) -> np.ndarray:
            out = fn(s).copy()
            f, ln, v = (x[:, side * 11:(side + 1) * 11] for x in s.fibre)
            out[:, 11:] = np.stack([f, ln, v], 2).reshape(len(out), 33)
            return out

        return leg_obs

    def initial_state(self, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """osim-rl's INIT_POSE: every coordinate 0, the pelvis at 0.94 m, at rest."""
        m, k = self.model, len(idx)
        qpos = np.tile(m.qpos0, (k, 1))
        qpos[:, self.l2m.root_q[1]] = INIT_HEIGHT
        return qpos, np.zeros((k, m.nv)), np.zeros((k, m.na))

    def reset(self, sim: BatchSim, idx: np.ndarray) -> None:
        super().reset(sim, idx)
        self.pending_step[idx] = False
        self.pending_target[idx] = False
        self.footsteps[idx] = 0

    def after_step(self, sim: BatchSim) -> None:
        """osim-rl's order after a step: the reward reads the field as it was, then the
        field is updated (a new sink once one is held) and observed."""
        root_q, _ = self.l2m.root(sim.buf["qpos"], sim.buf["qvel"])  # (not the whole state)
        pose = self.pose({"root_q": root_q})
        self._v_tgt_before = self.field.at(pose[:, None, :2])[:, 0]
        self._hit = self.field.update(pose, self.control_dt)

    def advance_field(self, s: SimpleNamespace) -> None:
        """(updated in `after_step`, before the observation)"""

    def state(self, sim: BatchSim, action: np.ndarray) -> SimpleNamespace:
        s = super().state(sim, action)
        dt = self.control_dt
        s.v_tgt = self._v_tgt_before
        s.step_del_v = self.acc_v + (s.v_body - s.v_tgt) * dt
        s.touchdown_now = s.footstep_new  # detected now, paid next step
        s.success = ~self.fell(s) & (self.t >= self.episode_steps)
        paid = self.pending_step.copy()
        if self.round2:
            paid |= s.success & (self.footsteps > MIN_FOOTSTEPS)
        s.footstep_new = paid
        s.target_reached = self.pending_target.copy()
        s.round2 = np.full(self.n, self.round2)
        if self.fibre is not None:
            b = sim.buf
            ids = self.action_actuators
            s.fibre = self.fibre.compute(b["actuator_length"][:, ids],
                                         b["actuator_velocity"][:, ids],
                                         b["actuator_force"][:, ids])
        return s

    def commit(self, s: SimpleNamespace, idx: np.ndarray | None = None) -> None:
        if idx is not None:
            return
        super().commit(s)
        self.pending_step = s.touchdown_now.copy()
        self.footsteps += s.touchdown_now
        self.pending_target = self._hit.copy()
