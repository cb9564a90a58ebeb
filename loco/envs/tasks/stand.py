"""Stand task, paper 004 section 2.1: keep standing for 500 steps (5 s).

Observation (Table 1, 100 values): ``grf`` 6 (per foot, L2M frame, / body weight),
``pelvis`` 9 (L2M pelvis: height, pitch, roll, 3 linear + 3 angular velocities),
``joint_pos`` 8 and ``joint_delta`` 8 (hip abduction, hip, knee, ankle per leg, L2M signs;
change since the previous step), ``muscle_act`` 22 (activation), ``muscle_force`` 22,
``muscle_len`` 22 (L2M order, right then left) and ``random`` 3 (uniform in [-1, 1], drawn
per episode: the paper's "random values summarising the velocity field").
Score: the ``stand_*`` terms of `loco.rewards.stand` (Eq. 1-8), weights in
conf/env/reward/stand_score.yaml.
The episode ends (terminated) when the pelvis drops below ``fall_height``; a body whose
start already reads below it is refused (`loco.envs.l2m_state.start_height_problem`).
The 22 muscle values are the body's muscles pooled into the 11 L2M groups per leg
(`loco.envs.muscle_groups`), so a body of any muscle count has this layout.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import SimpleNamespace
from typing import Any

import numpy as np

from loco.envs.body import BodySpec, BodySpecError
from loco.envs.l2m_state import L2MBody, start_height_problem
from loco.envs.sim import BatchSim
from loco.envs.tasks.base import Task


def leg_joint_angles(q: dict[str, np.ndarray]) -> np.ndarray:
    """[N, 8]: hip abduction, hip, knee, ankle of the right then the left leg (L2M signs)."""
    return np.concatenate([q["joints_r"][0], q["joints_l"][0]], 1)


def posture(q: dict[str, np.ndarray], height0: np.ndarray, prev_angles: np.ndarray) -> dict:
    """The state the ``stand_*`` reward terms read (see `loco.rewards.stand`), from the L2M
    quantities `q`, the pelvis height at reset and the joint angles of the previous step;
    shared by every task that offers those terms (Stand, and Walk as dense shaping)."""
    ang, p = leg_joint_angles(q), q["pelvis"]
    return dict(grf=np.concatenate([q["grf_r"], q["grf_l"]], 1), activation=q["activation"],
                pelvis_height=p[:, 0], pelvis_height0=height0, pelvis_lin_vel=p[:, 3:6],
                pelvis_ang_vel=p[:, 6:9], joint_angles=ang, joint_delta=ang - prev_angles,
                pelvis_pitch=p[:, 1], pelvis_roll=p[:, 2], hip_adduction=ang[:, [0, 4]])


class StandTask(Task):
    name = "stand"
    fields = ("qpos", "qvel", "act", "actuator_force", "actuator_length", "sensordata")

    def __init__(self, cfg: Mapping[str, Any], body: BodySpec, n: int) -> None:
        super().__init__(cfg, body, n)
        self.l2m = L2MBody(body)
        self.fall_height = float(cfg["fall_height"])
        fallen = start_height_problem(self.l2m, self.fall_height)
        if fallen:  # every episode would be one step long
            raise BodySpecError(fallen)
        self.prev_angles = np.zeros((n, 8))
        self.height0 = np.zeros(n)
        self.random = np.zeros((n, 3))
        self.groups = {
            "grf": (6, lambda s: np.concatenate([s.q["r_leg"][:, :3], s.q["l_leg"][:, :3]], 1)),
            "pelvis": (9, lambda s: s.q["pelvis"]),
            "joint_pos": (8, lambda s: s.joint_angles),
            "joint_delta": (8, lambda s: s.joint_delta),
            "muscle_act": (22, lambda s: s.q["act_l2m"]),
            "muscle_force": (22, lambda s: self._muscle(s, 0)),
            "muscle_len": (22, lambda s: self._muscle(s, 1)),
            "random": (3, lambda s: s.random),
        }

    @staticmethod
    def _muscle(s: SimpleNamespace, k: int) -> np.ndarray:
        return np.concatenate([s.q["r_leg"][:, 11 + k::3], s.q["l_leg"][:, 11 + k::3]], 1)

    def reset(self, sim: BatchSim, idx: np.ndarray) -> None:
        super().reset(sim, idx)
        q = self.l2m.compute(sim.buf)
        self.prev_angles[idx] = leg_joint_angles(q)[idx]
        self.height0[idx] = q["pelvis"][idx, 0]
        self.random[idx] = self.rng.uniform(-1.0, 1.0, (len(idx), 3))

    def state(self, sim: BatchSim, action: np.ndarray) -> SimpleNamespace:
        q = self.l2m.compute(sim.buf)
        return SimpleNamespace(n=self.n, q=q, action=action, random=self.random,
                               **posture(q, self.height0, self.prev_angles))

    def terminated(self, s: SimpleNamespace) -> np.ndarray:
        return s.pelvis_height < self.fall_height

    def commit(self, s: SimpleNamespace, idx: np.ndarray | None = None) -> None:
        if idx is None:
            self.prev_angles[:] = s.joint_angles
        else:
            self.prev_angles[idx] = s.joint_angles[idx]
