"""AmputeeWalk task, paper 002: the transfemoral amputee walks, imitating a reference gait.

Controls (17): 15 muscle excitations in [0, 1] and the prosthetic knee and ankle motors in
[-1, 1], in the body YAML's actuator order. Observation (Table 3.1, 88 values):
``pelvis`` 9 (L2M pelvis state), ``grf`` 6 (per foot, L2M frame, / body weight),
``joint_pos`` 8 and ``joint_vel`` 8 (hip abduction, hip, knee, ankle per leg, L2M signs),
``muscle`` 45 (15 forces / F0, 15 lengths / L0, 15 velocities / L0, body order) and
``actuators`` 12 (per motor: force, speed, control, activation, power = force x speed,
stress = force / peak force). Flat or uneven terrain (``terrain``).

Reference state initialisation (``reference_init``, the probability per reset; 0 = paper
002, which starts every episode standing): a reset world starts at a uniformly drawn phase of
the reference cycle, its joints (those of the reference the body has) at the reference
angles and velocities, the pelvis moving forward at ``reference_init_speed`` and lifted or
lowered so that its lowest point keeps the keyframe's ground clearance; its imitation
target then runs from that phase. This is DeepMimic's remedy (Peng et al. 2018) for the
failure paper 002 reports: from standing alone the policy never visits mid-gait states.

With ``observe_phase`` a ``phase`` group (sin, cos of 2 pi x the gait phase) is added: not
in Table 3.1, but a phase-indexed target is only a function of what the policy sees with it
(the behaviour-cloning prior of `loco.algos.bc_prior` needs it).

Reward terms (`loco.rewards.imitation`, weights in conf/env/reward/amputee_imitation.yaml):
imitation
of the reference gait's hip/knee/ankle positions and velocities at the gait phase
``t * dt / period`` (Eq. 3.3), distance travelled and alive (Eq. 3.2), 0.6 / 0.4 (Eq. 3.4).
The reference comes from ``gait_reference_array`` (``{names, positions [T, J], velocities
[T, J]}``, 100 Hz) when given, else ``loco.data.reference.load_gait_reference(
gait_reference)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import SimpleNamespace
from typing import Any

import numpy as np

from loco.envs.body import BodySpec
from loco.envs.l2m_state import L2MBody
from loco.envs.sim import BatchSim
from loco.envs.tasks.base import Task
from loco.envs.tasks.gait_reference import load_gait
from loco.envs.tasks.gait_tracker import GaitTracker
from loco.envs.tasks.reference_start import ReferenceStart


class AmputeeWalkTask(Task):
    name = "amputee_walk"

    def __init__(self, cfg: Mapping[str, Any], body: BodySpec, n: int) -> None:
        super().__init__(cfg, body, n)
        m = self.model
        self.l2m = L2MBody(body)
        self.fall_height = float(cfg["fall_height"])
        self.gait = load_gait(cfg)
        self.tracker = GaitTracker(cfg, self.gait, m, body, self.control_dt, n)
        self.mus = np.asarray(body.muscle_ids, int)
        self.mot = np.asarray(body.motor_ids, int)
        self.mot_act = np.array([m.actuator_actadr[a] for a in self.mot], int)
        gain, gear = m.actuator_gainprm[self.mot, 0], m.actuator_gear[self.mot, 0]
        self.mot_peak = np.abs(gain * gear)
        self.prev_x = np.zeros(n)
        self.ref_start = ReferenceStart(cfg, m, body, self.l2m, self.gait)
        if self.ref_start.curriculum is not None:
            raise ValueError("env.reference_init_blend_adapt paces starts by the metres walked, "
                             "which the Walk task measures; AmputeeWalk does not (yet)")
        nm = len(self.mus)
        self.groups = {
            "pelvis": (9, lambda s: s.q["pelvis"]),
            "grf": (6, lambda s: np.concatenate([s.q["r_leg"][:, :3], s.q["l_leg"][:, :3]], 1)),
            "joint_pos": (8, lambda s: s.joint_pos),
            "joint_vel": (8, lambda s: s.joint_vel),
            "muscle": (3 * nm, lambda s: s.muscle),
            "actuators": (6 * len(self.mot), lambda s: s.actuators),
        }
        if cfg["observe_phase"]:  # not in Table 3.1: for the BC prior
            self.groups["phase"] = (2, lambda s: s.phase_sc)

    @property
    def phase_off(self) -> np.ndarray:
        """Per-world start phase (reference initialisation; 0 for a standing start)."""
        return self.tracker.phase_off

    def phase_at(self, steps: np.ndarray) -> np.ndarray:
        """Each world's gait phase after ``steps`` control steps of its episode (Eq. 3.3's
        reference index): ``phase0`` plus the world's reference-initialised start."""
        return self.tracker.phase_at(steps)

    def initial_state(self, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        qpos, qvel, act = super().initial_state(idx)
        standing = qpos.copy()
        rows, phase, blend = self.ref_start.apply(qpos, qvel, self.rng, self.tracker.phase0)
        self.tracker.begin(idx, standing, rows, phase, blend)
        return qpos, qvel, act

    def reset(self, sim: BatchSim, idx: np.ndarray) -> None:
        super().reset(sim, idx)
        self.prev_x[idx] = sim.buf["qpos"][idx, self.l2m.root_q[0]]

    def state(self, sim: BatchSim, action: np.ndarray) -> SimpleNamespace:
        b = sim.buf
        q = self.l2m.compute(b)
        f = -b["actuator_force"][:, self.mus] / self.l2m.f0[self.mus]
        ln = (b["actuator_length"][:, self.mus] - self.l2m.lt[self.mus]) / self.l2m.l0[self.mus]
        vel = b["actuator_velocity"][:, self.mus] / self.l2m.l0[self.mus]
        force, speed = b["actuator_force"][:, self.mot], b["actuator_velocity"][:, self.mot]
        ctrl = np.clip(action[:, self.mot], sim.ctrl_low[self.mot], sim.ctrl_high[self.mot])
        acts = np.stack([force, speed, ctrl, b["act"][:, self.mot_act], force * speed,
                         force / self.mot_peak], 2).reshape(self.n, -1)
        x = q["root_q"][:, 0]
        return SimpleNamespace(
            n=self.n, q=q, action=action,
            joint_pos=np.concatenate([q["joints_r"][0], q["joints_l"][0]], 1),
            joint_vel=np.concatenate([q["joints_r"][1], q["joints_l"][1]], 1),
            muscle=np.concatenate([f, ln, vel], 1), actuators=acts,
            pelvis_dx=x - self.prev_x, pelvis_x=x, **self.tracker.state(b, self.t),
        )

    def fell(self, s: SimpleNamespace) -> np.ndarray:
        """[N] pelvis below ``fall_height``."""
        return s.q["root_q"][:, 1] < self.fall_height

    def terminated(self, s: SimpleNamespace) -> np.ndarray:
        return self.fell(s) | self.tracker.deviated(s)

    def commit(self, s: SimpleNamespace, idx: np.ndarray | None = None) -> None:
        if idx is None:
            self.prev_x[:] = s.pelvis_x
