"""The benchmark suite of issue 11 in one run, printed as one table.

1. physics limit and env/collector frames/s per task (`env_throughput.py`): raw `mj_step`,
   batched env at N = 1, 16, 64, sync collector at N = 64, two collector processes;
2. learner updates/s per recipe at its paper batch size and the replay share of an update
   (`learner_throughput.py`; `--compile` adds torch.compile);
3. end to end: env frames/s and updates/s of each recipe at its defaults, from the
   metrics.csv of a short `python -m loco.train` run;
4. (full run only) time-to-threshold: sac on Hopper-v5 to an evaluation return of 1000
   (trained here, 60k frames, or read from ``--hopper-run``), and ddpg_coord on Stand to 2 s
   mean standing time (read from the run folder of `experiments/scripts/ddpg_coord_stand.py`, hours
   long and not started from here, or from its committed milestone table).

    python benchmarks/run_all.py --quick     # < 5 min on 2 cores
    python benchmarks/run_all.py             # full: longer measurements + Hopper time-to-threshold

Writes `benchmarks/results/run_all[_quick].md`.
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("RL_WARNINGS", "0")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import env_throughput as envb  # noqa: E402
import learner_throughput as lrnb  # noqa: E402
import pandas as pd  # noqa: E402
import torch  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"

# recipe -> overrides of a short run at the recipe's defaults (frames and stages shortened)
END_TO_END = {
    "sac (Hopper-v5)": ["+algo=sac", "env=gym", "env.id=Hopper-v5", "total_frames=2000",
                        "collector.init_random_frames=1000"],
    "sac_vec (walk_imu, segment_per)": [
        "+algo=sac_vec", "env=walk_imu", "buffer=segment_per", "env.num_worlds=8",
        "frames_per_batch=400", "total_frames=2000", "collector.init_random_frames=400"],
    "ddpg_coord (stand, N=10 worlds)": [
        "+algo=ddpg_coord", "env.num_worlds=10", "total_frames=3000", "algo.milestone_episodes=2",
        "algo.stages=[{name: p0, kind: train_policy, policy: 0, frames: 1000, random_frames: "
        "500}, {name: agg, kind: aggregate, frames: 2000}]"],
    "ppo_imitation (amputee, N=16 worlds)": ["+algo=ppo_imitation", "env.num_worlds=16",
                                             "total_frames=8192"],
}


def end_to_end(name: str, overrides: list[str], timeout: float) -> dict:
    """Run the recipe briefly; frames/s and updates/s over the rows after the first."""
    run_dir = Path(tempfile.mkdtemp(prefix="loco_e2e_")) / "run"
    cmd = [sys.executable, "-m", "loco.train", *overrides, "progress=false", "eval_every=1000000",
           "checkpoint_every=1000000", f"hydra.run.dir={run_dir}"]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, "WANDB_MODE": "offline"})
    wall = time.perf_counter() - t0
    if proc.returncode:
        return {"recipe": name, "error": proc.stderr.strip().splitlines()[-1][:200]}
    m = pd.read_csv(run_dir / "metrics.csv")
    steady = m.iloc[1:] if len(m) > 2 else m
    dt = steady.wall_time.iloc[-1] - m.wall_time.iloc[0] if len(m) > 2 else m.wall_time.iloc[-1]
    frames = steady.frames.iloc[-1] - m.frames.iloc[0] if len(m) > 2 else m.frames.iloc[-1]
    updates = steady.updates.iloc[-1] - m.updates.iloc[0] if len(m) > 2 else m.updates.iloc[-1]
    return {"recipe": name, "frames_per_s": frames / dt, "updates_per_s": updates / dt,
            "frames": int(m.frames.iloc[-1]), "process_s": wall}


def time_to_threshold(eval_csv: Path, column: str, threshold: float) -> dict | None:
    """First evaluation at or above `threshold`: frames and wall time, or None."""
    if not eval_csv.is_file():
        return None
    ev = pd.read_csv(eval_csv)
    hit = ev[ev[column] >= threshold]
    if hit.empty:
        return {"reached": False, "frames": int(ev.frames.iloc[-1]),
                "best": float(ev[column].max())}
    frames = int(hit.frames.iloc[0])
    metrics = pd.read_csv(eval_csv.with_name("metrics.csv"))
    wall = float(metrics.loc[metrics.frames >= frames, "wall_time"].iloc[0])
    return {"reached": True, "frames": frames, "wall_s": round(wall)}


def milestone_threshold(csv: Path, seconds: float) -> dict | None:
    """First milestone whose mean standing time over its test episodes is >= `seconds`."""
    if not csv.is_file():
        return None
    ms = pd.read_csv(csv)
    hit = ms[ms.mean_seconds >= seconds]
    if hit.empty:
        return {"reached": False, "frames": int(ms.frames.iloc[-1]),
                "best_s": float(ms.mean_seconds.max())}
    return {"reached": True, "frames": int(hit.frames.iloc[0]),
            "milestone": str(hit.milestone.iloc[0])}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--compile", action="store_true", help="learner: also torch.compile")
    ap.add_argument("--tasks", nargs="*", default=["walk", "stand", "amputee_walk"])
    ap.add_argument("--hopper-run", type=Path, default=None,
                    help="full run: read the sac Hopper-v5 time-to-threshold from this run "
                    "folder (made by the same command) instead of training one here")
    ap.add_argument("--ddpg-run", type=Path,
                    default=ROOT / "runs" / "ddpg_coord_stand_long" / "seed0",
                    help="run folder of experiments/scripts/ddpg_coord_stand.py (its eval.csv); "
                         "when "
                    "absent, the committed milestone table of that run is read")
    args = ap.parse_args()
    torch.set_num_threads(1)
    start = time.perf_counter()
    s = 0.75 if args.quick else 4.0
    flag = " --quick" if args.quick else ""
    lines = [f"# Benchmark suite (`python benchmarks/run_all.py{flag}`)",
             "", f"- machine: {platform.machine()}, {os.cpu_count()} logical cores, "
             f"{platform.platform()}; Python {platform.python_version()}; torch "
             f"{torch.__version__}; MuJoCo {envb.mujoco.__version__}; 1 torch thread; "
             f"{s} s per env measurement", ""]

    lines += ["## 1. Physics limit and env / collector frames/s", "",
              "| task | physics limit (control steps/s) | 2 raw procs | env N=1 | env N=16 "
              "| env N=64 | collector N=64 (bar 85 %) | 2 collector procs x N=64 (bar 1.5x) |",
              "|---|---|---|---|---|---|---|---|"]
    for task in args.tasks:
        mj, k = envb.raw_physics(task, s)
        limit = mj / k
        two = envb.raw_physics_two_procs(task, s) / k
        rates = [envb.batched(task, n, s) for n in (1, 16, 64)]
        coll = envb.collector(task, 64, s)
        multi = envb.collector(task, 64, s, workers=2)
        cells = [f"{r:,.0f} ({r / limit:.0%})" for r in rates]
        lines.append(f"| {task} | {limit:,.0f} | {two / limit:.2f}x | {' | '.join(cells)} | "
                     f"{coll:,.0f} ({coll / limit:.0%}) | {multi:,.0f} ({multi / limit:.2f}x) |")
        print(lines[-1], flush=True)

    lines += ["", "## 2. Learner updates/s (paper batch sizes)", "",
              "| recipe | batch | mode | threads | updates/s | GFLOP/update | GFLOP/s | of peak "
              "| sample ms | loss+step ms | priority ms | replay share (bar <= 25 %) | notes |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    largs = ["--no-write", "--seconds", "2" if args.quick else "8"]
    rows = lrnb.main(largs + (["--compile"] if args.compile else []))
    lines += [lrnb.table_row(r) for r in rows]

    lines += ["", "## 3. End to end at the recipes' defaults (short runs)", "",
              "| recipe | env frames/s | updates/s | frames | process s |", "|---|---|---|---|---|"]
    for name, overrides in END_TO_END.items():
        r = end_to_end(name, overrides, timeout=240)
        if "error" in r:
            lines.append(f"| {name} | failed: {r['error']} | | | |")
        else:
            lines.append(f"| {name} | {r['frames_per_s']:.0f} | {r['updates_per_s']:.1f} | "
                         f"{r['frames']} | {r['process_s']:.0f} |")
        print(lines[-1], flush=True)

    if not args.quick:
        lines += ["", "## 4. Time to threshold", ""]
        hop = args.hopper_run
        if hop is None:
            hop = Path(tempfile.mkdtemp(prefix="loco_ttt_")) / "run"
            subprocess.run([sys.executable, "-m", "loco.train", "+algo=sac", "env=gym",
                            "env.id=Hopper-v5", "total_frames=60000", "eval_every=5000",
                            "progress=false", f"hydra.run.dir={hop}"], cwd=ROOT, check=False)
        t = time_to_threshold(hop / "eval.csv", "eval_return", 1000.0)
        lines.append("- sac Hopper-v5, eval return >= 1000 (5 deterministic episodes): "
                     + ("no run folder" if t is None else str(t)))
        t = time_to_threshold(args.ddpg_run / "eval.csv", "eval_length", 200.0)
        label = "- ddpg_coord Stand, mean eval length >= 200 steps (2 s): "
        if t is None:
            t = milestone_threshold(RESULTS / "ddpg_coord_stand_long_milestones.csv", 2.0)
            label += "(committed milestone table, 35 episodes per milestone) "
        lines.append(label + ("no run folder" if t is None else str(t)))

    lines += ["", f"Duration: {time.perf_counter() - start:.0f} s."]
    RESULTS.mkdir(parents=True, exist_ok=True)
    out = RESULTS / f"run_all{'_quick' if args.quick else ''}.md"
    out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
