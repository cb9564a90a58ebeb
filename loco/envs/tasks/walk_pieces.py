"""Optional pieces of the Walk task's state: each computes what some reward terms or
observation groups read, and is built only when the config asks for them.

A piece has ``wanted(cfg, terms)`` (whether the task builds it), ``fields`` (the sim
buffers it reads), ``groups`` (observation groups it adds), ``reset(sim, idx, q)`` (its
memory for new episodes), ``state(sim, ctx)`` (a dict merged into the step's state; ``ctx``
holds the task's own quantities and earlier pieces' outputs), ``commit(s)`` (advance its
memory after a step) and ``ended(s)`` (worlds it ends). A new term's state is one new piece
in `PIECES`; `loco.envs.tasks.walk.WalkTask` names none of them.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np

from loco.data.cycle import interp_phase
from loco.envs.tasks.gait_reference import pelvis_cycle
from loco.envs.tasks.gait_tracker import GaitTracker
from loco.envs.tasks.heading_curriculum import heading_curriculum
from loco.envs.tasks.imu import load_imu_reference
from loco.envs.tasks.stand import leg_joint_angles, posture


def heading(v_tgt: np.ndarray) -> np.ndarray:
    """Unit vectors [N, 2] along the target velocity (0 where it vanishes)."""
    speed = np.linalg.norm(v_tgt, axis=1, keepdims=True)
    return np.divide(v_tgt, speed, out=np.zeros_like(v_tgt), where=speed > 1e-6)


class Piece:
    """Defaults: no buffers, groups or memory."""

    fields: tuple[str, ...] = ()

    def __init__(self, task: Any) -> None:
        self.task = task

    @staticmethod
    def wanted(cfg: Mapping[str, Any], terms: set[str]) -> bool:
        return False

    @property
    def groups(self) -> dict[str, tuple[int, Any]]:
        return {}

    def reset(self, sim: Any, idx: np.ndarray, q: dict[str, np.ndarray]) -> None:
        pass

    def state(self, sim: Any, ctx: dict[str, Any]) -> dict[str, Any]:
        return {}

    def commit(self, s: Any) -> None:
        pass

    def ended(self, s: Any) -> np.ndarray | None:
        return None

    @property
    def curricula(self) -> dict[str, Any]:
        """What this piece paces, by name (`loco.envs.curriculum`)."""
        return {}


class BodyPoints(Piece):
    """Head and feet relative to the pelvis (Eq. 11, ``crossing_legs``; `parts`)."""

    fields = ("xpos", "site_xpos")

    @staticmethod
    def wanted(cfg, terms):
        return bool({"crossing_legs", "step_advance"} & terms)

    def state(self, sim, ctx):
        t = self.task
        xpos, sxp = sim.buf["xpos"], sim.buf["site_xpos"]
        pelvis = xpos[:, t.pelvis_body]
        return dict(head_rel=sxp[:, t.head_site] - pelvis, foot_l_rel=xpos[:, t.foot_l] - pelvis,
                    foot_r_rel=xpos[:, t.foot_r] - pelvis)


class Posture(Piece):
    """The Stand score's state (``stand_*`` terms, paper 004 Eq. 1-8) as dense shaping."""

    def __init__(self, task):
        super().__init__(task)
        self.prev_angles = np.zeros((task.n, 8))

    @staticmethod
    def wanted(cfg, terms):
        return any(t.startswith("stand_") for t in terms)

    def reset(self, sim, idx, q):
        self.prev_angles[idx] = leg_joint_angles(q)[idx]

    def state(self, sim, ctx):
        out = posture(ctx["q"], self.task.height0, self.prev_angles)
        out.pop("activation")
        return out

    def commit(self, s):
        self.prev_angles[:] = s.joint_angles


