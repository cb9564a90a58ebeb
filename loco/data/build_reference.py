"""Derive `assets/reference/` from the measured gait cycle: `python -m loco.data.build_reference`.

Source: ``shared/reference/gait/myosuite_sample_gait_cycle.csv`` (MyoSuite 3.0.0,
Apache-2.0): one measured human gait cycle, 247 frames, angles in radians, no time column.
Writes:

- ``gait_cycle.mot``: hip flexion/adduction, knee, ankle of both legs over one cycle at
  100 Hz in the bodies' conventions (an OpenSim motion file, radians);
- ``pelvis_imu_walk_5m.csv``: pelvis roll/pitch/yaw at 100 Hz over a 5 m straight walk,
  the cycle's pelvis orientation repeated.

Conversions and assumptions (also recorded in the files' headers and ``SOURCES.md``):

1. Frame rate. The file has no time stamps. During stance the foot is still on the ground,
   so in the pelvis-relative frame it moves backwards at the walking speed: per frame,
   ``-d(foot_relative_X) = pelvis_vel_X * dt``. Pooling the stance frames of both feet
   (the foot at least 2 cm lower than the other) gives the frame rate; the cycle duration
   is then rounded to whole 10 ms control steps.
2. Periodicity and noise. The last frame does not lead exactly into the first; the
   mismatch is removed as a linear drift over the cycle (:func:`loco.data.cycle.close_cycle`).
   The closed cycle is low-pass filtered at 6 Hz (Fourier harmonics up to 6 Hz,
   :func:`loco.data.cycle.lowpass_cycle`), the usual cut-off for gait kinematics: finite
   differences of the raw frames give velocity noise of several rad/s.
3. Joint conventions. MyoSuite measures the knee positive in flexion; the bodies (OpenSim
   ``knee_angle``) are negative in flexion: the knee is negated. Hip flexion, hip
   adduction (+ = adduction on both sides) and ankle (+ = dorsiflexion) already match.
   ``osl_knee_angle_r``/``osl_ankle_angle_r`` (named for MyoSuite's prosthesis model, but
   measured human data) become ``knee_angle_r``/``ankle_angle_r``. Values outside the 3D
   body's joint ranges (the knee's measured hyperextension of a few degrees) are clipped
   to the range.
4. Pelvis IMU. ``pelvis_euler_roll/pitch/yaw`` are taken as yaw-pitch-roll of the pelvis
   frame (x forward, y left, z up): roll is positive during left stance (right side
   drops), and roll and yaw oscillate once per cycle, pitch twice, as pelvic obliquity,
   rotation and tilt do. The heading (mean yaw, about -87 deg in MyoSuite's world) is
   subtracted so that yaw is relative to the walking direction. Walking speed is the
   cycle mean of ``pelvis_vel_X``; the 5 m walk lasts ``5 / speed`` seconds, starting at
   the left heel strike (phase 0).
"""

from __future__ import annotations

import argparse
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from loco.data.cycle import close_cycle, lowpass_cycle, resample_cycle
from loco.data.loaders import Table, load_motion, read_table, write_csv, write_opensim
from loco.data.reference import DT, GAIT_FILE, GAIT_JOINTS, IMU_FILE, reference_dir
from loco.paths import assets_dir

SOURCE = Path(__file__).resolve().parents[2].parent / "shared/reference/gait"
SOURCE_FILE = SOURCE / "myosuite_sample_gait_cycle.csv"
SOURCE_NAME = "shared/reference/gait/myosuite_sample_gait_cycle.csv (MyoSuite 3.0.0, Apache-2.0)"
# Source column -> body joint name.
JOINT_MAP = {
    "hip_flexion_r": "hip_flexion_r",
    "hip_adduction_r": "hip_adduction_r",
    "osl_knee_angle_r": "knee_angle_r",
    "osl_ankle_angle_r": "ankle_angle_r",
    "hip_flexion_l": "hip_flexion_l",
    "hip_adduction_l": "hip_adduction_l",
    "knee_angle_l": "knee_angle_l",
    "ankle_angle_l": "ankle_angle_l",
}
SIGNS = {"knee_angle_r": -1.0, "knee_angle_l": -1.0}
PELVIS_MAP = {"pelvis_euler_roll": "roll", "pelvis_euler_pitch": "pitch", "pelvis_euler_yaw": "yaw"}
STANCE_MARGIN = 0.02  # m: a foot this much lower than the other is taken as the stance foot
WALK_DISTANCE = 5.0  # m, paper 000 section 2.1
CUTOFF_HZ = 6.0  # low-pass cut-off for the measured angles


def estimate_frame_rate(table: Table) -> tuple[float, dict[str, float]]:
    """Frame rate (Hz) from stance-foot kinematics; also the per-foot estimates."""
    speed = table.column("pelvis_vel_X")
    speed_mid = 0.5 * (speed[1:] + speed[:-1])
    travelled, elapsed, per_foot = 0.0, 0.0, {}
    for side, other in (("l", "r"), ("r", "l")):
        x = table.column(f"{side}_foot_relative_X")
        z = table.column(f"{side}_foot_relative_Z")
        z_other = table.column(f"{other}_foot_relative_Z")
        stance = (z < z_other - STANCE_MARGIN)[:-1]
        back = -np.diff(x)[stance].sum()  # metres the foot moved back, over stance frames
        frames_speed = speed_mid[stance].sum()  # = metres travelled per second of frames
        per_foot[side] = frames_speed / back
        travelled, elapsed = travelled + back, elapsed + frames_speed
    return elapsed / travelled, per_foot


