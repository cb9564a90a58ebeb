"""Walk task, paper 000 section 2.1 with osim-rl L2M2019 semantics.

Observation (339 values): ``pelvis`` 9, ``r_leg`` 44, ``l_leg`` 44 (the 97-value L2M body
state, `loco.envs.l2m_state`), then ``v_tgt`` 242 (the 2 x 11 x 11 body-frame target field,
`loco.envs.vtgt`). osim-rl's flat vector puts ``v_tgt`` first; here the body state comes
first so ``observation[..., :97]`` is the paper's teacher input. 22 excitations in [0, 1]
in the body YAML's actuator order. Episode: ``max_episode_steps`` (1000; osim-rl uses 2500
at difficulty 3); terminated when the pelvis height is below ``fall_height`` (0.6 m).

Reward state for `loco.rewards`: L2M footstep accumulators (a new footstep is a foot whose
vertical GRF rises above 5 % of body weight), ``v_body`` / ``v_tgt`` (pelvis horizontal
velocity, target velocity at the pelvis), head/feet positions relative to the pelvis
(Eq. 11), ``action``, and the pelvis IMU roll/pitch/yaw with the reference at each world's
time (Eq. 10), and for ``step_advance`` the forward advance of a foot at its touchdown since its
previous one (``step_advance``, [N]; paid while the pelvis is above ``step_upright`` of
its height at reset), and for ``upright_progress`` the metres the pelvis moved along the
target direction in this step, under the same upright gate, and for ``imitation_speed``
(`loco.rewards.imitation`) that speed averaged over ``imitation.speed_tau`` s
(`SpeedAverage`), 0 while the pelvis is below the gate. The IMU reference is read from
``imu_reference_array`` ([T, 3] roll, pitch, yaw, rad, at 100 Hz) when given, else
``loco.data.reference.load_imu_reference(imu_reference)``; it is only loaded when an
``imu_*`` term is in the reward. It is read at each world's time from its start (held at
its last row), or, when the task has a gait clock (imitation terms or ``observe_phase``),
as the measured cycle at each world's phase, so that a mid-gait start is compared with the
pelvis at its own start phase.

``+env.reference_init=p`` starts a reset world mid-gait with probability p (reference state
initialisation, `loco.envs.tasks.reference_start`: the stance foot planted, or with
``+env.reference_init_plant=false`` the pelvis at ``+env.reference_init_speed``, 1.2 m/s;
``+env.gait_reference`` as for AmputeeWalk): not in paper 000, a way to show the agent
walking states it cannot reach from standing. The imitation terms of paper 002
(``imitation_pos``, ``imitation_vel``; ``+env.imitation={joints, alpha_pos, alpha_vel,
phase0, max_error}``, default the six sagittal joints) track the reference from that start
phase (phase0 for a standing start); ``max_error`` ends an episode that leaves the reference
pose; ``+env.observe_phase=true`` adds the phase as a ``phase`` observation group (sin, cos).
``+env.observe_target=true`` adds ``v_tgt_here``, the target velocity at the pelvis in the body
frame (the centre of the ``v_tgt`` field): with ``obs_exclude=[v_tgt]`` the only sign of the
body's heading (the L2M state has the yaw rate, not the yaw), which a walker without a yaw
spring (`loco.envs.assist`) needs to keep walking toward the target.
``+env.imitation.onset_s=T`` eases the imitation target (and the ``imitation_speed``
reference) in from a start's own pose over T s (gait initiation,
`loco.envs.tasks.reference_start.GaitTracker`) and observes how far it has (``onset``).
"""

from __future__ import annotations

from collections.abc import Mapping
from types import SimpleNamespace
from typing import Any

import mujoco
import numpy as np

from loco.data.cycle import interp_phase
from loco.envs.body import BodySpec
from loco.envs.l2m_state import L2MBody
from loco.envs.sim import BatchSim
from loco.envs.tasks.base import Task
from loco.envs.tasks.imu import load_imu_reference, quat_to_rpy
from loco.envs.tasks.reference_start import (
    GaitTracker,
    ReferenceStart,
    load_gait,
    pelvis_cycle,
)
from loco.envs.tasks.stand import leg_joint_angles, posture
from loco.envs.vtgt import VTgtField

CONTACT = 0.05  # fraction of body weight that counts as foot contact (osim-rl)


