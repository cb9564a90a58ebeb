"""loco's SAC against Stable-Baselines3's SAC on Hopper-v5, run side by side (issue 45).

Each round starts ``python -m loco.train +algo=sac env=gym env.id=Hopper-v5`` and an SB3
``SAC("MlpPolicy", "Hopper-v5")`` learner at the same moment, one torch thread each (on a
2-core machine each has a core), with SB3's SAC defaults on both sides: 2x256 ReLU actor
and critics, twin Q, batch 256, Adam lr 3e-4 for actor, critic and temperature, tau 0.005,
gamma 0.99, one gradient update per frame, a learned temperature (initial 1.0, target
entropy -dim A), a 1M-transition buffer and 100 random frames first. loco collects
``frames_per_batch`` frames then makes as many updates (the same updates per frame; SB3
alternates one frame and one update, and starts updating after its 100 random frames, so
it makes 100 fewer). Neither evaluates during training. Steps/s are
frames over training wall time (loco: its ``metrics.csv`` clock; SB3: ``learn()``); after
training each final policy plays 10 deterministic episodes on fresh seeds (loco through
``python -m loco.evaluate``).

    python benchmarks/peer_sb3.py [--frames 20000] [--seeds 0 1 2] [--fpb 200]
        [--sb3-path DIR] [--runs DIR] [--set KEY=VALUE ...] [--note "what else ran"]

A ``--runs`` folder that already holds a round is read back, not rerun.

SB3 is installed only for this benchmark, e.g. ``pip install --no-deps --target DIR
stable-baselines3==2.9.2`` and ``--sb3-path DIR``. Writes
``benchmarks/results/peer_sb3.{md,csv}``. Bar: loco >= 1.5x SB3's steps/s, eval return
not lower.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "peer_sb3"
ENV_ID = "Hopper-v5"
EVAL_EPISODES = 10
RANDOM_FRAMES = 100  # SB3's learning_starts


def sb3_worker(frames: int, seed: int, out: Path) -> None:
    """Train SB3 SAC with its defaults for ``frames`` and write {train_s, eval_return}."""
    import gymnasium as gym
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.evaluation import evaluate_policy

    torch.set_num_threads(1)
    model = SAC("MlpPolicy", ENV_ID, learning_starts=RANDOM_FRAMES, seed=seed, device="cpu",
                verbose=0)
    start = time.perf_counter()
    model.learn(frames)
    train_s = time.perf_counter() - start
    env = gym.make(ENV_ID)
    env.reset(seed=seed + 10_000)
    returns, _ = evaluate_policy(model, env, n_eval_episodes=EVAL_EPISODES,
                                 deterministic=True, return_episode_rewards=True)
    out.write_text(json.dumps({"train_s": train_s, "eval_returns": list(map(float, returns)),
                               "version": __import__("stable_baselines3").__version__}))


def loco_cmd(run_dir: Path, frames: int, seed: int, fpb: int, extra: list[str]) -> list[str]:
    return [sys.executable, "-m", "loco.train", "+algo=sac", "env=gym", f"env.id={ENV_ID}",
            f"total_frames={frames}", f"frames_per_batch={fpb}", f"seed={seed}",
            f"collector.init_random_frames={RANDOM_FRAMES}", "eval_every=0",
            "checkpoint_every=0", "num_threads=1", "progress=false",
            f"hydra.run.dir={run_dir}", *extra]


def loco_eval(run_dir: Path, seed: int) -> list[float]:
    import pandas as pd

    subprocess.run([sys.executable, "-m", "loco.evaluate", f"run={run_dir}",
                    f"episodes={EVAL_EPISODES}", "checkpoint=last", f"seed={seed + 10_000}"],
                   cwd=ROOT, env=_env(), check=True, capture_output=True)
    return pd.read_csv(run_dir / "evaluation_episodes.csv")["return"].tolist()


def _env(sb3_path: Path | None = None) -> dict[str, str]:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "RL_WARNINGS": "0"}
    if sb3_path is not None:
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(sb3_path),
                                                          env.get("PYTHONPATH")]))
    return env


def round_(base: Path, frames: int, seed: int, fpb: int, sb3_path: Path | None,
           extra: list[str]) -> dict:
    """One side-by-side round (read back if its folder already holds one)."""
    done = base / f"round_fpb{fpb}_s{seed}.json"
    if done.is_file():
        return json.loads(done.read_text())
    import pandas as pd

    run_dir, sb3_out = base / f"loco_fpb{fpb}_s{seed}", base / f"sb3_s{seed}_fpb{fpb}.json"
    sb3 = [sys.executable, __file__, "--sb3-worker", "--frames", str(frames), "--seeds",
           str(seed), "--worker-out", str(sb3_out)]
    learners = [(loco_cmd(run_dir, frames, seed, fpb, extra), None), (sb3, sb3_path)]
    if seed % 2:  # rounds alternate which learner is started first
        learners.reverse()
    procs = [subprocess.Popen(cmd, cwd=ROOT, env=_env(path), stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE) for cmd, path in learners]
    for p in procs:
        _, err = p.communicate()
        if p.returncode:
            raise SystemExit(f"peer_sb3: a learner failed (seed {seed}):\n"
                             + err.decode()[-2000:])
    m = pd.read_csv(run_dir / "metrics.csv")
    s = json.loads(sb3_out.read_text())
    loco_ret = loco_eval(run_dir, seed)
    row = {"seed": seed, "frames": frames, "loco_frames_per_batch": fpb,
           "loco_steps_s": frames / float(m["wall_time"].iloc[-1]),
           "sb3_steps_s": frames / s["train_s"],
           "loco_eval_return": statistics.fmean(loco_ret),
           "sb3_eval_return": statistics.fmean(s["eval_returns"]),
           "sb3_version": s["version"]}
    row["ratio"] = row["loco_steps_s"] / row["sb3_steps_s"]
    done.write_text(json.dumps(row))
    return row


def write(rows: list[dict], out: Path, argv: list[str], note: str = "") -> str:
    import pandas as pd
    import torch
    import torchrl

    from loco.machine import cpu_name

    t = pd.DataFrame(rows)
    out.parent.mkdir(parents=True, exist_ok=True)
    t.to_csv(out.with_suffix(".csv"), index=False)
    lines = [
        f"# loco SAC against Stable-Baselines3 SAC on {ENV_ID}, side by side",
        "",
        f"- machine: {platform.machine()} ({cpu_name()}), {os.cpu_count()} logical cores; "
        f"torch {torch.__version__}, torchrl {torchrl.__version__}, "
        f"stable-baselines3 {t.sb3_version.iloc[0]}; one torch thread per learner, both "
        "learners running at once",
        "- command: `python benchmarks/peer_sb3.py " + " ".join(argv) + "`",
        *([f"- load: {note}"] if note else []),
        f"- eval return: mean of {EVAL_EPISODES} deterministic episodes of the final policy "
        "on fresh seeds",
        "",
        "| loco frames per batch | seeds | loco steps/s (median) | SB3 steps/s (median) | "
        "ratio (median of rounds) | loco eval return (mean) | SB3 eval return (mean) |",
        "|---|---|---|---|---|---|---|",
    ]
    for fpb, g in t.groupby("loco_frames_per_batch"):
        lines.append(f"| {fpb} | {len(g)} | {g.loco_steps_s.median():.1f} | "
                     f"{g.sb3_steps_s.median():.1f} | {g.ratio.median():.2f}x | "
                     f"{g.loco_eval_return.mean():.0f} | {g.sb3_eval_return.mean():.0f} |")
    cols = ["seed", "loco_frames_per_batch", "loco_steps_s", "sb3_steps_s", "ratio",
            "loco_eval_return", "sb3_eval_return"]
    lines += ["", "Per round:", "", "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, r in t.iterrows():
        lines.append("| " + " | ".join(f"{r[c]:.2f}" if isinstance(r[c], float) else str(r[c])
                                      for c in cols) + " |")
    text = "\n".join(lines) + "\n"
    out.with_suffix(".md").write_text(text)
    return text


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=20_000)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--fpb", type=int, nargs="+", default=[200],
                    help="loco frames_per_batch (1: one update after each frame, as SB3)")
    ap.add_argument("--sb3-path", type=Path, default=None,
                    help="folder holding stable_baselines3 (pip install --target)")
    ap.add_argument("--runs", type=Path, default=None, help="keeps the run folders")
    ap.add_argument("--out", type=Path, default=OUT, help="results path without suffix")
    ap.add_argument("--set", nargs="*", default=[], help="more Hydra overrides for loco")
    ap.add_argument("--note", default="", help="what else ran on the machine")
    ap.add_argument("--sb3-worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--worker-out", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.sb3_worker:
        sb3_worker(args.frames, args.seeds[0], args.worker_out)
        return
    probe = subprocess.run([sys.executable, "-c", "import stable_baselines3"],
                           env=_env(args.sb3_path), capture_output=True)
    if probe.returncode:
        raise SystemExit("peer_sb3: stable_baselines3 is not importable; install it for the "
                         "benchmark only: pip install --no-deps --target DIR "
                         "stable-baselines3==2.9.2, then pass --sb3-path DIR")
    base = args.runs or Path(tempfile.mkdtemp(prefix="loco_peer_sb3_"))
    base.mkdir(parents=True, exist_ok=True)
    rows = []
    for seed in args.seeds:
        for fpb in args.fpb:
            rows.append(round_(base, args.frames, seed, fpb, args.sb3_path, args.set))
            r = rows[-1]
            print(f"seed {seed} fpb {fpb}: loco {r['loco_steps_s']:.1f} steps/s "
                  f"(eval {r['loco_eval_return']:.0f}), SB3 {r['sb3_steps_s']:.1f} "
                  f"(eval {r['sb3_eval_return']:.0f})", flush=True)
    print(write(rows, args.out, argv, args.note))


if __name__ == "__main__":
    main()
