"""Walk task, paper 000 section 2.1 with osim-rl L2M2019 semantics.

Observation (339 values): ``pelvis`` 9, ``r_leg`` 44, ``l_leg`` 44 (the 97-value L2M body
state, `loco.envs.l2m_state`), then ``v_tgt`` 242 (the 2 x 11 x 11 body-frame target field,
`loco.envs.vtgt`). osim-rl's flat vector puts ``v_tgt`` first; here the body state comes
first so ``observation[..., :97]`` is the paper's teacher input. 22 excitations in [0, 1]
in the body YAML's actuator order. Episode: ``max_episode_steps`` (1000; osim-rl uses 2500
at difficulty 3); terminated when the pelvis height is below ``fall_height`` (0.6 m).

Reward state for `loco.rewards`: L2M footstep accumulators (a new footstep is a foot whose
vertical GRF rises above 5 % of body weight), ``v_body`` / ``v_tgt`` (pelvis horizontal
velocity, target velocity at the pelvis), ``action``, the pelvis IMU roll/pitch/yaw, the
pelvis speed toward the target (``v_fwd``) and the upright gate of the forward terms
(``upright``: the pelvis above ``step_upright`` of its height at reset). What only some
terms or groups read comes from the optional pieces of `loco.envs.tasks.walk_pieces`, each
built when the config asks for it: body points (Eq. 11), the Stand score's state, step
advance, the gait clock and imitation inputs of paper 002 (with ``observe_phase``, the
``phase`` group), the forward-speed terms, the IMU reference (Eq. 10), ``v_tgt_here``.

``env.reference_init=p`` starts a reset world mid-gait with probability p (reference state
initialisation, `loco.envs.tasks.reference_start`; not in paper 000: a way to show the agent
walking states it cannot reach from standing), its keys in `loco.envs.config.StartConfig`.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import SimpleNamespace
from typing import Any

import mujoco
import numpy as np

from loco.envs.body import BodySpec, BodySpecError
from loco.envs.l2m_state import L2MBody, start_height_problem
from loco.envs.sim import BatchSim
from loco.envs.tasks.base import Task
from loco.envs.tasks.gait_reference import load_gait
from loco.envs.tasks.imu import quat_to_rpy
from loco.envs.tasks.reference_start import ReferenceStart
from loco.envs.tasks.walk_pieces import PIECES, GaitClock, Piece, body_parts, heading
from loco.envs.vtgt import VTgtField

CONTACT = 0.05  # fraction of body weight that counts as foot contact (osim-rl)


class WalkTask(Task):
    name = "walk"

    def __init__(self, cfg: Mapping[str, Any], body: BodySpec, n: int) -> None:
        super().__init__(cfg, body, n)
        self.l2m = L2MBody(body)
        m = self.model
        terms = set(self.reward.names)
        self.fall_height = float(cfg["fall_height"])
        fallen = start_height_problem(self.l2m, self.fall_height)
        if fallen:  # every episode would end after its first step
            raise BodySpecError(fallen)
        self.field = VTgtField(n, int(cfg["difficulty"]), float(cfg["field_spacing"]),
                               tuple(cfg["sink_r"]), rng=self.rng,
                               reach_m=cfg["target_reach_m"])
        self.pelvis_body, self.foot_l, self.foot_r, self.head_site = body_parts(m, cfg["parts"])
        ids = dict(zip(("pelvis", "foot_l", "foot_r", "head"),
                       (self.pelvis_body, self.foot_l, self.foot_r, self.head_site)))
        missing = [k for k, i in ids.items() if i < 0]
        if missing:
            bodies = [m.body(i).name for i in range(1, m.nbody)]
            sites = [m.site(i).name for i in range(m.nsite)]
            raise BodySpecError(
                f"body {body.name} has no " + ", ".join(
                    f"{'site' if k == 'head' else 'body'} {cfg['parts'][k]!r} (env.parts.{k})"
                    for k in missing)
                + f"; set env.parts to names of its bodies {bodies} (head: a site, {sites})")
        quat = body.imu.get("framequat", "imu_quat")
        s = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, quat)
        if s < 0:
            sensors = [m.sensor(i).name for i in range(m.nsensor)]
            raise BodySpecError(
                f"body {body.name} has no framequat sensor {quat!r}: the walk task reads the "
                "pelvis orientation from the one named by imu.framequat in the body YAML "
                f"(default imu_quat); its sensors are {sensors}")
        self.quat_adr = int(m.sensor_adr[s])
        self.contact = np.ones((n, 2), bool)
        self.x0 = np.zeros(n)  # pelvis x at reset (`episode_forward`)
        self.height0 = np.zeros(n)  # pelvis height at reset (the upright gate)
        self.acc_t, self.acc_v, self.acc_e = np.zeros(n), np.zeros((n, 2)), np.zeros(n)
        self.step_upright = float(cfg["step_upright"])
        wanted = [P for P in PIECES if P.wanted(cfg, terms)]
        # the measured gait cycle: for a clock, or for mid-gait starts
        self.gait = (load_gait(cfg) if GaitClock in wanted or cfg["reference_init"] > 0
                     else None)
        self.ref_start = ReferenceStart(cfg, m, body, self.l2m, self.gait)
        self.start_phase = np.full(n, np.nan)  # reference phase of a mid-gait start, else NaN
        self.start_blend = np.full(n, np.nan)  # its blend (`reference_init_blend`), else NaN
        self.start_paced = np.full(n, np.nan)  # the scale its start curriculum paces, else NaN
        self.tracker = None  # the gait clock's `GaitTracker`, if the task has one
        self.pieces: list[Piece] = []
        for P in wanted:  # in order: a piece may read what earlier ones set up
            self.pieces.append(P(self))
            if isinstance(self.pieces[-1], GaitClock):
                self.tracker = self.pieces[-1].tracker
        extra = [f for piece in self.pieces for f in piece.fields if f not in Task.fields]
        self.fields = Task.fields + tuple(dict.fromkeys(extra))
        self.groups = {
            "pelvis": (9, lambda s: s.q["pelvis"]),
            "r_leg": (44, lambda s: s.q["r_leg"]),
            "l_leg": (44, lambda s: s.q["l_leg"]),
            "v_tgt": (242, lambda s: s.v_tgt_field.reshape(self.n, -1)),
        }
        for piece in self.pieces:
            self.groups |= piece.groups

    def piece(self, name: str) -> Piece:
        """The task's piece of class ``name`` (e.g. "Stepping")."""
        found = [p for p in self.pieces if type(p).__name__ == name]
        if not found:
            raise KeyError(f"the walk task has no {name} piece; it has "
                           f"{[type(p).__name__ for p in self.pieces]}")
        return found[0]

    def seed(self, seed: int | None) -> None:
        super().seed(seed)
        self.field.rng = self.rng

    @property
    def curricula(self) -> dict[str, Any]:
        """The assist's, the start scale's and the pieces' self-paced schedules
        (`loco.envs.curriculum`)."""
        out = super().curricula
        if self.ref_start.curriculum is not None:
            out["start"] = self.ref_start.curriculum
        for piece in self.pieces:
            out |= piece.curricula
        return out

    @staticmethod
    def pose(q: dict[str, np.ndarray]) -> np.ndarray:
        """Pelvis (x, y = left, yaw) [N, 3] from the L2M state (OpenSim: x forward, z right)."""
        rq = q["root_q"]
        return np.stack([rq[:, 0], -rq[:, 2], rq[:, 5]], 1)

    @staticmethod
    def v_body(q: Mapping[str, np.ndarray]) -> np.ndarray:
        """Pelvis horizontal velocity [N, 2] (x forward, y left) from the L2M state."""
        rv = q["root_v"]
        return np.stack([rv[:, 0], -rv[:, 2]], 1)

    def initial_state(self, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        qpos, qvel, act = super().initial_state(idx)
        phase0 = self.tracker.phase0 if self.tracker is not None else 0.0
        standing = qpos.copy()
        rows, phase, blend = self.ref_start.apply(qpos, qvel, self.rng, phase0)
        self.start_phase[idx] = np.nan
        self.start_phase[np.asarray(idx)[rows]] = phase
        self.start_blend[idx] = np.nan
        self.start_blend[np.asarray(idx)[rows]] = blend
        self.start_paced[idx] = np.nan
        self.start_paced[np.asarray(idx)[rows]] = self.ref_start.paced
        if self.tracker is not None:  # the imitation target runs from the start phase
            self.tracker.begin(idx, standing, rows, phase, blend)
        return qpos, qvel, act

    def reset(self, sim: BatchSim, idx: np.ndarray) -> None:
        if self.ref_start.curriculum is not None:  # ended episodes pace the start blend or speed
            done = self.t[idx] > 0
            self.ref_start.curriculum.episodes_ended(self.start_paced[idx][done],
                                                     self.episode_forward(sim, idx)[done])
        super().reset(sim, idx)
        q = self.l2m.compute(sim.buf)
        self.field.reset(idx, self.pose(q)[idx])
        self.contact[idx] = True
        self.acc_t[idx], self.acc_v[idx], self.acc_e[idx] = 0.0, 0.0, 0.0
        self.height0[idx] = q["pelvis"][idx, 0]
        self.x0[idx] = self.pose(q)[idx, 0]
        for piece in self.pieces:
            piece.reset(sim, idx, q)

    def episode_forward(self, sim: BatchSim, idx: np.ndarray) -> np.ndarray:
        """Pelvis forward (world x) displacement of worlds ``idx`` since their reset."""
        return self.pose(self.l2m.compute(sim.buf))[idx, 0] - self.x0[idx]

    def episode_targets(self, idx: np.ndarray) -> np.ndarray | None:
        """Targets worlds ``idx`` reached since their reset (None at difficulty 0)."""
        return self.field.reached(idx) if self.field.difficulty else None

    def state(self, sim: BatchSim, action: np.ndarray) -> SimpleNamespace:
        q = self.l2m.compute(sim.buf)
        dt = self.control_dt
        pose = self.pose(q)
        v_body = self.v_body(q)
        v_tgt = self.field.at(pose[:, None, :2])[:, 0]
        contact = np.stack([q["grf_r"][:, 2], q["grf_l"][:, 2]], 1) > CONTACT
        touchdown = contact & ~self.contact  # [N, 2 (right, left)]
        quat = sim.buf["sensordata"][:, self.quat_adr:self.quat_adr + 4]
        ctx: dict[str, Any] = dict(
            n=self.n, q=q, pose=pose, action=action, v_body=v_body, v_tgt=v_tgt,
            v_tgt_field=self.field.local(pose), contact=contact, touchdown=touchdown,
            footstep_new=touchdown.any(1),
            step_duration=self.acc_t + dt, step_del_v=self.acc_v + (v_body - v_tgt) * dt,
            step_effort=self.acc_e + (q["activation"] ** 2).sum(1) * dt,
            activation=q["activation"], imu_rpy=quat_to_rpy(quat),
            imu_ref_rpy=np.zeros((self.n, 3)),
            # the pelvis speed toward the target, and the gate of the forward terms: the
            # pelvis above `step_upright` of its height at reset
            v_fwd=np.einsum("ni,ni->n", v_body, heading(v_tgt)),
            upright=q["pelvis"][:, 0] >= self.step_upright * self.height0,
        )
        for piece in self.pieces:
            ctx |= piece.state(sim, ctx)
        return SimpleNamespace(**ctx)

    def fell(self, s: SimpleNamespace) -> np.ndarray:
        """[N] pelvis below ``fall_height``."""
        return s.q["root_q"][:, 1] < self.fall_height

    def terminated(self, s: SimpleNamespace) -> np.ndarray:
        out = self.fell(s)
        for piece in self.pieces:
            ended = piece.ended(s)
            if ended is not None:
                out = out | ended
        return out

    def advance_field(self, s: SimpleNamespace) -> None:
        """Move the target field on after a step (its timers, a new sink once reached)."""
        self.field.update(s.pose, self.control_dt)

    def commit(self, s: SimpleNamespace, idx: np.ndarray | None = None) -> None:
        if idx is not None:  # after a reset: memory was set in `reset`
            return
        keep = ~s.footstep_new
        self.acc_t = np.where(keep, s.step_duration, 0.0)
        self.acc_v = np.where(keep[:, None], s.step_del_v, 0.0)
        self.acc_e = np.where(keep, s.step_effort, 0.0)
        self.advance_field(s)
        self.contact = s.contact
        for piece in self.pieces:
            piece.commit(s)