class Stepping(Piece):
    """``step_advance``: metres a foot advances along the target direction at its
    touchdown since its previous one, paid while the pelvis is upright (not in paper 000:
    a forward incentive that pays steps, not the forward fall)."""

    fields = ("xpos",)

    def __init__(self, task):
        super().__init__(task)
        self.touch_xy = np.zeros((task.n, 2, 2))  # (right, left) foot at its last touchdown

    @staticmethod
    def wanted(cfg, terms):
        return "step_advance" in terms

    def _feet_xy(self, xpos: np.ndarray) -> np.ndarray:
        """Horizontal positions [N, 2 (right, left), 2] of the feet (MuJoCo world frame)."""
        return xpos[:, [self.task.foot_r, self.task.foot_l], :2]

    def reset(self, sim, idx, q):
        self.touch_xy[idx] = self._feet_xy(sim.buf["xpos"])[idx]

    def state(self, sim, ctx):
        feet = self._feet_xy(sim.buf["xpos"])
        adv = np.einsum("nfi,ni->nf", feet - self.touch_xy, heading(ctx["v_tgt"]))
        return dict(feet_xy=feet, step_advance=np.where(ctx["touchdown"], adv, 0.0).sum(1)
                    * ctx["upright"])

    def commit(self, s):
        self.touch_xy = np.where(s.touchdown[..., None], s.feet_xy, self.touch_xy)


class GaitClock(Piece):
    """The reference gait's clock and the imitation inputs (paper 002 Eq. 3.3; `GaitTracker`),
    its ``phase`` (with ``observe_phase``) and ``onset`` groups, and the episodes that
    leave the reference (``imitation.max_error``)."""

    def __init__(self, task):
        super().__init__(task)
        self.tracker = GaitTracker(task.cfg, task.gait, task.model, task.body, task.control_dt,
                                   task.n)
        self.observe = bool(task.cfg["observe_phase"])

    @staticmethod
    def wanted(cfg, terms):
        return bool({"imitation_pos", "imitation_vel"} & terms) or bool(cfg["observe_phase"])

    @property
    def groups(self):
        out = {"phase": (2, lambda s: s.phase_sc)} if self.observe else {}
        if self.tracker.onset > 0:  # imitation.onset_s easing
            out["onset"] = (1, lambda s: s.onset_w[:, None])
        return out

    def state(self, sim, ctx):
        return self.tracker.state(sim.buf, self.task.t)

    def ended(self, s):
        return self.tracker.deviated(s)


class SpeedTerm(Piece):
    """``imitation_speed``: the pelvis speed toward the target averaged over
    ``imitation.speed_tau`` s (0 while the pelvis is below the upright gate) and its target
    ``imitation.speed`` (the reference cycle's mean), eased in with the imitation target's
    onset; a bounded forward incentive, not in the papers."""

    def __init__(self, task):
        super().__init__(task)
        imit = task.cfg["imitation"]
        self.ref, self.tau = float(imit["speed"]), float(imit["speed_tau"])
        self.alpha = float(imit["alpha_speed"])
        if not self.tau > 0 or not self.alpha > 0:
            raise ValueError(f"env.imitation.speed_tau={self.tau}, alpha_speed={self.alpha}: "
                             "both must be positive (s, and (s/m)^2)")
        self.avg = np.zeros(task.n)

    @staticmethod
    def wanted(cfg, terms):
        return "imitation_speed" in terms

    def reset(self, sim, idx, q):  # the average starts at the reset state's speed
        v_tgt = self.task.field.at(self.task.pose(q)[:, None, :2])[idx, 0]
        self.avg[idx] = np.einsum("ni,ni->n", self.task.v_body(q)[idx], heading(v_tgt))

    def state(self, sim, ctx):
        raw = self.avg + min(self.task.control_dt / self.tau, 1.0) * (ctx["v_fwd"] - self.avg)
        ref = self.ref * ctx["onset_w"] if "onset_w" in ctx else self.ref
        return dict(speed_raw=raw, speed_avg=np.where(ctx["upright"], raw, 0.0),
                    speed_ref=ref, alpha_speed=self.alpha)

    def commit(self, s):
        self.avg = s.speed_raw


