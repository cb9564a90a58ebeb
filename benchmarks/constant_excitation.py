"""How long constant excitations keep the body up on a task (deterministic, from its start
state): zero, 0.5 (the mean of a near-uniform random policy), full, and the vector that
`stand_open_loop.py` found. A yardstick for what a learner must beat.

    python benchmarks/constant_excitation.py [--tasks walk stand]

Writes `benchmarks/results/constant_excitation.md`.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from loco.envs import make_env
from loco.envs.gym_task import load_env_config

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results"


def seconds_up(task: str, excitation: torch.Tensor) -> float:
    cfg = load_env_config(task)
    cfg["num_worlds"] = 1
    env = make_env(cfg, seed=0)
    td, steps, done = env.reset(), 0, False
    while not done and steps < int(cfg["max_episode_steps"]):
        td["action"] = excitation.view(1, -1)
        td = env.step(td)
        steps += 1
        done = bool(td["next", "done"].any())
        td = td["next"]
    env.close()
    return steps * float(cfg["control_dt"])


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--tasks", nargs="+", default=["walk", "stand"])
    args = parser.parse_args()
    found = json.loads((OUT / "stand_open_loop.json").read_text())["excitation"]
    n = len(found)
    patterns = {"zero": torch.zeros(n), "0.5": torch.full((n,), 0.5), "full": torch.ones(n),
                "stand_open_loop.json": torch.tensor(found)}
    lines = ["# Constant excitations: seconds until the episode ends", "",
             "`python benchmarks/constant_excitation.py`; deterministic, from each task's start "
             "state, seed 0.", "", "| task | " + " | ".join(patterns) + " |",
             "|---" * (len(patterns) + 1) + "|"]
    for task in args.tasks:
        cells = [f"{seconds_up(task, p):.2f}" for p in patterns.values()]
        lines.append(f"| {task} | " + " | ".join(cells) + " |")
    (OUT / "constant_excitation.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
