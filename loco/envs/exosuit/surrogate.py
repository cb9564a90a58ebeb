"""A human-exosuit surrogate for developing and testing paper 003's workflow without a
device.

**This is not a validated human model.** It is a small, documented, hand-tuned model
whose only purpose is to exercise the pipeline (safety layer, preprocessing, offline BC,
online dHDP, the device protocol) with the qualitative properties the paper describes.
Nothing learned or measured on it says anything about real people or a real exosuit.

What it models, per stride (one gait cycle, simulated on a 100-point phase grid):

- Participants (:data:`PARTICIPANTS`): the anthropometrics of Table 3; gait timings
  t_A, d_A, t_C, d_C inside the Figure 6 ranges (t_A in [0.1, 0.2], d_A in [0.1, 0.3],
  t_C in [0.6, 0.75], d_C in [0.1, 0.3] of the cycle), peak swing flexion theta_f, stride
  time, no-assistance EMG effort equal to the Table 1 baseline. Participant 1's natural
  gait is the Table 4 target (the paper's target comes from participant 1's walking).
- Stride-to-stride variability of timings, knee angle and stride time (Gaussian).
- Sensing: IMU-measured timings = truth + participant bias + noise (the magnitudes follow
  the "Sensor" column of Table 2), reported in seconds (raw, as a device would); the
  MoCap truth is available for offline imitation targets.
- Actuation (Appendix G): the valve opens at t1 (t2) for d1 (d2); the actuator inflates
  linearly in 0.2 s and deflates in 0.25 s, so the effective assistance lags the command;
  the actuator state carries over between strides. Pressure scales the level (cap 206.8
  kPa applied upstream by the safety layer).
- EMG effort (Eq. 9 integral): drops with inflation during knee stance extension
  (A->B) and swing extension (C->D), rises with inflation while the knee flexes (loading
  response before A, weakly; B->C, strongly), i.e. when the extension torque fights the
  knee. Inflation just before C also lowers peak swing flexion theta_f (the actuator is
  "in the way", Figure 9 note 4).
- Slow human adaptation: a coordination level c in [0, 1] moves toward the net
  usefulness of the assistance at 3 % per stride and scales how much EMG the help saves.
- One gait sample averages 5 consecutive strides (Appendix E).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from loco.envs.exosuit.safety import PRESSURE_CAP_KPA, Command

GRID = 100


@dataclass(frozen=True)
class Participant:
    """One surrogate participant. Timings are fractions of the gait cycle."""

    pid: int
    gender: str
    age: int
    weight_kg: float
    height_m: float
    timing: tuple[float, float, float, float]  # t_A, d_A, t_C, d_C (truth, no assistance)
    theta_f: float                               # peak swing knee flexion (deg)
    stride_time: float                           # s, at 1 m/s
    emg_baseline: float                          # Table 1 baseline EMG effort
    sensor_bias: tuple[float, float, float, float, float]  # IMU - MoCap (fractions, deg)
    help_gain: float = 0.75
    fight_gain: float = 1.0


# Table 3 anthropometrics; timings/biases are surrogate choices within Figure 6 / Table 2.
PARTICIPANTS: dict[int, Participant] = {
    1: Participant(1, "M", 26, 76.0, 1.75, (0.14, 0.15, 0.68, 0.15), 60.0, 1.15, 0.631,
                   (0.012, 0.002, 0.030, -0.040, 2.0)),
    2: Participant(2, "F", 27, 52.0, 1.54, (0.12, 0.18, 0.64, 0.20), 57.0, 1.02, 1.14,
                   (0.015, -0.004, 0.025, -0.030, 3.0)),
    3: Participant(3, "M", 28, 79.0, 1.65, (0.16, 0.13, 0.70, 0.14), 63.0, 1.10, 0.68,
                   (0.008, 0.003, 0.035, -0.045, 1.0)),
    4: Participant(4, "F", 31, 57.5, 1.58, (0.13, 0.20, 0.66, 0.18), 58.0, 1.04, 0.60,
                   (0.010, -0.002, 0.028, -0.035, 2.5)),
    5: Participant(5, "M", 28, 80.0, 1.72, (0.17, 0.16, 0.72, 0.12), 65.0, 1.13, 0.71,
                   (0.014, 0.004, 0.032, -0.038, 1.5)),
}

STRIDE_SD = np.array([0.006, 0.006, 0.006, 0.006, 1.0])   # truth variability
SENSOR_SD = np.array([0.008, 0.008, 0.012, 0.012, 1.5])   # IMU noise
STRIDE_TIME_CV = 0.02


@dataclass
class GaitSample:
    """One gait sample (the mean over `strides` strides).

    `raw`: IMU state [t_A, d_A, t_C, d_C] in seconds and theta_f in degrees;
    `stride_time`: s; `truth`: MoCap state, timings as fractions of the cycle, theta_f deg;
    `emg`: EMG effort (integral of the envelope over a cycle, Eq. 9's sum);
    `peak_pressure_kpa`: the highest actuator pressure reached."""

    raw: np.ndarray
    stride_time: float
    truth: np.ndarray
    emg: float
    peak_pressure_kpa: float
    strides: int = 1
    link_ok: bool = True   # False: a device link failed and this is not a real sample


@dataclass
class ExosuitSurrogate:
    """The surrogate device for one participant (module docs); `rng` drives all noise."""

    participant: Participant
    rng: np.random.Generator = field(default_factory=np.random.default_rng)
    inflate_s: float = 0.2     # Appendix G
    deflate_s: float = 0.25    # Appendix G
    adapt_rate: float = 0.03
    coordination0: float = 0.3
    coordination: float = 0.3
    level: float = 0.0         # actuator inflation level carried across strides

    def reset(self) -> None:
        """A new session: the person rested (coordination back to its start), suit empty."""
        self.coordination = self.coordination0
        self.level = 0.0

    def pressure_profile(self, cmd: Command, stride_time: float) -> np.ndarray:
        """Inflation level in [0, 1] on the phase grid for `cmd` (linear inflate/deflate)."""
        phase = np.arange(GRID) / GRID
        c = cmd
        open_ = ((phase >= c.t1 / 100) & (phase < (c.t1 + c.d1) / 100)) | (
            (phase >= c.t2 / 100) & (phase < (c.t2 + c.d2) / 100))
        rise = stride_time / (self.inflate_s * GRID)
        fall = stride_time / (self.deflate_s * GRID)
        out = np.empty(GRID)
        lvl = self.level
        for i in range(GRID):
            lvl = min(1.0, lvl + rise) if open_[i] else max(0.0, lvl - fall)
            out[i] = lvl
        self.level = lvl
        return out * (min(max(c.pressure_kpa, 0.0), PRESSURE_CAP_KPA) / PRESSURE_CAP_KPA)

    def stride(self, cmd: Command) -> GaitSample:
        p, rng = self.participant, self.rng
        T = p.stride_time * (1.0 + STRIDE_TIME_CV * rng.standard_normal())
        base = np.array([*p.timing, p.theta_f]) + STRIDE_SD * rng.standard_normal(5)
        tA, dA, tC, dC, theta = base
        level = self.pressure_profile(cmd, T)
        phase = np.arange(GRID) / GRID
        helpful = ((phase >= tA - 0.02) & (phase < tA + dA)) | (
            (phase >= tC - 0.02) & (phase < tC + dC))
        fight_w = np.where(phase < tA - 0.03, 0.3, 0.0) + np.where(
            (phase >= tA + dA + 0.03) & (phase < tC - 0.02), 1.0, 0.0)
        late_flex = (phase >= tC - 0.10) & (phase < tC - 0.02)
        help_ = float((level * helpful).sum() / GRID)
        fight = float((level * fight_w).sum() / GRID)
        late = float((level * late_flex).sum() / GRID)
        scale = 0.3  # help/fight in units of "0.3 of a cycle at full pressure"
        c = self.coordination
        emg = p.emg_baseline * (1.0 - p.help_gain * (0.5 + 0.5 * c) * help_ / scale
                                + p.fight_gain * fight / scale)
        emg = max(0.2 * p.emg_baseline, emg) * (1.0 + 0.03 * rng.standard_normal())
        useful = float(np.clip((help_ - 2.0 * fight) / scale, 0.0, 1.0))
        self.coordination = c + self.adapt_rate * (useful - c)
        # kinematic side effects of assistance
        theta = theta - 30.0 * late / 0.08
        dA = dA - 0.03 * float(level[int(tA * GRID):int((tA + dA) * GRID)].mean() or 0.0)
        tA = tA + 0.02 * float(level[: max(1, int(tA * GRID))].mean())
        truth = np.array([tA, dA, tC, dC, theta])
        meas = truth + np.array(p.sensor_bias) + SENSOR_SD * rng.standard_normal(5)
        raw = np.concatenate([meas[:4] * T, meas[4:]])
        return GaitSample(raw, float(T), truth, float(emg),
                          float(level.max() * PRESSURE_CAP_KPA), 1)

    def sample(self, cmd: Command, strides: int = 5) -> GaitSample:
        """Apply `cmd` for `strides` strides and average them (Appendix E)."""
        ss = [self.stride(cmd) for _ in range(int(strides))]
        return GaitSample(
            raw=np.mean([s.raw for s in ss], 0),
            stride_time=float(np.mean([s.stride_time for s in ss])),
            truth=np.mean([s.truth for s in ss], 0),
            emg=float(np.mean([s.emg for s in ss])),
            peak_pressure_kpa=float(max(s.peak_pressure_kpa for s in ss)),
            strides=len(ss),
        )
