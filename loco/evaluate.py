"""`python -m loco.evaluate run=<run dir> | agent=<name> [episodes=N] [seed=N]
[checkpoint=best|last|frames_<N>|stage_<k>_<name>] [device=cpu] [out=<csv>] [video=true]
[video_steps=N] [video_fps=F]`.

Rebuilds a run's policy from its saved config (or a registered agent's, `loco.agents`),
loads its best checkpoint (or the last when no evaluation has produced one), runs
deterministic episodes in the env of training's evaluations (the run's `eval_env`) and writes
one summary row to `evaluation.csv` and one row per episode (steps, seconds, return, lasted,
metres forward) to `evaluation_episodes.csv`: into the run folder, under `runs/agents/<name>/`
for an agent, or next to `out`. Without `seed=` it replays the episodes training evaluated
that checkpoint on (`loco.loop.evaluation.evaluation_seed`); `seed=N` draws fresh ones.
With `video=true` it also rolls out one deterministic episode (`rollouts/video.npz`,
`loco.analysis.rollout`) and renders it offscreen to `video.mp4` (`video.gif` without
imageio-ffmpeg) with the muscles coloured by excitation (`loco.analysis.video`; headless:
`MUJOCO_GL=egl`).
"""

from __future__ import annotations

import inspect
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from loco.imports import import_object
from loco.loop.checkpoint import load_file
from loco.loop.config import check_same_config, resolve_device
from loco.loop.evaluation import evaluate_episodes, evaluation_seed, summarise
from loco.loop.metrics import CsvTable

USAGE = ("usage: python -m loco.evaluate run=<run dir> | agent=<name> [episodes=N] [seed=N] "
         "[checkpoint=best|last|frames_<N>|stage_<k>_<name>] [device=cpu] [out=<csv>] "
         "[video=true] [video_steps=N] [video_fps=F]")
ARGS = {"run", "agent", "episodes", "seed", "checkpoint", "device", "out", "video",
        "video_steps", "video_fps"}


@dataclass
class LoadedPolicy:
    """A run's config, checkpoint payload and rebuilt modules with their eval policy."""

    cfg: DictConfig
    checkpoint: str
    payload: dict[str, Any]
    modules: dict[str, Any]
    policy: Any

    def eval_env_cfg(self) -> dict[str, Any]:
        """The env config of training's evaluations (one world, `eval_env` merged on)."""
        from loco.loop.run import eval_env_config

        return eval_env_config(OmegaConf.to_container(self.cfg.env, resolve=True), self.cfg)

    def make_env(self, seed_offset: int = 2_000_003, single_world: bool = False,
                 **env_overrides: Any):
        """The run's env (with the checkpoint's transform state), `env_overrides` applied
        to its config; `single_world`: the env of training's evaluations (one world of a
        batched env, as a rollout of N worlds stops at the first fall and sums the worlds'
        rewards, and the run's `eval_env` overrides)."""
        from loco.envs import make_env

        env_cfg = (self.eval_env_cfg() if single_world
                   else OmegaConf.to_container(self.cfg.env, resolve=True))
        env_cfg.update(env_overrides)
        return make_env(env_cfg, seed=int(self.cfg.seed) + seed_offset,
                        env_state=self.payload["env_state"])


def load_policy(run: str | Path, checkpoint: str = "auto", device: str = "cpu"
                ) -> LoadedPolicy:
    """Rebuild a run folder's modules from `config.yaml` and load `checkpoints/<checkpoint>.pt`
    (`auto`: best.pt when there is one, else last.pt; `frames_<N>`: a `checkpoint.snapshots`
    file)."""
    from loco.envs import make_env

    run_dir = Path(run)
    cfg_path = run_dir / "config.yaml"
    if not cfg_path.is_file():
        raise FileNotFoundError(f"{run_dir} has no config.yaml: not a loco run folder.")
    cfg = OmegaConf.load(cfg_path)
    ckpt_dir = run_dir / "checkpoints"
    if checkpoint == "auto":
        checkpoint = "best" if (ckpt_dir / "best.pt").is_file() else "last"
    if not (ckpt_dir / f"{checkpoint}.pt").is_file():
        have = sorted(f.stem for f in ckpt_dir.glob("*.pt"))
        raise ValueError(f"checkpoint={checkpoint!r}: {run_dir} has no checkpoints/"
                         f"{checkpoint}.pt; choose auto or one of {have}.")
    payload = load_file(ckpt_dir / f"{checkpoint}.pt")
    check_same_config(OmegaConf.create(payload["config"]), cfg, f"{checkpoint}.pt",
                      int(payload["frames"]))
    if payload.get("stage_config"):  # a staged run: the config of the stage it was taken in
        cfg = OmegaConf.create(payload["stage_config"])
    recipe = import_object(cfg.algo.recipe)
    env = make_env(cfg.env, seed=int(cfg.seed) + 2_000_003, env_state=payload["env_state"])
    stage = payload.get("extra", {}).get("stage")
    if stage is not None and "stage" in inspect.signature(recipe.build).parameters:
        modules = recipe.build(cfg, env, stage=int(stage))  # staged recipes: that stage's nets
    else:
        modules = recipe.build(cfg, env)
    env.close()
    for name, module in modules.items():
        module.load_state_dict(payload["modules"][name])
        module.to(resolve_device(device))
    if stage is not None and hasattr(recipe, "at_stage"):  # e.g. ddpg_coord's active policy
        recipe.at_stage(cfg, modules, int(stage))
    return LoadedPolicy(cfg, checkpoint, payload, modules, recipe.eval_policy(modules))


