"""Tracking of the reference gait cycle: the imitation inputs of paper 002 Eq. 3.3 at each
world's gait phase, and the episodes that leave the cycle."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np

from loco.envs.body import BodySpec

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
        imit = cfg["imitation"]
        self.gait = gait
        self.alpha_pos = float(imit["alpha_pos"])
        self.alpha_vel = float(imit["alpha_vel"])
        joints = list(imit["joints"] or SAGITTAL)
        missing = [j for j in joints if j not in gait.names or j not in body.joints]
        if missing:
            raise KeyError(f"imitation joints {missing} are not in the reference "
                           f"({gait.names}) or the body ({body.joints})")
        self.cols = np.array([gait.names.index(j) for j in joints], int)
        self.q_adr = np.array([model.joint(j).qposadr[0] for j in joints], int)
        self.v_adr = np.array([model.joint(j).dofadr[0] for j in joints], int)
        self.control_dt = control_dt
        self.period = len(gait.positions) * control_dt
        self.phase0 = float(imit["phase0"])
        self.phase_off = np.zeros(n)
        err = imit["max_error"]
        self.max_error = None if err is None else float(err)
        if self.max_error is not None and not self.max_error > 0:
            raise ValueError(f"env.imitation.max_error={err}: a positive angle in rad "
                             "(RMS over the imitation joints), or null to disable")
        window = float(imit["error_window"])
        if not 0.0 <= window < self.period / 2:
            raise ValueError(f"env.imitation.error_window={window}: seconds in "
                             f"[0, {self.period / 2:g}) (half the gait period)")
        k = int(round(window / control_dt))
        self.error_window = k * control_dt
        self.window_offsets = np.arange(-k, k + 1) * control_dt / self.period
        self.onset = float(imit["onset_s"])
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
