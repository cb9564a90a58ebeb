"""`python -m loco.evaluate run=<run dir> [episodes=N] [checkpoint=best|last] [device=cpu]`.

Rebuilds the run's policy from its saved config, loads the best checkpoint (or the last
when no evaluation has produced one), runs deterministic episodes and writes
`evaluation.csv` (one row per call) into the run folder.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

from loco.imports import import_object
from loco.loop.checkpoint import load_file
from loco.loop.config import check_same_config, resolve_device
from loco.loop.evaluation import evaluate_policy
from loco.loop.metrics import CsvTable

USAGE = "usage: python -m loco.evaluate run=<run dir> [episodes=N] [checkpoint=best|last]"


def evaluate_run(
    run: str | Path, episodes: int = 10, checkpoint: str = "auto", device: str = "cpu"
) -> dict[str, Any]:
    """Evaluate a run folder's policy; returns (and appends to evaluation.csv) the result."""
    from loco.envs import make_env

    run_dir = Path(run)
    cfg_path = run_dir / "config.yaml"
    if not cfg_path.is_file():
        raise FileNotFoundError(f"{run_dir} has no config.yaml: not a loco run folder.")
    cfg = OmegaConf.load(cfg_path)
    ckpt_dir = run_dir / "checkpoints"
    if checkpoint == "auto":
        checkpoint = "best" if (ckpt_dir / "best.pt").is_file() else "last"
    if checkpoint not in ("best", "last"):
        raise ValueError(f"checkpoint={checkpoint!r}: choose best, last or auto.")
    payload = load_file(ckpt_dir / f"{checkpoint}.pt")
    check_same_config(OmegaConf.create(payload["config"]), cfg, f"{checkpoint}.pt")

    recipe = import_object(cfg.algo.recipe)
    env = make_env(cfg.env, seed=int(cfg.seed) + 2_000_003, env_state=payload["env_state"])
    modules = recipe.build(cfg, env)
    for name, module in modules.items():
        module.load_state_dict(payload["modules"][name])
        module.to(resolve_device(device))
    result = evaluate_policy(
        env, recipe.eval_policy(modules), int(episodes),
        int(cfg.env.get("max_episode_steps") or 100_000),
    )
    env.close()
    row = {"frames": int(payload["frames"]), "checkpoint": checkpoint, **result}
    CsvTable(run_dir / "evaluation.csv").append(row)
    return row


def main(argv: list[str] | None = None) -> None:
    args = OmegaConf.from_cli(sys.argv[1:] if argv is None else argv)
    unknown = set(args) - {"run", "episodes", "checkpoint", "device"}
    if "run" not in args or unknown:
        raise SystemExit(f"{USAGE}\n(unknown arguments: {sorted(unknown)})" if unknown else USAGE)
    row = evaluate_run(
        args.run, int(args.get("episodes", 10)), str(args.get("checkpoint", "auto")),
        str(args.get("device", "cpu")),
    )
    print(" ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()))


if __name__ == "__main__":
    main()