class ProgressTerm(Piece):
    """``upright_progress``: metres the pelvis moved along the target direction this step,
    while upright (not in the papers)."""

    @staticmethod
    def wanted(cfg, terms):
        return "upright_progress" in terms

    def state(self, sim, ctx):
        return dict(upright_progress=ctx["v_fwd"] * self.task.control_dt * ctx["upright"])


class ImuTarget(Piece):
    """The pelvis IMU reference the ``imu_*`` terms compare with (paper 000 Eq. 10): the
    trace from each world's start (held at its end), or with a gait clock the measured
    cycle at each world's phase, so that a mid-gait start is compared at its own phase."""

    def __init__(self, task):
        super().__init__(task)
        self.ref = load_imu_reference(task.cfg)
        clock = task.tracker
        self.cycle = (None if clock is None
                      else pelvis_cycle(self.ref, len(task.gait.positions), task.control_dt)[0])

    @staticmethod
    def wanted(cfg, terms):
        return any(t.startswith("imu_") for t in terms)

    def state(self, sim, ctx):
        t = self.task.t
        if self.cycle is None:
            return dict(imu_ref_rpy=self.ref[np.minimum(t, len(self.ref) - 1)])
        return dict(imu_ref_rpy=interp_phase(self.cycle, self.task.tracker.phase_at(t)))


class TargetHere(Piece):
    """``v_tgt_here`` group: the target velocity at the pelvis in the body frame (the
    field's centre), the heading of a walker that does not observe the field."""

    @staticmethod
    def wanted(cfg, terms):
        return bool(cfg["observe_target"])

    @property
    def groups(self):
        return {"v_tgt_here": (2, lambda s: s.v_tgt_field[:, :, 5, 5])}


class HeadingPacer(Piece):
    """Each episode's mean cos(travel direction, direction to the target) over its upright
    steps faster than ``min_speed``, fed at its end to the heading curriculum
    (`loco.envs.tasks.heading_curriculum`, ``env.target_heading_adapt``)."""

    def __init__(self, task):
        super().__init__(task)
        self.curriculum = heading_curriculum(task.cfg, task.field)
        self.cos_sum, self.moving = np.zeros(task.n), np.zeros(task.n)
        self.steps = np.zeros(task.n, int)

    @staticmethod
    def wanted(cfg, terms):
        return cfg.get("target_heading_adapt") is not None

    @property
    def curricula(self):
        return {"heading": self.curriculum}

    def reset(self, sim, idx, q):
        idx = np.asarray(idx, int)
        ended = idx[self.steps[idx] > 0]  # (a world's first reset ends no episode)
        if len(ended):
            self.curriculum.episodes_ended(self.cos_sum[ended]
                                           / np.maximum(self.moving[ended], 1.0))
        self.cos_sum[idx], self.moving[idx], self.steps[idx] = 0.0, 0.0, 0

    def commit(self, s):
        speed = np.linalg.norm(s.v_body, axis=1)
        moving = (speed > self.curriculum.min_speed) & s.upright
        cos = s.v_fwd / np.maximum(speed, 1e-9)  # v_fwd: the speed toward the target
        self.cos_sum += np.where(moving, cos, 0.0)
        self.moving += moving
        self.steps += 1


# In order: later pieces read earlier ones' outputs (SpeedTerm the clock's onset_w).
PIECES: tuple[type[Piece], ...] = (BodyPoints, Posture, Stepping, GaitClock, SpeedTerm,
                                   ProgressTerm, ImuTarget, TargetHere, HeadingPacer)


def body_parts(model: mujoco.MjModel, parts: Mapping[str, str]) -> tuple[int, int, int, int]:
    """Ids of the pelvis, left foot, right foot bodies and the head site (`parts`)."""
    bid = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, parts[k])
           for k in ("pelvis", "foot_l", "foot_r")]
    return (*bid, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, parts["head"]))
