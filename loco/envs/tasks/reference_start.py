"""Reference gait cycle and reference state initialisation (DeepMimic, Peng et al. 2018).

A reset world starts, with probability ``reference_init``, at a uniformly drawn phase of the
reference cycle: the joints the reference and the body share at the reference angles and
velocities, the pelvis lifted or lowered so that its lowest point keeps the keyframe's
ground clearance, and moving so that the stance foot (the foot whose contact geom is
lowest) stands still: the reference's joint velocities then carry the pelvis forward at the
speed this body's legs give them. ``reference_init_plant: false`` instead moves the pelvis
forward at ``reference_init_speed`` (m/s, 1.2), which leaves the stance foot sliding
(up to 0.7 m/s sideways, 0.4 m/s forward on this reference; the behaviour before
2026-12-17). ``reference_init_vel_scale`` (a number, or [lo, hi] drawn per start; default 1)
scales the start's joint velocities and pelvis speed: 0 starts the body at rest in the
reference pose (a staggered stance at double support), for a curriculum from mid-gait
starts down to gait initiation. ``reference_init_blend`` (likewise; default 1) is the
fraction of the way from the standing keyframe's joint angles to the reference pose, the
velocities scaled with it: 0 is a standing start whose imitation clock begins at the drawn
phase. ``reference_init_vel_blend: false`` leaves the velocities at the velocity scale alone,
whatever the blend: a blend-0 start is then the standing pose moving with the gait's speed
(a push from behind at the cycle's phase), to teach a first step with momentum before the
momentum is taken away (session 25). ``reference_init_phase`` (a fraction of the cycle, or
[lo, hi] with hi - lo <= 1, wrapping past 1; default [0, 1]) is where the start's phase is
drawn: a controller's gait clock is its own, so a standing start may begin it wherever gait
initiation is easiest.
``reference_init_pelvis: true`` also sets the pelvis orientation and its rates from
the measured pelvis IMU cycle (`loco.envs.tasks.imu`, the same trace as the joints, phase 0
at left heel strike) before the stance foot is planted. ``reference_init_blend_adapt``
lowers the blend range's bottom as the walker learns to walk from it
(`loco.envs.tasks.start_curriculum`; with its ``paces: velocity``, the velocity scale's
bottom instead). Without it the pelvis stays level
while the reference's hip adduction swings the legs, and on the 3D body the plant throws the
pelvis sideways at up to 1.1 m/s (measured: within 0.38 m/s) and forward at up to 2 m/s;
with it, within 0.75 and 1.8 m/s (session 19). Used by the
AmputeeWalk task (paper 002, against its standing-start local optimum) and the Walk task
(mid-gait starts for paper 000's agent; not in that paper).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np

from loco.data.cycle import interp_phase, periodic_derivative
from loco.envs.body import BodySpec
from loco.envs.l2m_state import L2MBody
from loco.envs.tasks.imu import load_imu_reference, quat_to_rpy
from loco.envs.tasks.start_curriculum import blend_curriculum


class _InlineGait:
    """A reference cycle given inline in the config (tests, quick experiments)."""

    def __init__(self, raw: Mapping[str, Any], dt: float) -> None:
        self.dt = dt
        self.names = list(raw["names"])
        self.positions = np.asarray(raw["positions"], float)
        self.velocities = np.asarray(raw["velocities"], float)

    def at_phase(self, phase: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        i = np.floor(np.asarray(phase) * len(self.positions)).astype(int) % len(self.positions)
        return self.positions[i], self.velocities[i]


def load_gait(cfg: Mapping[str, Any]):
    """The reference gait cycle: ``gait_reference_array`` ({names, positions [T, J],
    velocities [T, J]} at the control step) if given, else
    ``loco.data.reference.load_gait_reference(gait_reference)``."""
    dt = float(cfg.get("control_dt", 0.01))
    if cfg.get("gait_reference_array") is not None:
        return _InlineGait(cfg["gait_reference_array"], dt)
    try:
        from loco.data.reference import load_gait_reference
    except ImportError as e:
        raise ImportError(f"a reference gait is needed: loco.data is not "
                          f"available ({e}); set env.gait_reference_array") from e
    ref = load_gait_reference(cfg.get("gait_reference"))
    if abs(float(ref.dt) - dt) > 1e-9:
        raise ValueError(f"gait reference dt={ref.dt} differs from the control step {dt}")
    return ref


def _scale_range(value: Any, key: str) -> tuple[float, float]:
    """A scale setting (``reference_init_vel_scale``, ``_blend``) as (lo, hi): s is [s, s]."""
    lo, hi = (value, value) if np.isscalar(value) else tuple(value)
    lo, hi = float(lo), float(hi)
    if not 0.0 <= lo <= hi:
        raise ValueError(f"env.{key}={value}: a number >= 0 or [lo, hi] with 0 <= lo <= hi "
                         "(1: the reference's, 0: at rest / the standing pose)")
    return lo, hi


def _phase_range(value: Any) -> tuple[float, float]:
    """``reference_init_phase`` as (lo, hi), hi - lo in [0, 1]: a number p is [p, p]."""
    lo, hi = (value, value) if np.isscalar(value) else tuple(value)
    lo, hi = float(lo), float(hi)
    if not (0.0 <= hi - lo <= 1.0 and np.isfinite(lo)):
        raise ValueError(f"env.reference_init_phase={value}: a cycle fraction or [lo, hi] "
                         "with 0 <= hi - lo <= 1 (e.g. [0.9, 1.1] wraps past heel strike)")
    return lo, hi


def pelvis_cycle(ref: np.ndarray, n: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Pelvis roll, pitch, yaw [n, 3] over one gait cycle of ``n`` control steps and their
    rates (rad/s), from the IMU reference ``ref`` [T, 3] (the cycle repeated from left heel
    strike, `loco.envs.tasks.imu.load_imu_reference`)."""
    if len(ref) < n:
        raise ValueError(f"the IMU reference has {len(ref)} rows, fewer than the gait cycle's "
                         f"{n} (reference_init_pelvis, and imu_* terms with a gait clock, read "
                         "one cycle of it); give a trace of at least one cycle")
    if len(ref) >= 2 * n and not np.allclose(ref[n:2 * n], ref[:n], atol=1e-6):
        raise ValueError("the IMU reference does not repeat with the gait cycle's period "
                         f"({n} steps); it must be the same measured cycle as the gait")
    rpy = ref[:n]
    return rpy, periodic_derivative(rpy, dt)


