"""Learning benchmark of the baseline recipes on Pendulum-v1 (issue 2's bar: sac mean eval
return above -400 within 20k frames).

Runs `python -m loco.train` for each recipe and seed (a finished run in --workdir is
reused), then writes the eval curves to
`benchmarks/results/pendulum_learning.csv` and a summary to `pendulum_learning.md`.

    python benchmarks/pendulum_learning.py [--algos sac ddpg ppo] [--seeds 0 1 2]
"""

from __future__ import annotations

import argparse
import platform
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results"
BUDGET = {"sac": 20_000, "ddpg": 20_000, "ppo": 307_200}  # multiples of frames_per_batch
EVAL_EVERY = {"sac": 2_000, "ddpg": 2_000, "ppo": 20_480}


def run_one(algo: str, seed: int, workdir: Path) -> pd.DataFrame:
    run_dir = workdir / f"{algo}_seed{seed}"
    cmd = [
        sys.executable, "-m", "loco.train", f"+algo={algo}", "env=gym", "env.id=Pendulum-v1",
        f"seed={seed}", f"total_frames={BUDGET[algo]}", f"eval_every={EVAL_EVERY[algo]}",
        "eval_episodes=10", "progress=false", f"hydra.run.dir={run_dir}",
    ]
    done = run_dir / "eval.csv"
    if done.is_file() and pd.read_csv(done).frames.max() == BUDGET[algo]:
        elapsed = float(pd.read_csv(run_dir / "metrics.csv").wall_time.iloc[-1])  # reuse
    else:
        start = time.perf_counter()
        subprocess.run(cmd, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
        elapsed = time.perf_counter() - start
    curve = pd.read_csv(run_dir / "eval.csv")
    curve.insert(0, "seed", seed)
    curve.insert(0, "algo", algo)
    curve["run_seconds"] = elapsed
    return curve


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--algos", nargs="+", default=["sac", "ddpg", "ppo"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--workdir", type=Path, default=ROOT / "runs" / "bench_pendulum")
    args = parser.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    for algo in args.algos:
        for seed in args.seeds:
            run_one(algo, seed, args.workdir)
    # the record covers every finished run in the workdir, not only this invocation's
    curves = []
    for algo in BUDGET:
        for run_dir in sorted(args.workdir.glob(f"{algo}_seed*")):
            ev = run_dir / "eval.csv"
            if ev.is_file() and pd.read_csv(ev).frames.max() == BUDGET[algo]:
                curves.append(run_one(algo, int(run_dir.name.split("seed")[1]), args.workdir))
    df = pd.concat(curves)
    df.to_csv(OUT / "pendulum_learning.csv", index=False)
    final = df.sort_values("frames").groupby(["algo", "seed"]).tail(1)
    lines = [
        "# Pendulum-v1 learning benchmark",
        "",
        f"Machine: {platform.machine()}, {platform.processor() or 'cpu'}; "
        f"python {platform.python_version()}. Command: `python benchmarks/pendulum_learning.py`.",
        "Eval = mean return of 10 deterministic episodes at the end of the budget.",
        "",
        "| algo | frames | seed | final eval return | best eval return | wall s |",
        "|---|---|---|---|---|---|",
    ]
    for (algo, seed), g in df.groupby(["algo", "seed"]):
        last = g.sort_values("frames").iloc[-1]
        lines.append(
            f"| {algo} | {int(last.frames)} | {seed} | {last.eval_return:.1f} | "
            f"{g.eval_return.max():.1f} | {last.run_seconds:.0f} |"
        )
    lines += ["", "Mean final eval return per algo:", ""]
    for algo, g in final.groupby("algo"):
        lines.append(f"- {algo}: {g.eval_return.mean():.1f} (seeds {list(g.seed)})")
    (OUT / "pendulum_learning.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
