"""Stand first, then walk: sac_vec on Walk in two stages (paper 000 section 2.2: reward
terms added to a pretrained vector critic, heads matched by name).

`walk_survival.md` found that on Walk only paper 004's Stand score teaches sac_vec to stay
up (the L2M and Eq. 11-15 terms reward the forward fall). Stage 1 trains on Walk with the
Stand score alone (the `stand_score_ladder_hp` rung, longer); stage 2 starts from its actor
and critic and adds paper 000's walking vector (L2M, Eq. 11-15, IMU) on top of the Stand
terms, with the dense effort and velocity deviation weights lowered so that a step upright
still pays (0.1 and 0.5; pelvis velocity bonus 0, it pays the fall) and 5k critic-only
frames for the new heads. Not in paper 000 (its weights for Eq. 11-15 are not stated).

`--walk-reward steps` instead adds one forward term that the fall does not pay,
`step_advance` (metres a foot advances per touchdown while the pelvis is upright,
`loco/rewards/stepping.py`), weight `--step-weight`, and sets the Stand terms that
penalise moving (pelvis velocity, joint angles and their change) to weight 0 (their heads
still train). Stage 2 then lives in `stage2_steps`, the table in `walk_curriculum_steps.md`.

Writes `benchmarks/results/walk_curriculum.md`: evaluation lengths per stage and the
pelvis path of one deterministic episode of each stage's last checkpoint.

    python benchmarks/walk_curriculum.py [--stand-frames 100000] [--walk-frames 60000]
        [--walk-reward imu|steps] [--step-weight 100]
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
from pathlib import Path

import pandas as pd
import walk_survival as ws

ROOT, OUT = ws.ROOT, ws.OUT
WALK_WEIGHTS = ["env.reward.terms.velocity_deviation=0.5",
                "env.reward.terms.pelvis_velocity_bonus=0.0", "env.reward.terms.dense_effort=0.1"]
STILL = ("stand_pelvis_vel", "stand_joint_angles", "stand_joint_change")  # costs of moving
STAGE2 = {"imu": "stage2", "steps": "stage2_steps"}


def walk_reward(kind: str, step_weight: float) -> list[str]:
    """Stage 2's reward overrides: paper 000's vector on the Stand score, or `step_advance`."""
    if kind == "imu":
        return [*ws.WALK_IMU, *ws.stand_score(replace=False), *WALK_WEIGHTS]
    return [*ws.WALK, *ws.stand_score(replace=True),
            *[f"env.reward.terms.{t}=0.0" for t in STILL],
            f"+env.reward.terms.step_advance={step_weight}"]


def stage_overrides(stage: str, workdir: Path, kind: str = "imu",
                    step_weight: float = 100.0) -> list[str]:
    if stage == "stand":
        return [*ws.COMMON, *ws.RUNGS["stand_score_ladder_hp"]]
    return [*ws.COMMON, *ws.SAC_VEC, *walk_reward(kind, step_weight), *ws.LADDER_HP,
            f"algo.pretrained={workdir / 'stage1'}", "collector.init_random_frames=0",
            "algo.critic_warmup_frames=5000"]


def run_stage(stage: str, frames: int, workdir: Path, seed: int, kind: str = "imu",
              step_weight: float = 100.0) -> Path:
    run_dir = workdir / ("stage1" if stage == "stand" else STAGE2[kind])
    ev = run_dir / "eval.csv"
    if ev.is_file() and pd.read_csv(ev).frames.max() >= frames:
        return run_dir
    cmd = [sys.executable, "-m", "loco.train", *stage_overrides(stage, workdir, kind, step_weight),
           f"seed={seed}",
           f"total_frames={frames}", "eval_every=10000", f"hydra.run.dir={run_dir}"]
    if (run_dir / "checkpoints" / "last.pt").is_file():
        cmd.append(f"resume={run_dir}")
    subprocess.run(cmd, check=True, cwd=ROOT, env={**os.environ, "RL_WARNINGS": "0"},
                   stdout=subprocess.DEVNULL)
    return run_dir


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--stand-frames", type=int, default=100_000)
    parser.add_argument("--walk-frames", type=int, default=60_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workdir", type=Path, default=ROOT / "runs" / "walk_curriculum")
    parser.add_argument("--walk-reward", choices=sorted(STAGE2), default="imu")
    parser.add_argument("--step-weight", type=float, default=100.0)
    args = parser.parse_args()
    kind, w = args.walk_reward, args.step_weight
    from loco.analysis import gait
    from loco.analysis.rollout import load_rollout, record_rollout

    dirs = {"stand": run_stage("stand", args.stand_frames, args.workdir, args.seed)}
    dirs["walk"] = run_stage("walk", args.walk_frames, args.workdir, args.seed, kind, w)
    extra = "" if kind == "imu" else f" --walk-reward {kind} --step-weight {w:g}"
    lines = ["# Stand first, then walk: sac_vec on Walk in two stages", "",
             f"Machine: {platform.machine()}, 2 shared cores, one thread per run. Command: "
             f"`python benchmarks/walk_curriculum.py --stand-frames {args.stand_frames} "
             f"--walk-frames {args.walk_frames} --seed {args.seed}{extra}`.", "",
             "| stage | overrides | frames | wall s | eval length (steps of 0.01 s) every 10k "
             "frames | training length, end |", "|---|---|---|---|---|---|"]
    rolls = {}
    for stage, d in dirs.items():
        ev, m = pd.read_csv(d / "eval.csv"), pd.read_csv(d / "metrics.csv")
        tail = m.dropna(subset=["episode_length"]).episode_length.tail(10).mean()
        over = stage_overrides(stage, args.workdir, kind, w)
        lines.append(f"| {stage} | {' '.join(over)} | "
                     f"{int(m.frames.iloc[-1])} | {m.wall_time.iloc[-1]:.0f} | "
                     + ", ".join(f"{x:.0f}" for x in ev.eval_length) + f" | {tail:.0f} |")
        rolls[stage] = load_rollout(record_rollout(d, name="curriculum", checkpoint="last"),
                                    "curriculum")
    lines += ["", "One deterministic episode of each stage's last checkpoint:", "",
              "| stage | steps | forward m | max abs lateral m | to target m |",
              "|---|---|---|---|---|"]
    for p in gait.path_table(rolls).itertuples():
        lines.append(f"| {p.rollout} | {p.steps} | {p.forward_m:.2f} | {p.lateral_max_m:.2f} | "
                     f"{p.to_target_m:.2f} |")
    name = "walk_curriculum" + ("" if kind == "imu" else f"_{kind}")
    (OUT / f"{name}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