def joint_ranges(mjcf: Path) -> dict[str, tuple[float, float]]:
    """Hinge ranges (rad) by joint name, read from an MJCF file."""
    ranges = {}
    for joint in ET.parse(mjcf).getroot().iter("joint"):
        name, rng = joint.get("name"), joint.get("range")
        if name and rng:
            lo, hi = (float(v) for v in rng.split())
            ranges[name] = (lo, hi)
    return ranges


def build(
    source: Path = SOURCE_FILE,
    out_dir: Path | None = None,
    frame_rate: float | None = None,
    distance: float = WALK_DISTANCE,
) -> dict[str, float]:
    """Write the reference files into ``out_dir`` (default ``assets/reference/``)."""
    out_dir = Path(out_dir) if out_dir is not None else reference_dir()
    out_dir.mkdir(parents=True, exist_ok=True)
    table = read_table(source)
    estimate, per_foot = estimate_frame_rate(table)
    rate = float(frame_rate) if frame_rate is not None else estimate
    frames = len(table.data)
    n = int(round(frames / rate / DT))
    period = n * DT
    phase = np.arange(frames) / frames
    time = np.arange(n) * DT

    joints = load_motion(source, JOINT_MAP, rate=rate, in_degrees=False, signs=SIGNS)
    closed, joint_drift = close_cycle(joints.values)
    positions = resample_cycle(phase, lowpass_cycle(closed, period, CUTOFF_HZ), n)
    ranges = joint_ranges(assets_dir() / "models" / "gait14dof22musc.xml")
    clipped = {}
    for j, name in enumerate(joints.names):
        lo, hi = ranges[name]
        clipped[name] = float(np.max(np.maximum(positions[:, j] - hi, lo - positions[:, j])))
        positions[:, j] = np.clip(positions[:, j], lo, hi)
    order = [joints.names.index(name) for name in GAIT_JOINTS]

    pelvis = load_motion(source, PELVIS_MAP, rate=rate, in_degrees=False)
    angles, pelvis_drift = close_cycle(pelvis.values)
    yaw = pelvis.names.index("yaw")
    heading = float(angles[:, yaw].mean())
    angles[:, yaw] -= heading
    cycle = resample_cycle(phase, lowpass_cycle(angles, period, CUTOFF_HZ), n)
    speed = float(table.column("pelvis_vel_X").mean())
    duration = distance / speed
    steps = int(np.floor(duration / DT + 1e-9)) + 1
    imu = cycle[np.arange(steps) % n]

    facts = {
        "frame_rate_estimate_hz": round(estimate, 1),
        "frame_rate_left_foot_hz": round(per_foot["l"], 1),
        "frame_rate_right_foot_hz": round(per_foot["r"], 1),
        "frame_rate_used_hz": round(rate, 1),
        "cycle_duration_s": round(period, 2),
        "walking_speed_m_s": round(speed, 4),
        "stride_length_m": round(speed * period, 4),
        "lowpass_cutoff_hz": CUTOFF_HZ,
        "walk_distance_m": distance,
        "walk_duration_s": round(duration, 3),
        "heading_removed_rad": round(heading, 4),
        "max_joint_drift_removed_rad": round(float(np.max(np.abs(joint_drift))), 4),
        "max_pelvis_drift_removed_rad": round(float(np.max(np.abs(pelvis_drift))), 4),
        "knee_clipped_to_range_rad": round(max(clipped[k] for k in SIGNS), 4),
    }
    common = {"source": SOURCE_NAME, "generator": "python -m loco.data.build_reference"}
    write_opensim(
        out_dir / GAIT_FILE,
        time,
        {GAIT_JOINTS[k]: positions[:, j] for k, j in enumerate(order)},
        header={
            **common,
            "conventions": "bodies (OpenSim coordinates): knee negative in flexion",
            "phase0": "left heel strike",
            **{k: v for k, v in facts.items() if not k.startswith("walk")},
        },
    )
    write_csv(
        out_dir / IMU_FILE,
        np.arange(steps) * DT,
        {name: imu[:, j] for j, name in enumerate(pelvis.names)},
        header={
            **common,
            "conventions": "yaw-pitch-roll of the pelvis frame; roll+ right side down, "
            "pitch+ forward tilt, yaw+ left, yaw relative to the walking direction",
            "start": "left heel strike; the measured cycle repeated",
            **facts,
        },
    )
    return facts


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--source", type=Path, default=SOURCE_FILE, help="measured cycle CSV")
    parser.add_argument("--out-dir", type=Path, default=None, help="default assets/reference")
    parser.add_argument("--frame-rate", type=float, default=None, help="Hz; default estimated")
    parser.add_argument("--distance", type=float, default=WALK_DISTANCE, help="IMU walk, m")
    args = parser.parse_args(argv)
    facts = build(args.source, args.out_dir, args.frame_rate, args.distance)
    for key, value in facts.items():
        print(f"{key}: {value}")


if __name__ == "__main__":
    main()