def evaluate_run(
    run: str | Path, episodes: int = 10, checkpoint: str = "auto", device: str = "cpu",
    out: str | Path | None = None, seed: int | None = None,
) -> dict[str, Any]:
    """Evaluate a run folder's policy (module docs); returns the summary row, with the
    per-episode rows under "rows", after appending both to their CSVs (default
    `<run>/evaluation.csv`, `<run>/evaluation_episodes.csv`)."""
    loaded = load_policy(run, checkpoint, device)
    frames = int(loaded.payload["frames"])
    if seed is None:  # the episodes training's evaluation at this checkpoint ran
        seed = evaluation_seed(loaded.cfg.seed, frames)
    env = loaded.make_env(single_world=True)  # as training's evaluations
    rows = evaluate_episodes(env, loaded.policy, int(episodes),
                             int(loaded.eval_env_cfg().get("max_episode_steps") or 100_000),
                             seed=int(seed))
    env.close()
    head = {"frames": frames, "checkpoint": loaded.checkpoint, "seed": int(seed)}
    summary = {**head, **summarise(rows)}
    out = Path(out) if out else Path(run) / "evaluation.csv"
    out.parent.mkdir(parents=True, exist_ok=True)
    CsvTable(out).append(summary)
    episodes_csv = CsvTable(out.with_name(out.stem + "_episodes.csv"))
    for row in rows:
        episodes_csv.append({**head, **row})
    return {**summary, "rows": rows}


def success_line(rule: dict[str, Any], rows: list[dict[str, Any]]) -> str:
    """An agent card's `success` rule ({metric, at_least, label}) counted over `rows`."""
    metric, bar = str(rule["metric"]), float(rule["at_least"])
    hits = sum(1 for r in rows if not math.isnan(float(r[metric])) and float(r[metric]) >= bar)
    label = rule.get("label", f"{metric} >= {bar:g}")
    return f"{label}: {hits} of {len(rows)}"


def _print_rows(rows: list[dict[str, Any]]) -> None:
    targets = any(not math.isnan(r.get("targets", math.nan)) for r in rows)
    print("episode  steps  seconds    return  lasted  distance_m" + "  targets" * targets)
    for r in rows:
        print(f"{r['episode']:>7}  {r['steps']:>5}  {r['seconds']:>7.2f}  {r['return']:>8.1f}"
              f"  {str(r['lasted']):>6}  {r['distance_m']:>10.2f}"
              + (f"  {r['targets']:>7.0f}" if targets else ""))


def _flag(value: Any) -> bool:
    return str(value).lower() in ("1", "true", "yes", "on")


def main(argv: list[str] | None = None) -> None:
    args = OmegaConf.from_cli(sys.argv[1:] if argv is None else argv)
    unknown = set(args) - ARGS
    if unknown or ("run" in args) == ("agent" in args):
        raise SystemExit(f"{USAGE}\n(unknown arguments: {sorted(unknown)})" if unknown
                         else f"{USAGE}\n(give one of run= or agent=)")
    card: dict[str, Any] = {}
    if "agent" in args:
        from loco import agents

        try:
            run, card = agents.agent_dir(str(args.agent)), agents.card(str(args.agent))
        except FileNotFoundError as e:
            raise SystemExit(str(e)) from None
        checkpoint = str(args.get("checkpoint", agents.CHECKPOINT))
        out_dir = Path("runs") / "agents" / str(args.agent)  # the package folder stays as is
        out = args.get("out") or out_dir / "evaluation.csv"
    else:
        run, checkpoint = Path(str(args.run)), str(args.get("checkpoint", "auto"))
        out, out_dir = args.get("out"), Path(str(args.run))
    device = str(args.get("device", "cpu"))
    seed = int(args.seed) if args.get("seed") is not None else None
    try:
        result = evaluate_run(run, int(args.get("episodes", 10)), checkpoint, device, out, seed)
    except (FileNotFoundError, ValueError) as e:
        raise SystemExit(f"loco.evaluate: {e}") from None
    rows = result.pop("rows")
    _print_rows(rows)
    print(" ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                   for k, v in result.items()))
    if card.get("success"):
        print(success_line(card["success"], rows))
    if card.get("figure"):
        print(f"the agent's figure: {card['figure']}")
    if _flag(args.get("video", False)):
        from loco.analysis.rollout import RunFolderError, record_rollout
        from loco.analysis.video import RenderError, render_rollout

        steps = args.get("video_steps")
        try:
            npz = record_rollout(run, name="video", checkpoint=checkpoint, device=device,
                                 max_steps=int(steps) if steps is not None else None,
                                 out_dir=out_dir)
            path = render_rollout(npz, out_dir / "video.mp4",
                                  fps=float(args["video_fps"]) if "video_fps" in args else None)
        except (RunFolderError, RenderError) as e:
            raise SystemExit(f"video: {e}") from None
        print(f"video={path}")


if __name__ == "__main__":
    main()
