"""Reference state initialisation (DeepMimic, Peng et al. 2018): starts mid-gait.

A reset world starts, with probability ``reference_init``, at a drawn phase of the
reference cycle (`loco.envs.tasks.gait_reference`; the phase from ``reference_init_phase``,
a window that may wrap past 1): the joints the reference and the body share at the
reference angles and velocities, the pelvis lifted or lowered so that its lowest point keeps
the keyframe's ground clearance, and moving so that the stance foot (the lowest foot geom
moving backward relative to the pelvis) stands still, so the reference's joint velocities
carry the pelvis forward at the speed this body's legs give them (``reference_init_plant:
false``: the pelvis at ``reference_init_speed`` instead, the stance foot sliding).
``reference_init_vel_scale`` scales the start's velocities (0: the reference pose at rest)
and ``reference_init_blend`` is the fraction of the way from the standing keyframe's pose
to the reference pose (0: a standing start whose clock begins at the drawn phase), the
velocities scaled with it unless ``reference_init_vel_blend`` is false (the standing pose
moving at the gait's speed: a first step with momentum). Either may be a [lo, hi] range
drawn per start, whose bottom a start curriculum may pace (`start_curriculum`).
``reference_init_pelvis`` also sets the pelvis orientation and rates from the measured
pelvis IMU cycle (the same trace as the joints, phase 0 at left heel strike); without it
the pelvis stays level while the reference's hip adduction swings the legs, and the plant
throws a 3D body sideways. Used by AmputeeWalk (paper 002, against its standing-start local
optimum) and Walk (not in paper 000). Keys: `loco.envs.config.StartConfig`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np

from loco.data.cycle import interp_phase
from loco.envs.body import BodySpec, BodySpecError
from loco.envs.l2m_state import L2MBody
from loco.envs.tasks.gait_reference import load_gait, pelvis_cycle
from loco.envs.tasks.imu import load_imu_reference, quat_to_rpy
from loco.envs.tasks.start_curriculum import blend_curriculum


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


def _draw(rng: np.random.Generator, bounds: tuple[float, float], n: int) -> np.ndarray:
    """n draws from [lo, hi]; none from the generator when lo == hi (the default's stream)."""
    lo, hi = bounds
    return rng.uniform(lo, hi, n) if hi > lo else np.full(n, lo)


class ReferenceStart:
    """Puts reset worlds mid-gait (see module docs); ``prob`` 0 leaves every reset as is."""

    def __init__(self, cfg: Mapping[str, Any], model: mujoco.MjModel, body: BodySpec,
                 l2m: L2MBody, gait: Any = None) -> None:
        self.prob = float(cfg["reference_init"])
        if not 0.0 <= self.prob <= 1.0:
            raise ValueError(f"env.reference_init={self.prob} is a probability in [0, 1]")
        self.curriculum = None
        self.paced = np.zeros(0)  # per start row of the last `apply`: the curriculum's scale
        if self.prob <= 0.0:
            if cfg["reference_init_blend_adapt"]:
                raise ValueError("env.reference_init_blend_adapt needs mid-gait starts: set "
                                 "env.reference_init > 0")
            return
        self.gait = gait if gait is not None else load_gait(cfg)
        self.speed = float(cfg["reference_init_speed"])
        self.plant = bool(cfg["reference_init_plant"])
        self.vel_scale = _scale_range(cfg["reference_init_vel_scale"],
                                      "reference_init_vel_scale")
        self.blend = _scale_range(cfg["reference_init_blend"], "reference_init_blend")
        self.phase = _phase_range(cfg["reference_init_phase"])
        self.vel_blend = bool(cfg["reference_init_vel_blend"])
        if self.blend[1] > 1.0:
            raise ValueError(f"env.reference_init_blend={self.blend}: fractions in [0, 1] "
                             "(0: the standing keyframe's pose, 1: the reference pose)")
        self.curriculum = blend_curriculum(  # a self-paced lower bound, maybe
            cfg, {"blend": self.blend, "velocity": self.vel_scale})
        self.model, self.l2m = model, l2m
        if l2m.free is not None:
            raise BodySpecError(f"env.reference_init: mid-gait starts set the pelvis through "
                                f"slide and hinge root joints; body {body.name} has a free "
                                "root (root.free): set env.reference_init=0")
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
        if cfg["reference_init_pelvis"]:
            self.pelvis = pelvis_cycle(load_imu_reference(cfg), len(self.gait.positions),
                                       float(cfg["control_dt"]))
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