def _draw(rng: np.random.Generator, bounds: tuple[float, float], n: int) -> np.ndarray:
    """n draws from [lo, hi]; none from the generator when lo == hi (the default's stream)."""
    lo, hi = bounds
    return rng.uniform(lo, hi, n) if hi > lo else np.full(n, lo)


class ReferenceStart:
    """Puts reset worlds mid-gait (see module docs); ``prob`` 0 leaves every reset as is."""

    def __init__(self, cfg: Mapping[str, Any], model: mujoco.MjModel, body: BodySpec,
                 l2m: L2MBody, gait: Any = None) -> None:
        self.prob = float(cfg.get("reference_init", 0.0) or 0.0)
        if not 0.0 <= self.prob <= 1.0:
            raise ValueError(f"env.reference_init={self.prob} is a probability in [0, 1]")
        self.curriculum = None
        self.paced = np.zeros(0)  # per start row of the last `apply`: the curriculum's scale
        if self.prob <= 0.0:
            if cfg.get("reference_init_blend_adapt"):
                raise ValueError("env.reference_init_blend_adapt needs mid-gait starts: set "
                                 "env.reference_init > 0")
            return
        self.gait = gait if gait is not None else load_gait(cfg)
        self.speed = float(cfg.get("reference_init_speed", 1.2))
        self.plant = bool(cfg.get("reference_init_plant", True))
        self.vel_scale = _scale_range(cfg.get("reference_init_vel_scale", 1.0),
                                      "reference_init_vel_scale")
        self.blend = _scale_range(cfg.get("reference_init_blend", 1.0), "reference_init_blend")
        self.phase = _phase_range(cfg.get("reference_init_phase", [0.0, 1.0]))
        self.vel_blend = bool(cfg.get("reference_init_vel_blend", True))
        if self.blend[1] > 1.0:
            raise ValueError(f"env.reference_init_blend={self.blend}: fractions in [0, 1] "
                             "(0: the standing keyframe's pose, 1: the reference pose)")
        self.curriculum = blend_curriculum(  # a self-paced lower bound, maybe
            cfg, {"blend": self.blend, "velocity": self.vel_scale})
        self.model, self.l2m = model, l2m
        self.feet = np.array([model.geom(g).id for gs in body.feet.values() for g in gs], int)
        slides = [j for j in body.root_joints
                  if model.joint(j).type[0] == mujoco.mjtJoint.mjJNT_SLIDE]
        self.slide_jnt = np.array([model.joint(j).id for j in slides], int)
        self.slide_v = np.array([model.joint(j).dofadr[0] for j in slides], int)
        shared = [j for j in self.gait.names if j in body.joints]
        if not shared:
            raise KeyError(f"the reference gait's joints {self.gait.names} are none of the "
                           f"body's ({body.joints}): env.reference_init needs shared joints")
        self.cols = np.array([self.gait.names.index(j) for j in shared], int)
        self.q_adr = np.array([model.joint(j).qposadr[0] for j in shared], int)
        self.v_adr = np.array([model.joint(j).dofadr[0] for j in shared], int)
        self._scratch = mujoco.MjData(model)
        self.pelvis = None
        if cfg.get("reference_init_pelvis", False):
            self.pelvis = pelvis_cycle(load_imu_reference(cfg), len(self.gait.positions),
                                       float(cfg.get("control_dt", 0.01)))
            hinges = [j for j in body.root_joints
                      if model.joint(j).type[0] == mujoco.mjtJoint.mjJNT_HINGE]
            if not hinges or body.imu_site < 0:
                raise KeyError(f"env.reference_init_pelvis needs hinge root joints and an IMU "
                               f"site; body {body.name} has root joints {body.root_joints}")
            self.hinge_q = np.array([model.joint(j).qposadr[0] for j in hinges], int)
            self.hinge_v = np.array([model.joint(j).dofadr[0] for j in hinges], int)
            self.imu_site = body.imu_site
        self._geoms = np.flatnonzero((model.geom_bodyid != 0)
                                     & ((model.geom_contype | model.geom_conaffinity) != 0))

    def _lowest(self, qpos: np.ndarray) -> float:
        """Height of the body's lowest collision point (bounding spheres) at ``qpos``."""
        d = self._scratch
        d.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, d)
        g = self._geoms
        return float((d.geom_xpos[g, 2] - self.model.geom_rbound[g]).min())

    def apply(self, qpos: np.ndarray, qvel: np.ndarray, rng: np.random.Generator,
              phase0: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Move some rows of (qpos, qvel) [k, nq/nv] mid-gait in place; returns those rows,
        their drawn phases (the reference is read at ``phase + phase0``) and blends."""
        if self.prob <= 0.0:
            return np.zeros(0, int), np.zeros(0), np.zeros(0)
        rows = np.flatnonzero(rng.random(len(qpos)) < self.prob)
        lo, hi = self.phase
        phase = (lo + (hi - lo) * rng.random(len(rows))) % 1.0  # the default's stream as before
        if not len(rows):
            self.paced = np.zeros(0)
            return rows, phase, np.zeros(0)
        pos, vel = (np.asarray(a) for a in self.gait.at_phase((phase + phase0) % 1.0))
        ty, vx = self.l2m.root_q[1], self.l2m.root_v[0]
        paces = None if self.curriculum is None else self.curriculum.paces
        blend = (self.curriculum.draw(rng, len(rows)) if paces == "blend"
                 else _draw(rng, self.blend, len(rows)))
        speed = (self.curriculum.draw(rng, len(rows)) if paces == "velocity"
                 else _draw(rng, self.vel_scale, len(rows)))
        if self.curriculum is not None:  # what the curriculum judges (NaN: not judged)
            self.paced = (self.curriculum.judged(speed, blend) if paces == "velocity"
                          else self.curriculum.judged(blend, speed))
        else:
            self.paced = blend
        scale = blend * speed if self.vel_blend else speed
        for r, i in enumerate(rows):
            clearance = self._lowest(qpos[i])
            qpos[i, self.q_adr] = (pos[r, self.cols] if blend[r] == 1.0 else qpos[i, self.q_adr]
                                   + blend[r] * (pos[r, self.cols] - qpos[i, self.q_adr]))
            qvel[i, self.v_adr] = scale[r] * vel[r, self.cols]
            if self.pelvis is not None:
                self._orient_pelvis(qpos[i], qvel[i], (phase[r] + phase0) % 1.0,
                                    blend[r], scale[r])
            qvel[i, vx] = scale[r] * self.speed
            qpos[i, ty] += clearance - self._lowest(qpos[i])
            if self.plant:
                qvel[i, self.slide_v] -= self.foot_velocity(qpos[i], qvel[i])
        return rows, phase, blend

    def imu_rpy(self, qpos: np.ndarray) -> np.ndarray:
        """The IMU's roll, pitch, yaw [3] at ``qpos`` (as the Walk task reads them)."""
        d = self._scratch
        d.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, d)
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, d.site_xmat[self.imu_site])
        return quat_to_rpy(quat[None])[0]

    def _orient_pelvis(self, qpos: np.ndarray, qvel: np.ndarray, phase: float,
                       blend: float, scale: float) -> None:
        """Pelvis hinges to the reference IMU angles at ``phase`` (least squares over the
        hinges the body has: pitch alone on the planar twin), rates to its rates (a few
        Gauss-Newton steps on the numerical Jacobian; the angles are small)."""
        ref, ref_rates = (interp_phase(a, np.array(phase)) for a in self.pelvis)
        start = self.imu_rpy(qpos)
        target = start + blend * (ref - start)
        jac = np.zeros((3, len(self.hinge_q)))
        for _ in range(3):
            now = self.imu_rpy(qpos)
            for c, a in enumerate(self.hinge_q):
                q = qpos.copy()
                q[a] += 1e-6
                jac[:, c] = (self.imu_rpy(q) - now) / 1e-6
            qpos[self.hinge_q] += np.linalg.lstsq(jac, target - now, rcond=None)[0]
        qvel[self.hinge_v] = scale * np.linalg.lstsq(jac, ref_rates, rcond=None)[0]

    def foot_velocity(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """Velocity of the stance foot's lowest contact geom along each root slide axis:
        subtracted from the slides' velocities, it leaves that foot at rest (the slides
        translate the whole body). The stance foot is the lowest foot geom among those that
        move backward relative to the pelvis (a stance foot does; a swing foot that dips
        lower, as it can once the pelvis is tilted, moves forward), the lowest of all if
        none does."""
        d = self._scratch
        d.qpos[:], d.qvel[:] = qpos, qvel
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_comPos(self.model, d)
        mujoco.mj_comVel(self.model, d)
        v6 = np.zeros(6)
        vel = np.zeros((len(self.feet), len(self.slide_jnt)))
        for k, g in enumerate(self.feet):
            mujoco.mj_objectVelocity(self.model, d, mujoco.mjtObj.mjOBJ_GEOM, int(g), v6, 0)
            vel[k] = d.xaxis[self.slide_jnt] @ v6[3:]
        height = d.geom_xpos[self.feet, 2] - self.model.geom_rbound[self.feet]
        backward = vel[:, 0] - qvel[self.slide_v[0]] < 0.0  # the first slide is forward
        if backward.any():
            height = np.where(backward, height, np.inf)
        return vel[np.argmin(height)]


SAGITTAL = ["hip_flexion_r", "knee_angle_r", "ankle_angle_r",
            "hip_flexion_l", "knee_angle_l", "ankle_angle_l"]


class GaitTracker:
    """Phase clock and imitation state of a reference gait cycle (paper 002 Eq. 3.3).

    Each world's phase after t control steps is t dt / period + ``phase0`` + its start
    phase (``phase_off``, set by a mid-gait start); `state` gives the imitation terms'
    inputs (``imit_*``) and the phase as (sin, cos) for an observed ``phase`` group. Config
    ``imitation``: ``joints`` (default the six sagittal hip/knee/ankle joints),
    ``alpha_pos`` (10 /rad^2), ``alpha_vel`` (0.1 s^2/rad^2), ``phase0``, ``max_error``
    (rad; null: off): early termination when the RMS joint-angle error to the reference
    exceeds it (DeepMimic's early termination, Peng et al. 2018, in its pose-error form):
    episodes that leave the cycle end instead of filling the buffer with falls;
    ``error_window`` (s, default 0): the error is the smallest RMS over reference phases
    within that time of the clock (whole control steps), so a gait that lags or leads the
    cycle by up to the window is not ended (the reference knee flexes 0.66 rad in 0.15 s
    at push-off). ``onset_s`` (s, default 0: off) eases the target in after a start that is
    not the reference pose (gait initiation; not in paper 002): the target is
    q_start + w (q_ref - q_start), w rising linearly from the start's blend (0 standing) to 1
    in ``onset_s`` seconds, its velocity w qd_ref + w' (q_ref - q_start), and w is in the
    state (``onset_w``, observed as the Walk task's ``onset`` group, and scaling the
    ``imitation_speed`` reference), so a standing start is not asked for the gait's pose and
    speed at once.
    """

    def __init__(self, cfg: Mapping[str, Any], gait: Any, model: mujoco.MjModel,
                 body: BodySpec, control_dt: float, n: int) -> None:
        imit = dict(cfg.get("imitation") or {})
        self.gait = gait
        self.alpha_pos = float(imit.get("alpha_pos", 10.0))
        self.alpha_vel = float(imit.get("alpha_vel", 0.1))
        joints = list(imit.get("joints") or SAGITTAL)
        missing = [j for j in joints if j not in gait.names or j not in body.joints]
        if missing:
            raise KeyError(f"imitation joints {missing} are not in the reference "
                           f"({gait.names}) or the body ({body.joints})")
        self.cols = np.array([gait.names.index(j) for j in joints], int)
        self.q_adr = np.array([model.joint(j).qposadr[0] for j in joints], int)
        self.v_adr = np.array([model.joint(j).dofadr[0] for j in joints], int)
        self.control_dt = control_dt
        self.period = len(gait.positions) * control_dt
        self.phase0 = float(imit.get("phase0", 0.0))
        self.phase_off = np.zeros(n)
        err = imit.get("max_error")
        self.max_error = None if err is None else float(err)
        if self.max_error is not None and not self.max_error > 0:
            raise ValueError(f"env.imitation.max_error={err}: a positive angle in rad "
                             "(RMS over the imitation joints), or null to disable")
        window = float(imit.get("error_window", 0.0) or 0.0)
        if not 0.0 <= window < self.period / 2:
            raise ValueError(f"env.imitation.error_window={window}: seconds in "
                             f"[0, {self.period / 2:g}) (half the gait period)")
        k = int(round(window / control_dt))
        self.error_window = k * control_dt
        self.window_offsets = np.arange(-k, k + 1) * control_dt / self.period
        self.onset = float(imit.get("onset_s", 0.0) or 0.0)
        if self.onset < 0:
            raise ValueError(f"env.imitation.onset_s={self.onset}: seconds >= 0 over which "
                             "the imitation target eases in after a start (0: off)")
        self.start_blend = np.ones(n)  # per world: 1 for a start in the reference pose
        self.q_start = np.zeros((n, len(joints)))  # the imitation joints at the start

    def begin(self, idx: np.ndarray, standing: np.ndarray, rows: np.ndarray,
              phase: np.ndarray, blend: np.ndarray) -> None:
        """Start the clocks of worlds ``idx``: ``standing`` [k, nq] their joint angles before
        `ReferenceStart.apply`, which moved ``rows`` of them to ``phase`` at ``blend`` (the
        rest start standing at phase0)."""
        idx = np.asarray(idx)
        self.phase_off[idx], self.start_blend[idx] = 0.0, 0.0
        self.phase_off[idx[rows]], self.start_blend[idx[rows]] = phase, blend
        self.q_start[idx] = standing[:, self.q_adr]

    def onset_weight(self, steps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """[N] w and dw/dt: how far the target has eased from the start pose to the gait
        (with ``onset_s`` > 0)."""
        b = self.start_blend
        w = b + (1.0 - b) * np.asarray(steps) * self.control_dt / self.onset
        return np.minimum(w, 1.0), np.where(w < 1.0, (1.0 - b) / self.onset, 0.0)

    def deviated(self, s: Any) -> np.ndarray:
        """[N] worlds whose RMS joint error to the reference exceeds ``max_error``."""
        if self.max_error is None:
            return np.zeros(len(s.imit_q), bool)
        return self.pose_error(s) > self.max_error

    def pose_error(self, s: Any) -> np.ndarray:
        """[N] RMS joint-angle error to the reference, the smallest over the phases within
        ``error_window`` of each world's clock (the clock's own phase alone when 0)."""
        if len(self.window_offsets) == 1:
            return np.sqrt(((s.imit_q - s.imit_q_ref) ** 2).mean(1))
        n, w = len(s.imit_q), len(self.window_offsets)
        phases = (np.asarray(s.phase)[:, None] + self.window_offsets[None]) % 1.0  # [N, W]
        q_ref = np.asarray(self.gait.at_phase(phases.ravel())[0])[:, self.cols]
        q_ref = q_ref.reshape(n, w, -1)
        if self.onset > 0:
            q_ref = self.q_start[:, None] + s.onset_w[:, None, None] * (q_ref
                                                                        - self.q_start[:, None])
        err = s.imit_q[:, None] - q_ref
        return np.sqrt((err ** 2).mean(2)).min(1)

    def phase_at(self, steps: np.ndarray) -> np.ndarray:
        """Each world's gait phase after ``steps`` control steps of its episode."""
        return (steps * self.control_dt / self.period + self.phase0 + self.phase_off) % 1.0

    def state(self, buf: Mapping[str, np.ndarray], steps: np.ndarray) -> dict[str, Any]:
        phase = self.phase_at(steps)
        q_ref, qd_ref = (np.asarray(a)[:, self.cols] for a in self.gait.at_phase(phase))
        eased = {}
        if self.onset > 0:  # eased from the start pose (gait initiation)
            w, dw = self.onset_weight(steps)
            gap = q_ref - self.q_start
            q_ref, qd_ref = self.q_start + w[:, None] * gap, w[:, None] * qd_ref + dw[:, None] * gap
            eased["onset_w"] = w
        return dict(**eased,
            imit_q=buf["qpos"][:, self.q_adr], imit_qd=buf["qvel"][:, self.v_adr],
            imit_q_ref=q_ref, imit_qd_ref=qd_ref,
            imit_alpha_pos=self.alpha_pos, imit_alpha_vel=self.alpha_vel, phase=phase,
            phase_sc=np.stack([np.sin(2 * np.pi * phase), np.cos(2 * np.pi * phase)], 1),
        )
