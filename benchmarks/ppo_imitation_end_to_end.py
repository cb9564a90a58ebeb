"""Time to result of `+algo=ppo_imitation`: its default run with N batched worlds against one.

Runs ``python -m loco.train +algo=ppo_imitation env.num_worlds=<N> total_frames=<F>`` for
each N and seed (evaluations and checkpoints as in the default run, nothing else changed:
paper 002's per-update hyperparameters, Table 3.2), then writes end-to-end frames/s (the
whole process, start-up included, and training alone from metrics.csv) and the learning
curves at equal frames (evaluation return and training episode return per seed) to
``benchmarks/results/ppo_imitation_end_to_end.{md,csv,png}``.

    python benchmarks/ppo_imitation_end_to_end.py [--frames 204800] [--worlds 16 1]
        [--seeds 0 1 2] [--runs DIR]   # DIR keeps the run folders (<DIR>/n<N>_s<seed>)
        [--set KEY=VALUE ...]          # more Hydra overrides for every run (tests)

A folder that already holds a finished run of that name is read, not rerun.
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

import pandas as pd

from loco.machine import cpu_name

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "ppo_imitation_end_to_end"


def train(run_dir: Path, worlds: int, frames: int, seed: int, extra: list[str]) -> float:
    """Run one training process into ``run_dir``; its wall seconds (read back for a
    finished folder from ``wall_s.txt``)."""
    done = run_dir / "wall_s.txt"
    if done.is_file():
        return float(done.read_text())
    cmd = [sys.executable, "-m", "loco.train", "+algo=ppo_imitation",
           f"env.num_worlds={worlds}", f"total_frames={frames}", f"seed={seed}",
           "progress=false", f"hydra.run.dir={run_dir}", *extra]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    start = time.perf_counter()
    subprocess.run(cmd, cwd=ROOT, env=env, check=True, capture_output=True)
    wall = time.perf_counter() - start
    done.write_text(f"{wall:.2f}")
    return wall


def summarise(runs: dict[tuple[int, int], Path], walls: dict[tuple[int, int], float],
              frames: int) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(one row per run: wall and training frames/s; the evaluation curves, long form)."""
    rows, curves = [], []
    for (n, seed), d in sorted(runs.items()):
        m = pd.read_csv(d / "metrics.csv")
        ev = pd.read_csv(d / "eval.csv")
        train_s = float(m["wall_time"].iloc[-1])
        rows.append({"worlds": n, "seed": seed, "frames": int(m["frames"].iloc[-1]),
                     "process_wall_s": walls[(n, seed)], "train_wall_s": train_s,
                     "fps_process": frames / walls[(n, seed)], "fps_train": frames / train_s,
                     "final_eval_return": float(ev["eval_return"].iloc[-1]),
                     "best_eval_return": float(ev["eval_return"].max()),
                     "last_5_train_return": float(m["episode_return"].tail(5).mean())})
        curves.append(ev.assign(worlds=n, seed=seed)[["worlds", "seed", "frames",
                                                       "eval_return", "eval_length"]])
    return pd.DataFrame(rows), pd.concat(curves, ignore_index=True)


def plot(curves: pd.DataFrame, runs: dict[tuple[int, int], Path], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 3.6))
    colours = {n: f"C{i}" for i, n in enumerate(sorted(curves["worlds"].unique()))}
    labelled = set()
    for (n, seed), d in sorted(runs.items()):
        c = curves[(curves.worlds == n) & (curves.seed == seed)]
        ax[0].plot(c.frames, c.eval_return, color=colours[n], alpha=0.8,
                   label=None if n in labelled else f"N={n}")
        labelled.add(n)
        m = pd.read_csv(d / "metrics.csv")
        ax[1].plot(m.frames, m.episode_return.rolling(5, min_periods=1).mean(),
                   color=colours[n], alpha=0.8)
    ax[0].set(xlabel="frames", ylabel="evaluation return (deterministic)",
              title="evaluation")
    ax[1].set(xlabel="frames", ylabel="training episode return (5-row mean)",
              title="training")
    ax[0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=204_800)
    ap.add_argument("--worlds", type=int, nargs="+", default=[16, 1])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--runs", type=Path, default=None, help="folder for the run folders")
    ap.add_argument("--out", type=Path, default=OUT, help="results path without suffix")
    ap.add_argument("--set", nargs="*", default=[], help="more Hydra overrides for every run")
    args = ap.parse_args(argv)
    base = args.runs or Path(tempfile.mkdtemp(prefix="loco_ppo_e2e_"))
    runs, walls = {}, {}
    for seed in args.seeds:  # alternate the worlds within each seed
        for n in args.worlds:
            d = base / f"n{n}_s{seed}"
            walls[(n, seed)] = train(d, n, args.frames, seed, args.set)
            runs[(n, seed)] = d
            print(f"N={n} seed={seed}: {walls[(n, seed)]:.0f} s", flush=True)
    table, curves = summarise(runs, walls, args.frames)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.out.with_suffix(".csv"), index=False)
    curves.to_csv(args.out.parent / f"{args.out.name}_curves.csv", index=False)
    plot(curves, runs, args.out.with_suffix(".png"))
    by = table.groupby("worlds").agg(fps_process=("fps_process", "median"),
                                     fps_train=("fps_train", "median"),
                                     final=("final_eval_return", "mean"),
                                     best=("best_eval_return", "mean"), runs=("seed", "count"))
    lines = [
        "# `+algo=ppo_imitation` end to end: N batched worlds against one",
        "",
        f"- machine: {platform.machine()} ({cpu_name()}), {os.cpu_count()} logical cores; "
        f"{args.frames:,} frames per run, default evaluations and checkpoints",
        "- command: `python benchmarks/ppo_imitation_end_to_end.py "
        + " ".join(argv if argv is not None else sys.argv[1:]) + "`",
        "",
        "| worlds | runs | frames/s, whole process (median) | frames/s, training (median) "
        "| final eval return (mean) | best eval return (mean) |",
        "|---|---|---|---|---|---|",
    ]
    for n, r in by.sort_index(ascending=False).iterrows():
        lines.append(f"| {n} | {int(r.runs)} | {r.fps_process:,.0f} | {r.fps_train:,.0f} | "
                     f"{r.final:.1f} | {r.best:.1f} |")
    cols = list(table.columns)
    per_run = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    per_run += ["| " + " | ".join(f"{v:,.2f}" if isinstance(v, float) else str(v)
                                  for v in r) + " |" for r in table.itertuples(index=False)]
    lines += ["", "Per run:", "", *per_run, "",
              f"Curves: `{args.out.name}.png`, `{args.out.name}_curves.csv`."]
    args.out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