class WalkTask(Task):
    name = "walk"

    def __init__(self, cfg: Mapping[str, Any], body: BodySpec, n: int) -> None:
        super().__init__(cfg, body, n)
        self.l2m = L2MBody(body)
        m = self.model
        self.stepping = "step_advance" in self.reward.names
        self.progress = "upright_progress" in self.reward.names
        self.speed = SpeedAverage(cfg, n) if "imitation_speed" in self.reward.names else None
        # gather xpos only if needed
        self.positions = self.stepping or "crossing_legs" in self.reward.names
        if self.positions:
            self.fields = Task.fields + ("xpos", "site_xpos")
        self.fall_height = float(cfg.get("fall_height", 0.6))
        self.field = VTgtField(
            n, int(cfg.get("difficulty", 1)), float(cfg.get("field_spacing", 0.5)),
            tuple(cfg.get("sink_r", (5.0, 7.0))), rng=self.rng,
        )
        names = cfg.get("parts") or {}
        bid = lambda k, d: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, names.get(k, d))  # noqa: E731
        self.pelvis_body, self.foot_l, self.foot_r = (
            bid("pelvis", "pelvis"), bid("foot_l", "toes_l"), bid("foot_r", "toes_r"))
        self.head_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, names.get("head", "head"))
        if min(self.pelvis_body, self.foot_l, self.foot_r, self.head_site) < 0:
            raise ValueError(f"body {body.name} lacks the parts {dict(names)} the walk task reads")
        s = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, body.imu.get("framequat", "imu_quat"))
        self.quat_adr = int(m.sensor_adr[s])
        imu_terms = [t for t in self.reward.names if t.startswith("imu_")]
        self.imu_ref = load_imu_reference(cfg) if imu_terms else np.zeros((1, 3))
        self.contact = np.ones((n, 2), bool)
        self.x0 = np.zeros(n)  # pelvis x at reset (`episode_forward`)
        self.acc_t = np.zeros(n)
        self.acc_v = np.zeros((n, 2))
        self.acc_e = np.zeros(n)
        # the Stand score terms (`stand_*`, paper 004 Eq. 1-8) as dense shaping, if listed
        self.posture = any(t.startswith("stand_") for t in self.reward.names)
        self.height0, self.prev_angles = np.zeros(n), np.zeros((n, 8))
        self.step_upright = float(cfg.get("step_upright", 0.9))
        self.touch_xy = np.zeros((n, 2, 2))  # (right, left) foot at its last touchdown
        self.imitating = bool({"imitation_pos", "imitation_vel"} & set(self.reward.names))
        observe_phase = bool(cfg.get("observe_phase", False))
        gait = load_gait(cfg) if (self.imitating or observe_phase
                                  or float(cfg.get("reference_init", 0.0) or 0.0) > 0) else None
        self.ref_start = ReferenceStart(cfg, m, body, self.l2m, gait)
        self.start_phase = np.full(n, np.nan)  # reference phase of a mid-gait start, else NaN
        self.start_blend = np.full(n, np.nan)  # its blend (`reference_init_blend`), else NaN
        self.start_paced = np.full(n, np.nan)  # the scale its start curriculum paces, else NaN
        self.tracker = (GaitTracker(cfg, gait, m, body, self.control_dt, n)
                        if self.imitating or observe_phase else None)
        # with a gait clock the IMU reference is the measured cycle read at each world's phase
        # (mid-gait starts begin at theirs), else the trace from its start, held at its end
        self.imu_cycle = (pelvis_cycle(self.imu_ref, len(gait.positions), self.control_dt)[0]
                          if imu_terms and self.tracker is not None else None)
        self.groups = {
            "pelvis": (9, lambda s: s.q["pelvis"]),
            "r_leg": (44, lambda s: s.q["r_leg"]),
            "l_leg": (44, lambda s: s.q["l_leg"]),
            "v_tgt": (242, lambda s: s.v_tgt_field.reshape(self.n, -1)),
        }
        if observe_phase:  # the reference gait's phase (with imitation terms; not in paper 000)
            self.groups["phase"] = (2, lambda s: s.phase_sc)
        if cfg.get("observe_target", False):  # the field's centre: the heading without v_tgt
            self.groups["v_tgt_here"] = (2, lambda s: s.v_tgt_field[:, :, 5, 5])
        if self.tracker is not None and self.tracker.onset > 0:  # imitation.onset_s easing
            self.groups["onset"] = (1, lambda s: s.onset_w[:, None])

    def seed(self, seed: int | None) -> None:
        super().seed(seed)
        self.field.rng = self.rng

    def _pose(self, q: dict[str, np.ndarray]) -> np.ndarray:
        rq = q["root_q"]  # OpenSim: x forward, z right -> pose (x, y = left, yaw)
        return np.stack([rq[:, 0], -rq[:, 2], rq[:, 5]], 1)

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
        self.field.reset(idx, self._pose(q)[idx])
        self.contact[idx] = True
        self.acc_t[idx], self.acc_v[idx], self.acc_e[idx] = 0.0, 0.0, 0.0
        self.height0[idx] = q["pelvis"][idx, 0]
        self.x0[idx] = self._pose(q)[idx, 0]
        if self.speed is not None:  # the average starts at the reset state's speed
            v_tgt = self.field.at(self._pose(q)[:, None, :2])[idx, 0]
            self.speed.avg[idx] = np.einsum("ni,ni->n", _v_body(q)[idx], _heading(v_tgt))
        self.prev_angles[idx] = leg_joint_angles(q)[idx]
        if self.stepping:
            self.touch_xy[idx] = self._feet_xy(sim.buf["xpos"])[idx]

    def episode_forward(self, sim: BatchSim, idx: np.ndarray) -> np.ndarray:
        """Pelvis forward (world x) displacement of worlds ``idx`` since their reset."""
        return self._pose(self.l2m.compute(sim.buf))[idx, 0] - self.x0[idx]

    def _feet_xy(self, xpos: np.ndarray) -> np.ndarray:
        """Horizontal positions [N, 2 (right, left), 2] of the feet (MuJoCo world frame)."""
        return xpos[:, [self.foot_r, self.foot_l], :2]

    def _step_advance(self, feet, touch, v_tgt, height) -> np.ndarray:
        """Forward advance (along the target velocity) of each foot that touches down now
        (`touch` [N, 2]), since its previous touchdown, summed over the feet; 0 unless the
        pelvis is upright. Not in paper 000: a forward incentive that pays steps, not the
        forward fall."""
        adv = np.einsum("nfi,ni->nf", feet - self.touch_xy, _heading(v_tgt))
        return np.where(touch, adv, 0.0).sum(1) * self._upright(height)

    def _upright(self, height: np.ndarray) -> np.ndarray:
        """Pelvis above `step_upright` of its height at reset: the gate of the forward terms."""
        return height >= self.step_upright * self.height0

    def state(self, sim: BatchSim, action: np.ndarray) -> SimpleNamespace:
        q = self.l2m.compute(sim.buf)
        dt = self.control_dt
        pose = self._pose(q)
        v_body = _v_body(q)
        v_tgt = self.field.at(pose[:, None, :2])[:, 0]
        contact = np.stack([q["grf_r"][:, 2], q["grf_l"][:, 2]], 1) > CONTACT
        touchdown = contact & ~self.contact  # [N, 2 (right, left)]
        new = touchdown.any(1)
        if self.positions:
            xpos, sxp = sim.buf["xpos"], sim.buf["site_xpos"]
            pelvis = xpos[:, self.pelvis_body]
            rel = dict(head_rel=sxp[:, self.head_site] - pelvis,
                       foot_l_rel=xpos[:, self.foot_l] - pelvis,
                       foot_r_rel=xpos[:, self.foot_r] - pelvis)
        else:
            rel = {}
        quat = sim.buf["sensordata"][:, self.quat_adr:self.quat_adr + 4]
        imu_ref = (self.imu_ref[np.minimum(self.t, len(self.imu_ref) - 1)]
                   if self.imu_cycle is None
                   else interp_phase(self.imu_cycle, self.tracker.phase_at(self.t)))
        if self.posture:
            rel |= posture(q, self.height0, self.prev_angles)
            rel.pop("activation")
        if self.stepping:
            rel["feet_xy"] = self._feet_xy(sim.buf["xpos"])
            rel["step_advance"] = self._step_advance(rel["feet_xy"], touchdown, v_tgt,
                                                     q["pelvis"][:, 0])
        if self.tracker is not None:  # imitation inputs (paper 002 Eq. 3.3) and the phase
            rel |= self.tracker.state(sim.buf, self.t)
        if self.speed is not None or self.progress:  # pelvis speed toward the target
            v_fwd = np.einsum("ni,ni->n", v_body, _heading(v_tgt))
            upright = self._upright(q["pelvis"][:, 0])
        if self.speed is not None:  # averaged (`imitation_speed`)
            rel |= self.speed.state(v_fwd, upright, dt)
            if self.tracker is not None and self.tracker.onset > 0:  # eased in with the pose
                rel["speed_ref"] = rel["speed_ref"] * rel["onset_w"]
        if self.progress:  # metres moved along the target direction this step, if upright
            rel["upright_progress"] = v_fwd * dt * upright
        return SimpleNamespace(
            n=self.n, q=q, pose=pose, action=action, v_body=v_body, v_tgt=v_tgt,
            v_tgt_field=self.field.local(pose), contact=contact, touchdown=touchdown,
            footstep_new=new,
            step_duration=self.acc_t + dt, step_del_v=self.acc_v + (v_body - v_tgt) * dt,
            step_effort=self.acc_e + (q["activation"] ** 2).sum(1) * dt,
            activation=q["activation"], imu_rpy=quat_to_rpy(quat),
            imu_ref_rpy=imu_ref, **rel,
        )

    def fell(self, s: SimpleNamespace) -> np.ndarray:
        """[N] pelvis below ``fall_height``."""
        return s.q["root_q"][:, 1] < self.fall_height

    def terminated(self, s: SimpleNamespace) -> np.ndarray:
        fell = self.fell(s)
        return fell | self.tracker.deviated(s) if self.tracker is not None else fell

    def commit(self, s: SimpleNamespace, idx: np.ndarray | None = None) -> None:
        if idx is not None:  # after a reset: memory was set in `reset`
            return
        keep = ~s.footstep_new
        self.acc_t = np.where(keep, s.step_duration, 0.0)
        self.acc_v = np.where(keep[:, None], s.step_del_v, 0.0)
        self.acc_e = np.where(keep, s.step_effort, 0.0)
        self.field.update(s.pose, self.control_dt)
        if self.posture:
            self.prev_angles[:] = s.joint_angles
        if self.stepping:
            self.touch_xy = np.where(s.touchdown[..., None], s.feet_xy, self.touch_xy)
        self.contact = s.contact
        if self.speed is not None:
            self.speed.avg = s.speed_raw


class SpeedAverage:
    """Pelvis forward speed, exponentially averaged over ``imitation.speed_tau`` s (default
    0.5, about half the reference gait period, so a step's speed swing averages out), and
    its target ``imitation.speed`` (default 1.242 m/s: the cycle mean of ``pelvis_vel_X`` in the
    reference gait cycle, `assets/reference/SOURCES.md`) for the ``imitation_speed`` term."""

    def __init__(self, cfg: Mapping[str, Any], n: int) -> None:
        imit = dict(cfg.get("imitation") or {})
        self.ref = float(imit.get("speed", 1.242))
        self.tau = float(imit.get("speed_tau", 0.5))
        self.alpha = float(imit.get("alpha_speed", 4.0))
        if not self.tau > 0 or not self.alpha > 0:
            raise ValueError(f"env.imitation.speed_tau={self.tau}, alpha_speed={self.alpha}: "
                             "both must be positive (s, and (s/m)^2)")
        self.avg = np.zeros(n)

    def state(self, v_fwd: np.ndarray, upright: np.ndarray, dt: float) -> dict[str, Any]:
        """The updated average (``speed_raw``, kept by `commit`) and the term's inputs; the
        paid average is 0 while the pelvis is below the upright gate."""
        raw = self.avg + min(dt / self.tau, 1.0) * (v_fwd - self.avg)
        return dict(speed_raw=raw, speed_avg=np.where(upright, raw, 0.0),
                    speed_ref=self.ref, alpha_speed=self.alpha)


def _v_body(q: Mapping[str, np.ndarray]) -> np.ndarray:
    """Pelvis horizontal velocity [N, 2] (x forward, y left) from the L2M state."""
    rv = q["root_v"]
    return np.stack([rv[:, 0], -rv[:, 2]], 1)


def _heading(v_tgt: np.ndarray) -> np.ndarray:
    """Unit vectors [N, 2] along the target velocity (0 where it vanishes)."""
    speed = np.linalg.norm(v_tgt, axis=1, keepdims=True)
    return np.divide(v_tgt, speed, out=np.zeros_like(v_tgt), where=speed > 1e-6)
